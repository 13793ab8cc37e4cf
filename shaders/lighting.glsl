// The lit look ("soft" and "full" lighting) shared by raymarch.glsl and deferred.glsl, which
// include this file after declaring u_light_col, u_ambient and u_sky_bottom (sky.glsl): direct light
// through the soft shadow `sha`, sky light from above scaled by ambient occlusion `ao`, and a
// Blinn highlight. `tl` points toward the light, `rd` is the view ray.
vec3 litColour(vec3 albedo, vec3 n, vec3 rd, vec3 tl, float lambert, float sha, float ao) {
    float skyLight = 0.5 + 0.5 * n.y;
    vec3 hv = normalize(tl - rd);
    float spec = pow(max(dot(n, hv), 0.0), 32.0) * lambert * sha;
    return albedo * (u_light_col * lambert * sha + u_ambient * ao * skyLight * u_sky_bottom)
           + 0.15 * spec * u_light_col;
}
