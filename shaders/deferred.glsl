// Deferred rendering of a scene that is a union of hard (k = 0) unions, one shape per draw.
//
// Why: Mesa's llvmpipe (22.3) executes every instruction of a shader for every block of pixels:
// an `if` whose condition is false for all lanes, even a uniform one, and a loop of zero trips
// cost as much as running their code (bench/render.py --branching measures it). A single
// shader holding a 64-shape scene therefore pays for 64 shapes at every step of every ray,
// whatever culling it does. Here the rasteriser does the culling instead: each shape is drawn
// as a screen rectangle around its bounding sphere, and its fragments march that one shape.
//
// The first hit of a union along a ray is the nearest of the shapes' first hits, so the
// primary pass keeps the nearest through the depth test; its hit test, under-relaxation and
// bisection are raymarch.glsl's. Shadow and occlusion passes read the G-buffer and fold each
// shape in with MIN blending (a hard union's distance is the minimum of its shapes').
// sdfcore/codegen.py puts `#define PASS_...`, the shape's distance function and a one-shape
// mapD (the shape u_shapes[u_index], with u_shapes and u_index) before this file; PASS_RESOLVE
// and PASS_SKY need none. The sky pass fills the band and the resolve pass shades only the
// screen tiles some shape's rectangle touches: llvmpipe would run the shading for sky pixels too.

uniform vec3 u_cam_pos;
uniform vec3 u_cam_fwd;
uniform vec3 u_cam_right;
uniform vec3 u_cam_up;
uniform float u_tan_half_fov;
uniform vec2 u_resolution;
uniform vec3 u_light_dir;
uniform float u_hit_eps;
uniform float u_max_dist;
uniform vec4 u_bound;           // the scene's bounding sphere (raymarch.glsl's u_bound)

const int BISECT_STEPS = 12;
const int SHADOW_STEPS = 64;
const float AO_REACH = 0.67;    // the last occlusion tap is 0.62 along the normal

vec3 pixelRay() {
    vec2 ndc = gl_FragCoord.xy / u_resolution * 2.0 - 1.0;
    float aspect = u_resolution.x / u_resolution.y;
    return normalize(u_cam_fwd + ndc.x * u_tan_half_fov * aspect * u_cam_right
                     + ndc.y * u_tan_half_fov * u_cam_up);
}

// (entry, exit) of the ray on a sphere; exit < entry when it misses
vec2 sphereSpan(vec3 ro, vec3 rd, vec4 s) {
    vec3 oc = ro - s.xyz;
    float b = dot(oc, rd);
    float disc = b * b - (dot(oc, oc) - s.w * s.w);
    if (disc < 0.0) return vec2(1.0, -1.0);
    float r = sqrt(disc);
    return vec2(-b - r, -b + r);
}

#if !defined(PASS_RESOLVE) && !defined(PASS_SKY)
uniform int u_max_steps;
uniform float u_step_scale;

// the shape's bounding sphere grown by what a hit test may accept outside its surface
vec4 shapeSphere() {
    vec4 b = u_shapes[u_index].bound;
    b.w += 0.05 + 2.0 * u_hit_eps * max(1.0, length(b.xyz - u_cam_pos) + b.w);
    return b;
}
#endif

#ifdef PASS_PRIMARY
layout(location = 0) out vec4 f_normal;
layout(location = 1) out vec4 f_data;     // (ray distance, shape id, hit, view depth)
layout(location = 2) out vec4 f_albedo;

void main() {
    vec3 rd = pixelRay();
    vec3 ro = u_cam_pos;
    vec2 span = sphereSpan(ro, rd, shapeSphere());
    float t = max(span.x, 0.0);
    float t_far = min(span.y, u_max_dist);
    if (t_far < t) discard;
    bool hit = false, bisect = false;
    float prev = t;
    for (int i = 0; i < u_max_steps; i++) {
        float d = mapD(ro + rd * t);
        float eps = u_hit_eps * max(1.0, t);
        if (d < -eps && i > 0) { bisect = true; break; }
        if (d < eps) { hit = true; break; }
        prev = t;
        t += d * u_step_scale;
        if (t > t_far) break;
    }
    if (bisect) {
        // a step landed inside (only where a distance is not a true bound): as raymarch.glsl
        float lo = prev, hi = t;
        for (int k = 0; k < BISECT_STEPS; k++) {
            float m = 0.5 * (lo + hi);
            if (mapD(ro + rd * m) < 0.0) hi = m; else lo = m;
        }
        t = lo;
        hit = true;
    }
    if (!hit) discard;
    vec3 p = ro + rd * t;
    float h = 5e-4 * max(1.0, t);
    // raymarch.glsl's four tetrahedral taps, written as it writes them
    vec3 nsum = vec3(0.0);
    for (int k = 0; k < 4; k++) {
        vec3 tap = vec3(((k + 1) & 2) == 0 ? 1.0 : -1.0, (k & 2) == 0 ? -1.0 : 1.0,
                        (k == 1 || k == 3) ? 1.0 : -1.0);
        nsum += tap * mapD(p + tap * h);
    }
    vec3 n = normalize(nsum);
    gl_FragDepth = t / u_max_dist;
    f_normal = vec4(n, 0.0);
    f_data = vec4(t, float(u_index), 1.0, t * dot(rd, u_cam_fwd));
    // a hard union takes the colour of the shape that is nearest, which is this one
    f_albedo = vec4(u_shapes[u_index].col.rgb, 1.0);
}
#endif

#if defined(PASS_SHADOW) || defined(PASS_AO) || defined(PASS_RESOLVE)
uniform sampler2D u_gnormal;
uniform sampler2D u_gdata;
#endif

#if defined(PASS_SHADOW) || defined(PASS_AO)
// the primary pass's surface point and normal under this pixel; sky pixels are discarded
void surfaceAt(out vec3 p, out vec3 n) {
    ivec2 px = ivec2(gl_FragCoord.xy);
    vec4 g = texelFetch(u_gdata, px, 0);
    if (g.z < 0.5) discard;
    p = u_cam_pos + pixelRay() * g.x;
    n = texelFetch(u_gnormal, px, 0).xyz;
}
#endif

#ifdef PASS_SHADOW
layout(location = 0) out vec4 f_shadow;
#include "shadow.glsl"

// raymarch.glsl's soft shadow, over the part of the shadow ray inside this shape's sphere
void main() {
    vec3 p, n;
    surfaceAt(p, n);
    vec3 tl = -normalize(u_light_dir);
    float shadow_far = shadowFar(p, tl);
    vec3 o = p + n * 2e-3;
    vec2 span = sphereSpan(o, tl, shapeSphere());
    float st = max(span.x, 0.02);
    float end = min(span.y, shadow_far);
    if (end < st) discard;
    float sha = 1.0, sph = 1e10;
    for (int k = 0; k < SHADOW_STEPS; k++) {
        float d = mapD(o + tl * st);
        if (d < 1e-4) { sha = 0.0; break; }
        softShadowStep(d, sha, sph, st);
        if (st > end) break;
    }
    f_shadow = vec4(sha);
}
#endif

#ifdef PASS_AO
layout(location = 0) out vec4 f_ao0;      // this shape's distance at occlusion taps 0-3
layout(location = 1) out vec4 f_ao1;      // and at tap 4

void main() {
    vec3 p, n;
    surfaceAt(p, n);
    vec4 b = shapeSphere();
    // farther away the shape is farther than every tap's own surface: it cannot be the minimum
    if (length(p - b.xyz) > b.w + AO_REACH) discard;
    float d[5];
    for (int k = 0; k < 5; k++)     // raymarch.glsl's taps, written as it writes them
        d[k] = mapD(p + n * (0.02 + 0.15 * float(k)));
    f_ao0 = vec4(d[0], d[1], d[2], d[3]);
    f_ao1 = vec4(d[4], 0.0, 0.0, 0.0);
}
#endif

#if defined(PASS_RESOLVE) || defined(PASS_SKY)
uniform vec3 u_sky_bottom;
uniform vec3 u_sky_top;
layout(location = 0) out vec4 f_colour;
layout(location = 1) out vec4 f_data;
#endif

#ifdef PASS_SKY
void main() {
    f_colour = vec4(mix(u_sky_bottom, u_sky_top, gl_FragCoord.y / u_resolution.y), 1.0);
    f_data = vec4(0.0, -1.0, 0.0, 0.0);
}
#endif

#ifdef PASS_RESOLVE
uniform sampler2D u_galbedo;
uniform sampler2D u_shadow;
uniform sampler2D u_ao0;
uniform sampler2D u_ao1;
uniform vec3 u_light_col;
uniform float u_ambient;
uniform int u_shadows;
uniform int u_ao;
uniform int u_original_look;
#include "lighting.glsl"

// raymarch.glsl's shading (the same lighting.glsl), from the G-buffer
void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    vec2 uv = gl_FragCoord.xy / u_resolution;
    vec4 g = texelFetch(u_gdata, px, 0);
    if (g.z < 0.5) {
        f_colour = vec4(mix(u_sky_bottom, u_sky_top, uv.y), 1.0);
        f_data = vec4(0.0, -1.0, 0.0, 0.0);
        return;
    }
    vec3 rd = pixelRay();
    vec3 n = texelFetch(u_gnormal, px, 0).xyz;
    vec3 albedo = texelFetch(u_galbedo, px, 0).rgb;
    vec3 tl = -normalize(u_light_dir);
    float lambert = max(dot(n, tl), 0.0);
    vec3 col;
    if (u_original_look != 0) {
        col = albedo * lambert;
    } else {
        float sha = u_shadows != 0 ? smoothstep(0.0, 1.0, clamp(texelFetch(u_shadow, px, 0).r, 0.0, 1.0)) : 1.0;
        vec4 a0 = texelFetch(u_ao0, px, 0);
        float a1 = texelFetch(u_ao1, px, 0).r;
        float occ = 0.0, sca = 1.0;
        for (int k = 0; k < 5; k++) {
            float d = k == 0 ? a0.x : k == 1 ? a0.y : k == 2 ? a0.z : k == 3 ? a0.w : a1;
            occ += (0.02 + 0.15 * float(k) - d) * sca;
            sca *= 0.85;
        }
        float ao = u_ao != 0 ? clamp(1.0 - 1.5 * occ, 0.0, 1.0) : 1.0;
        col = litColour(albedo, n, rd, tl, lambert, sha, ao);
    }
    f_colour = vec4(clamp(col, 0.0, 1.0), 1.0);
    f_data = g;
}
#endif
