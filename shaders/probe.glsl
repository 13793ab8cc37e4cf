// The scene's distance and colour at points stored in a float texture, one point a pixel
// (render.Renderer.probe): the GL twin of the torch evaluator, for the parity tests.
// codegen.probe_source puts the scene's generated mapDC before this file.
uniform sampler2D u_points;
layout(location = 0) out vec4 f_out;
layout(location = 1) out vec4 f_id;
void main() {
    vec3 p = texelFetch(u_points, ivec2(gl_FragCoord.xy), 0).xyz;
    float id;
    f_out = mapDC(p, id);
    f_id = vec4(id);
}
