// Sphere tracing, normals, soft shadows, ambient occlusion and shading.
// sdfcore/codegen.py inserts the scene's generated mapD (distance) and mapDC (distance, colour,
// shape id as an out parameter) before this file; both are built from primitives.glsl and
// ops.glsl only.
//
// Why one loop: GLSL compilers inline every call, so a scene's mapD called from the march, the
// bisection, four normal taps, the shadow and the occlusion loops would be copied a dozen times,
// and a 64-shape scene would compile for tens of seconds and thrash the instruction cache.
// Here every distance of a pixel is taken at the single mapD call site of one loop that walks
// through the phases below; the code of the scene exists once (plus once in mapDC).

#include "camera.glsl"
uniform vec3 u_light_dir;       // the way the light travels
uniform vec3 u_light_col;
uniform float u_ambient;
uniform int u_max_steps;
uniform float u_hit_eps;        // relative: a hit is d < eps * max(1, t)
uniform float u_max_dist;
uniform int u_shadows;
uniform int u_ao;
uniform int u_original_look;

#ifdef ATLAS_TILES
// Atlas tiles drawn by one instanced draw (shaders/atlas_tiles.vert): the per-tile values come
// as flat varyings, the tile-local pixel from gl_FragCoord (exact, so a pixel's ray no longer
// depends on where its tile sits in the atlas).
flat in vec4 v_tile;
flat in vec4 v_bound;
flat in float v_step_scale;
#define u_bound v_bound
#define u_step_scale v_step_scale
#else
uniform float u_step_scale;     // < 1 under-relaxes for scenes with bound distances
uniform vec4 u_bound;           // a sphere (centre, radius) holding every surface; radius <= 0: none
in vec2 v_uv;
#endif
layout(location = 0) out vec4 f_colour;
layout(location = 1) out vec4 f_data;    // (ray distance, shape id, hit, view depth)
#include "sky.glsl"
#include "lighting.glsl"
#include "shadow.glsl"
#include "march.glsl"

const int MARCH = 0;
const int BISECT = 1;      // a step landed inside (only where a distance is not a true bound)
const int NORMAL = 2;      // tetrahedral central differences: four taps, no axis bias
const int SHADOW = 3;      // Inigo Quilez's improved soft shadow
const int OCCLUSION = 4;   // five taps along the normal
const int DONE = 5;

void main() {
#ifdef ATLAS_TILES
    vec2 v_uv = (gl_FragCoord.xy - v_tile.xy) / v_tile.zw;
#endif
    vec3 rd = viewRay(v_uv * 2.0 - 1.0);
    vec3 ro = u_cam_pos;
    vec3 tl = -normalize(u_light_dir);
    bool shade_extra = u_original_look == 0;

    int phase = MARCH;
    int k = 0;
    int steps = 0;
    bool hit = false;
    float t = 0.0, prev = 0.0, lo = 0.0, hi = 0.0, h = 0.0;
    vec3 p = ro, n = vec3(0.0, 1.0, 0.0), nsum = vec3(0.0);
    float sha = 1.0, st = 0.02, sph = 1e10, shadow_far = 40.0;
    float occ = 0.0, sca = 1.0;
    int budget = u_max_steps + BISECT_STEPS + 4 + SHADOW_STEPS + AO_TAPS + 2;

    // Rays that miss the scene's bounding sphere cost nothing, and the rest march only through
    // it: most pixels of a typical view are sky that would otherwise march out to u_max_dist.
    float t_far = u_max_dist;
    if (u_bound.w > 0.0) {
        vec2 span = sphereSpan(ro, rd, u_bound);
        if (span.y < 0.0) { writeSky(v_uv.y); return; }     // a miss, or the sphere behind
        t = max(0.0, span.x);
        t_far = min(t_far, span.y);
    }

    for (int it = 0; it < budget; it++) {
        // the point this iteration samples, by phase
        vec3 tap = normalTap(k);
        vec3 q;
        if (phase == MARCH) q = ro + rd * t;
        else if (phase == BISECT) q = ro + rd * (0.5 * (lo + hi));
        else if (phase == NORMAL) q = p + tap * h;
        else if (phase == SHADOW) q = p + n * 2e-3 + tl * st;
        else q = p + n * occlusionTapHeight(k);

        float d = mapD(q);

        int next = phase;
        if (phase == MARCH) {
            float eps = u_hit_eps * max(1.0, t);
            if (d < -eps && steps > 0) {
                lo = prev; hi = t; k = 0; next = BISECT;
            } else if (d < eps) {
                hit = true; next = NORMAL;
            } else {
                prev = t;
                t += d * u_step_scale;
                steps++;
                if (t > t_far || steps >= u_max_steps) next = DONE;
            }
        } else if (phase == BISECT) {
            float m = 0.5 * (lo + hi);
            if (d < 0.0) hi = m; else lo = m;
            if (++k == BISECT_STEPS) { t = lo; hit = true; next = NORMAL; }
        } else if (phase == NORMAL) {
            nsum += tap * d;
            if (++k == 4) {
                n = normalize(nsum);
                next = !shade_extra ? DONE : (u_shadows != 0 ? SHADOW : (u_ao != 0 ? OCCLUSION : DONE));
            }
        } else if (phase == SHADOW) {
            if (d < 1e-4) { sha = 0.0; k = SHADOW_STEPS; }
            else {
                softShadowStep(d, sha, sph, st);
                k++;
            }
            if (k >= SHADOW_STEPS || st > shadow_far) next = u_ao != 0 ? OCCLUSION : DONE;
        } else if (phase == OCCLUSION) {
            occlusionStep(d, k, occ, sca);
            if (++k == AO_TAPS) next = DONE;
        }
        if (next != phase) {
            if (next == NORMAL) { p = ro + rd * t; h = 5e-4 * max(1.0, t); nsum = vec3(0.0); }
            if (next == SHADOW) shadow_far = shadowFar(p, tl);
            k = 0;
            phase = next;
        }
        if (phase == DONE) break;
    }

    if (!hit) { writeSky(v_uv.y); return; }
    float id;
    vec3 albedo = mapDC(p, id).yzw;
    float lambert = max(dot(n, tl), 0.0);
    vec3 col;
    if (!shade_extra) {
        col = albedo * lambert;
    } else {
        sha = u_shadows != 0 ? shadowLight(sha) : 1.0;
        float ao = u_ao != 0 ? occlusionLight(occ) : 1.0;
        col = litColour(albedo, n, rd, tl, lambert, sha, ao);
    }
    f_colour = vec4(clamp(col, 0.0, 1.0), 1.0);
    f_data = vec4(t, id, 1.0, t * dot(rd, u_cam_fwd));
}
