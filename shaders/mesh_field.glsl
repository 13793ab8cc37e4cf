// Compute programs of the mesh exporter (sdfcore/mesh/gl_field.py). The scene's mapD / mapDC
// come from codegen.scene_map, the very functions the viewport marches, so an exported mesh
// is the surface the viewport shows. One MODE_* is defined in front of this file:
//   MODE_POINTS      distance at float32 points (N x 3 floats)
//   MODE_CELLS       distance at every sample of cubic cells of the voxel grid (the band's
//                    leaves): invocation i is sample i % SIDE^3 of cell i / SIDE^3
//   MODE_ATTRIBUTES  (distance, blended colour) and the gradient at float32 points
#include "march.glsl"

layout(local_size_x = 64) in;

uniform uint u_n;                 // invocations that do work; the rest of the last group idle

// dispatches wider than 65535 groups are folded into rows of gl_NumWorkGroups.x groups
uint invocation() {
    return gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u;
}

#if defined(MODE_POINTS) || defined(MODE_ATTRIBUTES)
layout(std430, binding = 1) readonly buffer Points { float pts[]; };
vec3 point(uint i) { return vec3(pts[3u * i], pts[3u * i + 1u], pts[3u * i + 2u]); }
#endif

#if defined(MODE_POINTS)
layout(std430, binding = 2) writeonly buffer Distances { float dist[]; };
void main() {
    uint i = invocation();
    if (i >= u_n) return;
    dist[i] = mapD(point(i));
}

#elif defined(MODE_CELLS)
layout(std430, binding = 1) readonly buffer Cells { int cells[]; };   // lower corners, voxels
layout(std430, binding = 2) writeonly buffer Distances { float dist[]; };
uniform dvec3 u_lo;               // the grid's origin and voxel in double, so that a sample's
uniform double u_h;               // float32 point is the one the torch path evaluates there
void main() {
    uint i = invocation();
    if (i >= u_n) return;
    const uint side = uint(SIDE);
    uint c = i / (side * side * side), r = i % (side * side * side);
    ivec3 g = ivec3(cells[3u * c], cells[3u * c + 1u], cells[3u * c + 2u])
              + ivec3(r / (side * side), (r / side) % side, r % side);
    dist[i] = mapD(vec3(u_lo + dvec3(g) * u_h));
}

#elif defined(MODE_ATTRIBUTES)
layout(std430, binding = 2) writeonly buffer Colours { vec4 dc[]; };  // distance, colour
layout(std430, binding = 3) writeonly buffer Gradients { vec4 grad[]; };
uniform float u_tap;              // the tetrahedral taps' reach
void main() {
    uint i = invocation();
    if (i >= u_n) return;
    vec3 p = point(i);
    float id;
    dc[i] = mapDC(p, id);
    // sum_k t_k mapD(p + h t_k) = 4 h grad + O(h^3) for the four taps t_k of normalTap
    vec3 s = vec3(0.0);
    for (int k = 0; k < 4; k++) s += normalTap(k) * mapD(p + normalTap(k) * u_tap);
    grad[i] = vec4(s / (4.0 * u_tap), 0.0);
}
#endif
