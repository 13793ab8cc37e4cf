// The interpreter: one shader for every scene, looping over the shapes in the uniform block and
// switching on their type and operation at run time (bench/render.py measures the specialised
// shader's gain against it). codegen.interpreter_source defines MAX_SHAPES and EMPTY and puts
// the table-driven primitiveDistance and fold switches before this file.
struct ShapeData { mat4 inv; vec4 dims[3]; vec4 col; vec4 meta; };
layout(std140) uniform Shapes { ShapeData u_shapes[MAX_SHAPES]; };
uniform int u_count;

float shapeDistance(int i, vec3 p) {
    vec3 q = (u_shapes[i].inv * vec4(p, 1.0)).xyz;
    float dm[12];
    for (int j = 0; j < 12; j++) dm[j] = u_shapes[i].dims[j / 4][j % 4];
    return primitiveDistance(int(u_shapes[i].meta.x), q, dm);
}

float mapD(vec3 p) {
    float acc = EMPTY;
    for (int i = 0; i < u_count; i++)
        acc = fold(acc, shapeDistance(i, p), int(u_shapes[i].meta.y), u_shapes[i].col.w).x;
    return acc;
}

vec4 mapDC(vec3 p, out float id) {
    float acc = EMPTY; vec3 col = vec3(1.0); id = -1.0;
    for (int i = 0; i < u_count; i++) {
        vec2 r = fold(acc, shapeDistance(i, p), int(u_shapes[i].meta.y), u_shapes[i].col.w);
        acc = r.x; col = mix(col, u_shapes[i].col.rgb, r.y);
        if (r.y > 0.5) id = float(i);
    }
    return vec4(acc, col);
}
