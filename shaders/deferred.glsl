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
// sdfcore/deferred_codegen.py puts AO_REACH (how far from a shape its occlusion rectangles
// reach), `#define PASS_...` and, for a shape's passes, its distance function and a one-shape
// mapD (the shape u_shapes[u_index], with u_shapes and u_index) before this file; the resolve
// pass gets the records alone. The sky pass fills the band and the resolve pass shades only the
// screen tiles some shape's rectangle touches: llvmpipe would run the shading for sky pixels too.
//
// Shadows and occlusion vary slowly across a surface, so their passes may run at half
// resolution (u_scale = 2): each of their pixels takes the G-buffer pixel (2x, 2y), the light
// pass folds the shapes' values into (shadow, occlusion, distance, id) there, and the resolve
// pass interpolates those between the samples around each pixel that lie on the same shape at
// about the same distance (a joint bilateral upsampling), so no shadow bleeds across a
// silhouette. Pixels (2x, 2y) get exactly the full-resolution value. Shadow and occlusion
// fragments over the sky, or over surfaces nearer than anything a shape can shadow or
// occlude, never run: each outline is drawn at that nearest depth, tested against the
// G-buffer's depth with the sky at 0 (the early depth test rejects them before the shader).

#include "camera.glsl"
#include "march.glsl"
uniform vec3 u_light_dir;
uniform float u_hit_eps;
uniform float u_max_dist;
uniform vec4 u_bound;           // the scene's bounding sphere (raymarch.glsl's u_bound)
uniform int u_scale;            // G-buffer pixels per shadow/occlusion pixel along x and y: 1 or 2


// the G-buffer (full-resolution) pixel this fragment stands for
#if defined(PASS_PRIMARY) || defined(PASS_RESOLVE) || defined(PASS_SKY)
ivec2 gbufferPixel() { return ivec2(gl_FragCoord.xy); }
#else
ivec2 gbufferPixel() { return ivec2(gl_FragCoord.xy) * u_scale; }
#endif

// the view ray through the centre of full-resolution pixel px
vec3 rayAt(ivec2 px) {
    return viewRay((vec2(px) + 0.5) / u_resolution * 2.0 - 1.0);
}

vec3 pixelRay() {
    return rayAt(gbufferPixel());
}

// The G-buffer is one float target: (ray distance, shape id or -1 for sky, normal in the
// octahedral encoding); colour comes from the shape's record, view depth from the ray. Every
// texel fetch costs llvmpipe about as much as the shading around it, so fewer is faster.
vec2 octEncode(vec3 n) {
    vec2 e = n.xy / (abs(n.x) + abs(n.y) + abs(n.z));
    return n.z >= 0.0 ? e : (1.0 - abs(e.yx)) * vec2(e.x >= 0.0 ? 1.0 : -1.0, e.y >= 0.0 ? 1.0 : -1.0);
}

vec3 octDecode(vec2 e) {
    vec3 n = vec3(e, 1.0 - abs(e.x) - abs(e.y));
    float t = max(-n.z, 0.0);
    n.xy += vec2(n.x >= 0.0 ? -t : t, n.y >= 0.0 ? -t : t);
    return normalize(n);
}

#if defined(PASS_PRIMARY) || defined(PASS_SHADOW) || defined(PASS_AO)   // one shape's passes
uniform int u_max_steps;

// the shape's bounding sphere grown by what a hit test may accept outside its surface
vec4 shapeSphere() {
    vec4 b = u_shapes[u_index].bound;
    b.w += 0.05 + 2.0 * u_hit_eps * max(1.0, length(b.xyz - u_cam_pos) + b.w);
    return b;
}

// (entry, exit) of a ray on the shape's local box (its primitive's bounds) grown by pad;
// exit < entry when it misses. The shape's inverse transform is rigid: distances keep.
vec2 boxSpan(vec3 ro, vec3 rd, float pad) {
    mat4 inv = u_shapes[u_index].inv;
    vec3 o = (inv * vec4(ro, 1.0)).xyz;
    vec3 d = mat3(inv) * rd;
    vec3 invd = 1.0 / mix(d, vec3(1e-20), lessThan(abs(d), vec3(1e-20)));
    vec3 a = (u_boxes[u_index].lo.xyz - pad - o) * invd;
    vec3 b = (u_boxes[u_index].hi.xyz + pad - o) * invd;
    vec3 near = min(a, b), far = max(a, b);
    return vec2(max(max(near.x, near.y), near.z), min(min(far.x, far.y), far.z));
}
#endif

#ifdef PASS_PRIMARY
layout(location = 0) out vec4 f_gbuffer;  // (ray distance, shape id, octahedral normal)

void main() {
    vec3 rd = pixelRay();
    vec3 ro = u_cam_pos;
    vec4 sphere = shapeSphere();
    vec2 span = sphereSpan(ro, rd, sphere);
    // the ray's part inside both the sphere and the box, grown alike: the march starts at
    // the box where it is the tighter bound (most primitives' boxes are)
    vec2 box = boxSpan(ro, rd, sphere.w - u_shapes[u_index].bound.w);
    float t = max(max(span.x, box.x), 0.0);
    float t_far = min(min(span.y, box.y), u_max_dist);
    if (t_far < t) discard;
    bool hit = false, bisect = false;
    float prev = t, step_scale = u_boxes[u_index].lo.w;     // this shape's own relaxation
    for (int i = 0; i < u_max_steps; i++) {
        float d = mapD(ro + rd * t);
        float eps = u_hit_eps * max(1.0, t);
#ifndef EXACT_DISTANCE
        if (d < -eps && i > 0) { bisect = true; break; }
#endif
        if (d < eps) { hit = true; break; }
        prev = t;
        t += d * step_scale;
        if (t > t_far) break;
    }
#ifndef EXACT_DISTANCE
    // (llvmpipe runs the block for every fragment, true or not: left out where it cannot be)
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
#endif
    if (!hit) discard;
    vec3 p = ro + rd * t;
    float h = 5e-4 * max(1.0, t);
    // raymarch.glsl's four tetrahedral taps
    vec3 nsum = vec3(0.0);
    for (int k = 0; k < 4; k++) {
        vec3 tap = normalTap(k);
        nsum += tap * mapD(p + tap * h);
    }
    gl_FragDepth = t / u_max_dist;
    // a hard union takes the colour of the shape that is nearest, which is this one: the
    // resolve pass reads it from the record of the id kept here
    f_gbuffer = vec4(t, float(u_index), octEncode(normalize(nsum)));
}
#endif

#if !defined(PASS_PRIMARY) && !defined(PASS_SKY)
uniform sampler2D u_gdata;
#endif

#if defined(PASS_SHADOW) || defined(PASS_AO)
// the primary pass's surface point and normal under this pixel; sky pixels are discarded
void surfaceAt(out vec3 p, out vec3 n) {
    ivec2 px = gbufferPixel();
    vec4 g = texelFetch(u_gdata, px, 0);
    if (g.y < 0.0) discard;
    p = u_cam_pos + rayAt(px) * g.x;
    n = octDecode(g.zw);
}
#endif

#ifdef PASS_DEPTH
// the G-buffer's depth at this pass's scale, the sky left at 0 (the clear): the shadow and
// occlusion passes test against it
void main() {
    vec4 g = texelFetch(u_gdata, gbufferPixel(), 0);
    if (g.y < 0.0) discard;
    gl_FragDepth = g.x / u_max_dist;       // as the primary pass wrote it
}
#endif

#if defined(PASS_LIGHT) || defined(PASS_RESOLVE)
uniform int u_shadows;
uniform int u_ao;

// two values in [0, 1] in one float, 12 bits each (exact integers in a float's 24 bits)
float pack2(vec2 v) {
    vec2 q = floor(clamp(v, 0.0, 1.0) * 4095.0 + 0.5);
    return q.x * 4096.0 + q.y;
}

vec2 unpack2(float f) {
    float hi = floor(f / 4096.0);
    return vec2(hi, f - hi * 4096.0) / 4095.0;
}
#endif

#ifdef PASS_LIGHT
uniform sampler2D u_shadow;
uniform sampler2D u_ao0;
uniform sampler2D u_ao1;
// (shadow and occlusion, ray distance, shape id, normal): pack2ed pairs, the normal's
// octahedral coordinates mapped to [0, 1]
layout(location = 0) out vec4 f_light;

// the shapes' shadow and occlusion values folded as raymarch.glsl folds them
void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    vec4 g = texelFetch(u_gdata, gbufferPixel(), 0);
    if (g.y < 0.0) { f_light = vec4(pack2(vec2(1.0)), 0.0, -1.0, 0.0); return; }
    float sha = shadowLight(texelFetch(u_shadow, px, 0).r);
    vec4 a0 = texelFetch(u_ao0, px, 0);
    float a1 = texelFetch(u_ao1, px, 0).r;
    float occ = 0.0, sca = 1.0;
    for (int k = 0; k < AO_TAPS; k++)
        occlusionStep(k == 0 ? a0.x : k == 1 ? a0.y : k == 2 ? a0.z : k == 3 ? a0.w : a1, k, occ, sca);
    vec2 light = vec2(u_shadows != 0 ? sha : 1.0, u_ao != 0 ? occlusionLight(occ) : 1.0);
    f_light = vec4(pack2(light), g.x, g.y, pack2(g.zw * 0.5 + 0.5));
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
    float d[AO_TAPS];
    for (int k = 0; k < AO_TAPS; k++)       // raymarch.glsl's taps
        d[k] = mapD(p + n * occlusionTapHeight(k));
    f_ao0 = vec4(d[0], d[1], d[2], d[3]);
    f_ao1 = vec4(d[4], 0.0, 0.0, 0.0);
}
#endif

#if defined(PASS_RESOLVE) || defined(PASS_SKY)
layout(location = 0) out vec4 f_colour;
layout(location = 1) out vec4 f_data;
#include "sky.glsl"
#endif

#ifdef PASS_SKY
void main() {
    writeSky(gl_FragCoord.y / u_resolution.y);
}
#endif

#ifdef PASS_RESOLVE
uniform sampler2D u_light;
uniform ivec2 u_light_last;     // the last sample inside this frame (the target may be larger)
uniform vec3 u_light_col;
uniform float u_ambient;
uniform int u_original_look;
#include "lighting.glsl"

// (shadow, occlusion) at full-resolution pixel px from the light pass's samples at pixels
// (u_scale x, u_scale y): the mean of those of the (up to) four around px that lie on px's
// shape, within 2% of its distance and facing about as its normal does (not across a
// silhouette or a crease); px on a sample takes that sample alone. A pixel with no such sample
// (a feature thinner than the sample spacing) takes the likeliest one: its shape's, nearest
// in normal and distance.
vec2 upsampledLight(ivec2 px, vec4 g) {
    ivec2 base = px / u_scale;
    ivec2 odd = px - base * u_scale;
    ivec2 last = u_light_last;
    vec2 sum = vec2(0.0), likeliest = vec2(1.0);
    float weight = 0.0, best = -1e30;
    for (int k = 0; k < 4; k++) {
        ivec2 o = ivec2(k & 1, k >> 1);
        if (o.x > odd.x || o.y > odd.y) continue;
        ivec2 q = min(base + o, last);
        vec4 s = texelFetch(u_light, q, 0);
        vec2 light = unpack2(s.x);
        // normals compared in the octahedral encoding (decoding costs a third of this pass):
        // 0.3 apart there is about 20-35 degrees, so creases part, curved surfaces do not
        vec2 turn = abs(unpack2(s.w) * 2.0 - 1.0 - g.zw);
        float bend = max(turn.x, turn.y) / 0.3;
        float gap = abs(s.y - g.x) / (0.02 * g.x);
        bool same = s.z == g.y;
        float w = same && gap <= 1.0 && bend <= 1.0 ? 1.0 : 0.0;
        sum += w * light;
        weight += w;
        float score = (same ? 4.0 : 0.0) - min(bend, 2.0) - min(gap, 2.0);
        if (score > best) { best = score; likeliest = light; }
    }
    return weight > 0.0 ? sum / weight : likeliest;
}

// raymarch.glsl's shading (the same lighting.glsl), from the G-buffer
void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    vec4 g = texelFetch(u_gdata, px, 0);
    if (g.y < 0.0) { writeSky(gl_FragCoord.y / u_resolution.y); return; }
    vec3 rd = pixelRay();
    vec3 n = octDecode(g.zw);
    vec3 albedo = u_shapes[int(g.y)].col.rgb;
    vec3 tl = -normalize(u_light_dir);
    float lambert = max(dot(n, tl), 0.0);
    vec3 col;
    if (u_original_look != 0) {
        col = albedo * lambert;
    } else {
        vec2 light = u_shadows != 0 || u_ao != 0 ? upsampledLight(px, g) : vec2(1.0);
        col = litColour(albedo, n, rd, tl, lambert, light.x, light.y);
    }
    f_colour = vec4(clamp(col, 0.0, 1.0), 1.0);
    f_data = vec4(g.x, g.y, 1.0, g.x * dot(rd, u_cam_fwd));   // as raymarch.glsl writes it
}
#endif
