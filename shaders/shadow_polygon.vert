// A shape's shadow outline in the deferred path, drawn as a triangle fan.
uniform vec2 u_polygon[8];   // a convex polygon (NDC)
uniform float u_depth;       // window depth (0 near, 1 far): impostor_rects's "shadow_depth"
void main() { gl_Position = vec4(u_polygon[gl_VertexID], 2.0 * u_depth - 1.0, 1.0); }
