// Tiles of an atlas, one instance each (sdfcore/dataset/atlas_draw.py): a quad over the tile's
// shaded rectangle. One draw then shades every tile of one slot program: llvmpipe's fixed work per
// draw (about 0.3 ms) had cost more than the shading of a small tile. The rasteriser still skips
// every pixel outside the rectangles, as the old per-tile scissor did.
// MAX_TILES is defined by the program's builder.
struct TileRecord {
    vec4 rect;      // the shaded rectangle: x, y, width, height in atlas pixels
    vec4 tile;      // the tile's origin and size in atlas pixels
    vec4 bound;     // raymarch.glsl's u_bound for this tile
    vec4 extra;     // step scale, shape count, the tile's first shape in the Shapes block
};
layout(std140) uniform Tiles { TileRecord u_tiles[MAX_TILES]; };
uniform vec2 u_atlas;           // the atlas framebuffer's size in pixels

flat out vec4 v_tile;
flat out vec4 v_bound;
flat out float v_step_scale;
flat out int v_count;
flat out int v_base;

void main() {
    TileRecord t = u_tiles[gl_InstanceID];
    // a triangle strip over the rectangle: corners (0,0) (1,0) (0,1) (1,1); integer corners
    // cover exactly the rectangle's pixels
    vec2 corner = vec2(float(gl_VertexID & 1), float(gl_VertexID >> 1));
    gl_Position = vec4((t.rect.xy + corner * t.rect.zw) / u_atlas * 2.0 - 1.0, 0.0, 1.0);
    v_tile = t.tile;
    v_bound = t.bound;
    v_step_scale = t.extra.x;
    v_count = int(t.extra.y + 0.5);
    v_base = int(t.extra.z + 0.5);
}
