// A shape's screen rectangle in the deferred path (sdfcore/deferred_codegen.py impostor_rects).
uniform vec4 u_rect;   // normalised device coordinates (x0, y0, x1, y1)
uniform float u_depth; // window depth (0 near, 1 far): impostor_rects's "ao_depth"
void main() {
    // a triangle strip over the rectangle: corner bits of the vertex index
    vec2 c = vec2(gl_VertexID & 1, gl_VertexID >> 1);
    gl_Position = vec4(mix(u_rect.xy, u_rect.zw, c), 2.0 * u_depth - 1.0, 1.0);
}
