// Sphere tracing, normals, soft shadows, ambient occlusion and shading.
// sdfcore/codegen.py inserts the scene's generated mapD (distance) and mapDC (distance, colour,
// shape id as an out parameter) before this file; both are built from primitives.glsl and ops.glsl only.

uniform vec3 u_cam_pos;
uniform vec3 u_cam_fwd;
uniform vec3 u_cam_right;
uniform vec3 u_cam_up;
uniform float u_tan_half_fov;
uniform vec2 u_resolution;
uniform vec3 u_light_dir;       // the way the light travels
uniform vec3 u_light_col;
uniform float u_ambient;
uniform int u_max_steps;
uniform float u_hit_eps;
uniform float u_max_dist;
uniform float u_step_scale;     // < 1 under-relaxes for scenes with bound distances
uniform int u_shadows;
uniform int u_ao;
uniform int u_original_look;
uniform vec3 u_sky_bottom;
uniform vec3 u_sky_top;

in vec2 v_uv;
layout(location = 0) out vec4 f_colour;
layout(location = 1) out vec4 f_data;    // (ray distance, shape id, hit, view depth)

// Returns the ray distance of the first hit, or -1. A step that lands inside the surface
// (possible only where the distance is not a true bound) is undone by bisection, so the hit is
// never taken past the surface.
float march(vec3 ro, vec3 rd) {
    float t = 0.0;
    float prev = 0.0;
    for (int i = 0; i < u_max_steps; i++) {
        vec3 p = ro + rd * t;
        float d = mapD(p);
        float eps = u_hit_eps * max(1.0, t);
        if (d < -eps && i > 0) {
            float a = prev, b = t;
            for (int j = 0; j < 12; j++) {
                float m = 0.5 * (a + b);
                if (mapD(ro + rd * m) < 0.0) b = m; else a = m;
            }
            return a;
        }
        if (d < eps) return t;
        prev = t;
        t += d * u_step_scale;
        if (t > u_max_dist) break;
    }
    return -1.0;
}

vec3 calcNormal(vec3 p, float t) {
    // tetrahedral central differences: four evaluations, no bias toward any axis
    float h = 5e-4 * max(1.0, t);
    const vec2 k = vec2(1.0, -1.0);
    return normalize(k.xyy * mapD(p + k.xyy * h) + k.yyx * mapD(p + k.yyx * h) +
                     k.yxy * mapD(p + k.yxy * h) + k.xxx * mapD(p + k.xxx * h));
}

float softShadow(vec3 ro, vec3 rd, float tmin, float tmax) {
    // Inigo Quilez's improved soft shadow (penumbra from the closest approach)
    float res = 1.0;
    float t = tmin;
    float ph = 1e10;
    for (int i = 0; i < 64 && t < tmax; i++) {
        float h = mapD(ro + rd * t);
        if (h < 1e-4) return 0.0;
        float y = h * h / (2.0 * ph);
        float d = sqrt(max(h * h - y * y, 0.0));
        res = min(res, 8.0 * d / max(1e-4, t - y));
        ph = h;
        t += clamp(h, 0.02, 1.0);
    }
    return clamp(res, 0.0, 1.0);
}

float ambientOcclusion(vec3 p, vec3 n) {
    float occ = 0.0;
    float sca = 1.0;
    for (int i = 0; i < 5; i++) {
        float h = 0.02 + 0.15 * float(i);
        occ += (h - mapD(p + n * h)) * sca;
        sca *= 0.85;
    }
    return clamp(1.0 - 1.5 * occ, 0.0, 1.0);
}

vec3 sky(vec2 uv) {
    return mix(u_sky_bottom, u_sky_top, uv.y);
}

void main() {
    vec2 ndc = v_uv * 2.0 - 1.0;
    float aspect = u_resolution.x / u_resolution.y;
    vec3 rd = normalize(u_cam_fwd + ndc.x * u_tan_half_fov * aspect * u_cam_right
                        + ndc.y * u_tan_half_fov * u_cam_up);
    vec3 ro = u_cam_pos;
    float t = march(ro, rd);
    if (t < 0.0) {
        f_colour = vec4(sky(v_uv), 1.0);
        f_data = vec4(0.0, -1.0, 0.0, 0.0);
        return;
    }
    vec3 p = ro + rd * t;
    vec3 n = calcNormal(p, t);
    float id;
    vec4 dc = mapDC(p, id);
    vec3 albedo = dc.yzw;
    vec3 tl = -normalize(u_light_dir);
    float lambert = max(dot(n, tl), 0.0);
    vec3 col;
    if (u_original_look != 0) {
        col = albedo * lambert;
    } else {
        float sha = u_shadows != 0 ? softShadow(p + n * 2e-3, tl, 0.02, 40.0) : 1.0;
        float occ = u_ao != 0 ? ambientOcclusion(p, n) : 1.0;
        float skyLight = 0.5 + 0.5 * n.y;
        vec3 h = normalize(tl - rd);
        float spec = pow(max(dot(n, h), 0.0), 32.0) * lambert * sha;
        col = albedo * (u_light_col * lambert * sha + u_ambient * occ * skyLight * u_sky_bottom)
              + 0.15 * spec * u_light_col;
    }
    f_colour = vec4(clamp(col, 0.0, 1.0), 1.0);
    f_data = vec4(t, id, 1.0, t * dot(rd, u_cam_fwd));
}
