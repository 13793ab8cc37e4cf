// One triangle covering the viewport, no vertex buffer: the single pass, the probe and the
// deferred path's full-screen passes (sdfcore/codegen.py VERTEX_SOURCE).
out vec2 v_uv;
void main() {
    vec2 pos = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    v_uv = pos;
    gl_Position = vec4(pos * 2.0 - 1.0, 0.0, 1.0);
}
