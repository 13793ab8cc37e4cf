// The deferred resolve pass's screen tiles (corners in normalised device coordinates).
in vec2 in_pos;
void main() { gl_Position = vec4(in_pos, 0.0, 1.0); }
