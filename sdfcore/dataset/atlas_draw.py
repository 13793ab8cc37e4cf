"""One atlas pass in a few instanced draws: every tile of a slot program at once.

Each tile used to be a draw of its own (a viewport, a scissor, a uniform-block range and two
uniforms per tile). llvmpipe charges a fixed ~0.3 ms of work per draw, more than the shading of
a 32x32 hypothesis tile, so the explain search spent most of its render time on draws, not on
pixels. Here the tiles a program draws with the same shared uniforms become the instances of
one draw (``shaders/atlas_tiles.vert``): a quad over each tile's shaded rectangle (so the
rasteriser still skips what the scissor skipped), the per-tile values (rectangle, bounding
sphere, step scale, shape count and first shape) in a `Tiles` uniform block, every tile's
shapes back to back in the `Shapes` block, both cut from one buffer per pass.
"""
from __future__ import annotations

import numpy as np

from .. import codegen

TILE_FLOATS = 16              # TileRecord: four vec4s
MAX_TILES_PER_DRAW = 256      # the Tiles block's array (16 KiB, the least GL 3.3 promises)
SLOT_BYTES = (codegen.FLOATS_PER_SHAPE + 4) * 4


def shape_capacity(ctx) -> int:
    """Shapes one draw's Shapes block holds: the driver's block size (64 KiB at most used)."""
    size = int(ctx.info.get("GL_MAX_UNIFORM_BLOCK_SIZE", 16384))
    return min(65536, size) // SLOT_BYTES


def vertex_source() -> str:
    return (codegen.GLSL_VERSION + f"#define MAX_TILES {MAX_TILES_PER_DRAW}\n"
            + codegen.shader_text("atlas_tiles.vert"))


def tile_origin(tile: int, cols: int, width: int, height: int) -> tuple[int, int]:
    """A tile's lower-left corner in atlas pixels (row 0 of the atlas at the bottom)."""
    return (tile % cols) * width, (tile // cols) * height


def plan_draws(items, counts, capacity: int):
    """Split each group's tiles into draws that fit the blocks.

    items: {group: [tile index j, ...]}; counts[j]: tile j's shapes. Yields (group, [j, ...])."""
    for group, js in items.items():
        chunk, used = [], 0
        for j in js:
            c = int(counts[j])
            if chunk and (used + c > capacity or len(chunk) == MAX_TILES_PER_DRAW):
                yield group, chunk
                chunk, used = [], 0
            chunk.append(j)
            used += c
        if chunk:
            yield group, chunk


def pack_pass(draws, shapes: np.ndarray, first: np.ndarray, counts: np.ndarray, per_tile,
              align: int, capacity: int):
    """The pass's uniform buffer contents and each draw's (tiles offset, shapes offset, n).

    draws: [(group, [j, ...])]; shapes: (total, FLOATS_PER_SLOT) float32 rows, tile j's at
    first[j]:first[j] + counts[j]; per_tile[j]: (rect_xywh, tile_xywh, bound4, step_scale).
    Each draw's two segments start aligned; a bound range may run past its data into the next
    segment (the shader reads only its own), so only the end of the buffer is padded."""
    def aligned(n):
        return -(-n // align) * align
    parts, offsets, at = [], [], 0
    for _group, js in draws:            # plan_draws yields no empty draw
        rec = np.zeros((len(js), TILE_FLOATS), np.float32)
        rows = []
        base = 0
        for i, j in enumerate(js):
            rect, tile, bound, scale = per_tile[j]
            rec[i, 0:4] = rect
            rec[i, 4:8] = tile
            rec[i, 8:12] = bound
            rec[i, 12:15] = (scale, counts[j], base)
            rows.append(shapes[first[j]:first[j] + counts[j]])
            base += int(counts[j])
        tiles_at = at
        parts.append((tiles_at, rec.ravel()))
        at = aligned(tiles_at + rec.nbytes)
        shapes_at = at
        block = np.concatenate(rows)
        parts.append((shapes_at, block.ravel()))
        at = aligned(shapes_at + max(block.nbytes, 16))
        offsets.append((tiles_at, shapes_at, len(js)))
    total = at
    if offsets:
        total = max(total, offsets[-1][0] + MAX_TILES_PER_DRAW * TILE_FLOATS * 4,
                    offsets[-1][1] + capacity * SLOT_BYTES)
    data = np.zeros(max(total, 16) // 4 + 1, np.float32)
    for start, values in parts:
        data[start // 4:start // 4 + values.size] = values
    return data, offsets
