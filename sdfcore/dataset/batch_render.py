"""Many images per draw-and-readback: a tile atlas rendered by one dataset-wide program.

Random CSG scenes almost never share a structure (17 types x 3 operations per slot), so one
program per ``Scene.structure_key`` would compile for nearly every image. Instead this module
generates, from the same GLSL library as ``codegen``, one *slot* program per (slot count, shape
types, operations): the scene map loops over the shapes in the uniform block and dispatches on
each slot's type and operation. Every image of a dataset then shares one program and differs
only in uniform data; images are drawn as tiles of one large framebuffer, all the tiles of one
program in one instanced draw (``atlas_draw``), and read back at once.

A tile's pixels depend neither on its neighbours nor on where it sits: its rays come from
gl_FragCoord relative to the tile (exact), not from an interpolated varying (which had rounded
differently by position: a level on ~1% of pixels). ``generate`` still puts image k at tile
``k % tiles``.
"""
from __future__ import annotations

import functools
import math
import weakref
from dataclasses import dataclass, field

import numpy as np

from .. import codegen
from ..scene import OP_FUNCTIONS, Op, Scene
from . import atlas_draw

FLOATS_PER_SLOT = codegen.FLOATS_PER_SHAPE + 4   # + vec4 kind (type case, operation)
ATLAS_PIXELS = 2048 * 2048                        # framebuffer size limit per batch
MAX_TILES = 256
TYPE_BLOCKS = 4                                   # see BatchRenderer.scene_key
MIN_BLOCK = 4                                     # types per block at least
SIGNED_OPS = (int(Op.UNION), int(Op.INTERSECT), int(Op.SUBTRACT))   # one opUnion in slotOp


def slot_map_source(types: tuple[int, ...], ops: tuple[int, ...], slots: int,
                    unroll: bool = False, capacity: int | None = None) -> str:
    """mapD / mapDC over a tile's shapes (at most `slots`) of the given primitive types and ops:
    the v_count shapes from v_base of a Shapes block of `capacity` (atlas_draw: every tile of a
    draw has its shapes in one block)."""
    from .. import primitives as prims
    lines = ["struct SlotShape { mat4 inv; vec4 dims[3]; vec4 col; vec4 bound; vec4 kind; };",
             f"layout(std140) uniform Shapes {{ SlotShape u_shapes[{capacity or slots}]; }};",
             "flat in int v_count;      // the tile's shapes, from v_base (atlas_tiles.vert)",
             "flat in int v_base;", "",
             "float slotDistance(int i, vec3 p) {",
             "    vec3 q = (u_shapes[i].inv * vec4(p, 1.0)).xyz;",
             "    int t = int(u_shapes[i].kind.x + 0.5);"]
    for case, index in enumerate(types):
        p = prims.get(index)
        args = ", ".join(["q"] + [f"u_shapes[i].dims[{s.index // 4}].{'xyzw'[s.index % 4]}"
                                  for s in p.slots])
        lines.append(f"    if (t == {case}) return {p.fn}({args});   // {p.name}")
    lines += [f"    return {codegen.EMPTY:.1f};", "}", ""]
    # Intersect and subtract are unions of negated arguments, exactly in floating point
    # (negation commutes with every rounding in opUnion), so one opUnion call serves the three
    # operations of ops.glsl: on llvmpipe three calls would cost three, whatever the branch.
    lines += ["vec2 slotOp(int op, float acc, float d, float k) {",
              "    float sa = op == 0 ? 1.0 : -1.0;        // union +, intersect and subtract -",
              "    float sd = op == 2 ? 1.0 : sa;",
              "    vec2 r = opUnion(sa * acc, sd * d, k);",
              "    r.x *= sa;"]
    for op in ops:
        if op not in SIGNED_OPS:
            lines.append(f"    if (op == {op}) r = {OP_FUNCTIONS[Op(op)]}(acc, d, k);")
    lines += ["    return r;", "}", ""]
    # No bounding-sphere culling here, unlike codegen: llvmpipe runs both sides of every branch
    # (an if only masks lanes), so a skipped distance costs what an evaluated one does, and the
    # sphere's distance, a looser lower bound, only shortened the steps of rays passing nearby.
    body = """
        int s = v_base + @;
        vec2 r = slotOp(int(u_shapes[s].kind.y + 0.5), acc, slotDistance(s, p), u_shapes[s].col.w);
        acc = r.x;COLOUR"""
    colour = ("\n        col = mix(col, u_shapes[s].col.rgb, r.y);"
              "\n        if (r.y > 0.5) id = float(@);")

    def fold(with_colour: bool) -> str:
        b = body.replace("COLOUR", colour if with_colour else "")
        if not unroll:
            return f"    for (int i = 0; i < v_count; i++) {{{b.replace('@', 'i')}\n    }}"
        return "\n".join(f"    if ({j} < v_count) {{{b.replace('@', str(j))}\n    }}"
                         for j in range(slots))

    lines.append("float mapD(vec3 p) {\n    float acc = %.1f;\n" % codegen.EMPTY + fold(False)
                 + "\n    return acc;\n}\n")
    lines.append("vec4 mapDC(vec3 p, out float id) {\n    float acc = %.1f;\n" % codegen.EMPTY
                 + "    vec3 col = vec3(1.0); id = -1.0;\n" + fold(True)
                 + "\n    return vec4(acc, col);\n}\n")
    return "\n".join(lines)


def slot_fragment_source(types, ops, slots, capacity: int | None = None) -> str:
    from .. import primitives as prims
    names = ({prims.get(t).fn for t in types} | {"opUnion"}
             | {OP_FUNCTIONS[Op(o)] for o in ops if o not in SIGNED_OPS})
    return (codegen.GLSL_VERSION + "#define ATLAS_TILES\nprecision highp float;\n\n"
            + codegen.select(names) + "\n"
            + slot_map_source(tuple(types), tuple(ops), slots, capacity=capacity) + "\n"
            + codegen.shader_text("raymarch.glsl"))


@dataclass(frozen=True)
class SlotProgramKey:
    """A family of slot programs: its types, operations and slots; with blocks > 1 each image
    is drawn by the program of only the type blocks it uses (BatchRenderer.scene_key)."""
    types: tuple[int, ...]
    ops: tuple[int, ...]
    slots: int
    blocks: int = 1
    exact_up_to: int = 0     # a scene of at most this many distinct types: a program of just them


def pack_slots(scene: Scene, key: SlotProgramKey) -> np.ndarray:
    """Uniform-block contents for one scene, float32 (slots, 40): codegen's layout + kind."""
    data = np.zeros((key.slots, FLOATS_PER_SLOT), np.float32)
    shapes = scene.visible_shapes()
    if len(shapes) > key.slots:
        raise ValueError(f"scene has {len(shapes)} shapes; the program holds {key.slots}")
    if shapes:
        data[:len(shapes), :codegen.FLOATS_PER_SHAPE] = codegen.pack_shapes(scene)[:len(shapes)]
    for i, s in enumerate(shapes):
        if s.index not in key.types:
            raise ValueError(f"shape {s.index} is not among the program's types {key.types}")
        if int(s.op) not in key.ops:
            raise ValueError(f"operation {int(s.op)} is not among the program's {key.ops}")
        data[i, 36] = key.types.index(s.index)
        data[i, 37] = int(s.op)
    return data


def atlas_grid(width: int, height: int) -> tuple[int, int]:
    """(columns, rows) of tiles per batch for this image size; depends on the size only."""
    n = max(1, min(MAX_TILES, ATLAS_PIXELS // (width * height)))
    cols = max(1, min(n, 2048 // width))
    rows = max(1, min(n // cols, 2048 // height))
    return cols, rows


class BatchRenderer:
    """Renders lists of scenes into (B, H, W, 3) uint8 arrays through tile atlases."""

    def __init__(self, renderer=None, scissor: bool = True):
        from ..render import default_renderer
        self.scissor = scissor          # False shades whole tiles (same pixels, slower)
        self.renderer = renderer or default_renderer()
        self.ctx = self.renderer.ctx
        # programs are shared by every BatchRenderer on this context (they cost a compile each)
        self._programs: dict[tuple, object] = _PROGRAMS.setdefault(self.ctx, {})
        self._atlas: dict[tuple, tuple] = {}
        self._skies: dict[tuple, np.ndarray] = {}
        self.compiles = 0
        align = self.ctx.info.get("GL_UNIFORM_BUFFER_OFFSET_ALIGNMENT", 256)
        self._align = max(16, int(align))
        self._capacity = atlas_draw.shape_capacity(self.ctx)

    def program(self, key: SlotProgramKey):
        prog = self._programs.get(_key_tuple(key))
        if prog is None:
            from ..render import ShaderError
            try:
                prog = self.ctx.program(
                    vertex_shader=atlas_draw.vertex_source(),
                    fragment_shader=slot_fragment_source(*_key_tuple(key),
                                                         capacity=self._capacity))
            except Exception as e:  # the driver's log is the useful part
                raise ShaderError(str(e)) from e
            self._programs[_key_tuple(key)] = prog
            self.compiles += 1
        return prog

    def _framebuffer(self, width, height, masks, tag="atlas"):
        key = (width, height, masks, tag)
        if key not in self._atlas:
            colour = self.ctx.texture((width, height), 4)
            attachments = [colour]
            data = None
            if masks:
                data = self.ctx.texture((width, height), 4, dtype="f4")
                attachments.append(data)
            self._atlas[key] = (self.ctx.framebuffer(attachments), colour, data)
        return self._atlas[key]

    def _sky(self, pkey: SlotProgramKey, scene: Scene, width: int, height: int) -> np.ndarray:
        """The background a missed ray shows, (H, W, 3) top row first: it depends only on the
        pixel and the sky colours, so it is drawn once (by this program, zero shapes)."""
        st = scene.settings
        key = (pkey, width, height, tuple(st.sky_bottom), tuple(st.sky_top))
        sky = self._skies.get(key)
        if sky is None:
            fbo = self._framebuffer(width, height, False, tag="sky")[0]
            fbo.use()
            fbo.scissor = None
            fbo.viewport = (0, 0, width, height)
            values = self.renderer.uniform_values(scene, width, height)
            whole = (0, 0, width, height)
            per_tile = [(whole, whole, (0.0, 0.0, 0.0, 0.0), 1.0)]
            empty = np.zeros((0, FLOATS_PER_SLOT), np.float32)
            ubo = self._draw_tiles([(pkey, values, [0])], empty, np.zeros(1, int),
                                   np.zeros(1, int), per_tile, (width, height))
            try:
                rgba = np.frombuffer(fbo.read(components=4), np.uint8).reshape(height, width, 4)
            finally:
                ubo.release()
            sky = self._skies[key] = np.ascontiguousarray(rgba[::-1, :, :3])
        return sky

    def scene_key(self, key: SlotProgramKey, scene: Scene) -> SlotProgramKey:
        """The program that draws `scene`: the family's types in the blocks the scene uses.

        llvmpipe evaluates every type a program holds at every step, so a program of only the
        types an image needs is faster, but one per type set would compile thousands. The
        family's types are dealt into `key.blocks` fixed blocks; an image gets the union of the
        blocks holding its types (at most 2^blocks - 1 programs; 1-4 of 17 types: 20% less
        render time). The choice depends on the scene alone, so an image always comes from the
        same program; and the programs compute the same numbers (same code per type, same fold).
        """
        return self.key_for_types(key, {s.index for s in scene.visible_shapes()})

    @staticmethod
    def key_for_types(key: SlotProgramKey, present) -> SlotProgramKey:
        """scene_key for a scene whose visible shapes have the primitive types `present`.
        With `exact_up_to`, a scene of that few types gets a program of those types alone: a
        step of a one-shape scene then evaluates one distance, not its block's four or five
        (the hypothesis search draws thousands of such tiles and compiles 17 such programs)."""
        present = set(present)
        if 0 < len(present) <= key.exact_up_to and present <= set(key.types):
            return SlotProgramKey(tuple(t for t in key.types if t in present), key.ops, key.slots)
        n = max(1, min(key.blocks, len(key.types) // MIN_BLOCK))
        if n == 1:
            return SlotProgramKey(key.types, key.ops, key.slots)
        used = {b for b in range(n) if present & set(key.types[b::n])}
        types = tuple(t for i, t in enumerate(key.types) if i % n in used)
        return SlotProgramKey(types or key.types[:1], key.ops, key.slots)

    def write_uniforms(self, prog, values: dict) -> None:
        """Set the uniforms whose value differs from the last one written to this program
        (tiles of one batch share most of them: writing all cost more than drawing)."""
        last = _LAST_UNIFORMS.setdefault(self.ctx, {}).setdefault(prog.glo, {})
        for name, value in values.items():
            if last.get(name, _UNSET) == value:
                continue
            member = prog.get(name, None)   # the compiler drops uniforms a program does not use
            if member is not None:
                member.value = value
            last[name] = value

    # --- what a tile shows; a subclass may show a window of the camera's frame instead --------
    def tile_parts(self, scene: Scene, width: int, height: int):
        """(uniforms shared by tiles, step scale, bounding sphere): tiles with equal shared
        uniforms and one program are one draw."""
        values = self.renderer.uniform_values(scene, width, height)
        scale = values.pop("u_step_scale")
        bound = values.pop("u_bound")
        return values, scale, bound

    def tile_rect(self, scene: Scene, width: int, height: int):
        return screen_rect(scene, width, height)

    def _program_for(self, key: SlotProgramKey):
        prog = self.program(key)
        prog["Shapes"].binding = 0
        prog["Tiles"].binding = 1
        return prog, self.renderer.vao_for(prog)

    def render(self, scenes: list[Scene], width: int, height: int, key: SlotProgramKey,
               tiles: list[int] | None = None, masks: bool = False):
        """Colour (B, H, W, 3) uint8 and, with masks, shape id + 1 per pixel (B, H, W) uint8.

        `tiles` gives each scene's tile in the atlas (default: in order); a new atlas pass
        starts whenever a tile index does not increase.
        """
        cols, rows = atlas_grid(width, height)
        per_atlas = cols * rows
        n = len(scenes)
        if tiles is None:
            tiles = [i % per_atlas for i in range(n)]
        if len(tiles) != n or any(not 0 <= t < per_atlas for t in tiles):
            raise ValueError(f"need one tile index in 0..{per_atlas - 1} per scene")
        out = np.empty((n, height, width, 3), np.uint8)
        ids = np.zeros((n, height, width), np.uint8) if masks else None
        start = 0
        while start < n:
            end = start + 1
            while end < n and tiles[end] > tiles[end - 1]:
                end += 1
            batch = self.prepare(scenes[start:end], tiles[start:end], width, height, key, masks)
            self.submit(batch)
            self.collect(batch, out[start:end], ids[start:end] if masks else None)
            start = end
        return out, ids

    # --- one atlas pass in three steps, so a caller can overlap them ---------------------------
    # prepare (CPU only) -> submit (draw calls; llvmpipe starts rendering on its own threads) ->
    # collect (waits without holding the GIL, reads back, composites). `generate` prepares the
    # next batch and encodes the last one's PNGs while llvmpipe renders this one.
    def prepare(self, scenes, tiles, width: int, height: int, key: SlotProgramKey,
                masks: bool = False) -> "AtlasBatch":
        """Everything about one atlas pass that needs no GL: rectangles, each image's program,
        the uniform-block data."""
        cols, rows = atlas_grid(width, height)
        if (not scenes or len(tiles) != len(scenes) or any(b <= a for a, b in zip(tiles, tiles[1:]))
                or not 0 <= tiles[0] <= tiles[-1] < cols * rows):
            raise ValueError("one atlas pass needs increasing tile indices inside the atlas")
        keys = [self.scene_key(key, sc) for sc in scenes]
        counts = np.array([len(sc.visible_shapes()) for sc in scenes], int)
        first = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int)
        shapes = np.zeros((int(counts.sum()), FLOATS_PER_SLOT), np.float32)
        for j, (sc, k) in enumerate(zip(scenes, keys)):
            shapes[first[j]:first[j] + counts[j]] = pack_slots(sc, k)[:counts[j]]
        # Only the screen rectangle that can show a surface is shaded (a scissor per tile); the
        # rest of the tile is sky, copied from the program's own sky. The shaded pixels are the
        # ones a full draw computes, so the picture is the same, for a fraction of the cost.
        rects = [self.tile_rect(sc, width, height) if self.scissor else (0, 0, width, height)
                 for sc in scenes]
        return AtlasBatch(list(scenes), list(tiles), width, height, cols, rows, keys, shapes,
                          first, counts, rects, masks)

    def submit(self, b: "AtlasBatch") -> None:
        """Issue the pass's draws (one per program and shared uniforms, ``atlas_draw``);
        llvmpipe starts on them at once."""
        b.skies = [self._sky(k, sc, b.width, b.height) for k, sc in zip(b.keys, b.scenes)]
        size = (b.cols * b.width, b.rows * b.height)
        fbo = self._framebuffer(*size, b.masks)[0]
        fbo.use()
        fbo.scissor = None
        fbo.viewport = (0, 0, *size)
        groups: dict = {}
        per_tile = [None] * len(b.scenes)
        seen: dict = {}
        for j, (sc, t, rect, k) in enumerate(zip(b.scenes, b.tiles, b.rects, b.keys)):
            if rect is None:
                continue
            shared, scale, bound = self.tile_parts(sc, b.width, b.height)
            sk = seen.get(id(shared))
            if sk is None:       # the dict is kept below, so its id is not reused meanwhile
                sk = seen[id(shared)] = (tuple(sorted(shared.items())), shared)
            g = groups.setdefault((k, sk[0]), (k, sk[1], []))
            g[2].append(j)
            x, y = atlas_draw.tile_origin(t, b.cols, b.width, b.height)
            per_tile[j] = ((x + rect[0], y + rect[1], rect[2], rect[3]),
                           (x, y, b.width, b.height), bound, scale)
        try:
            b.ubo = self._draw_tiles(list(groups.values()), b.shapes, b.first, b.counts,
                                     per_tile, size)
            gl_flush()
        except BaseException:
            self.discard(b)
            raise

    def _draw_tiles(self, groups, shapes, first, counts, per_tile, atlas_size):
        """Draw [(program key, shared uniforms, [tile j, ...])] into the bound framebuffer;
        returns the uniform buffer (the caller frees it once the pass is read back)."""
        import moderngl
        items = {i: js for i, (_k, _v, js) in enumerate(groups)}
        draws = list(atlas_draw.plan_draws(items, counts, self._capacity))
        data, offsets = atlas_draw.pack_pass(draws, shapes, first, counts, per_tile,
                                             self._align, self._capacity)
        ubo = self.ctx.buffer(data.tobytes())
        try:
            tiles_size = atlas_draw.MAX_TILES_PER_DRAW * atlas_draw.TILE_FLOATS * 4
            shapes_size = self._capacity * atlas_draw.SLOT_BYTES
            for (i, _js), (tiles_at, shapes_at, n) in zip(draws, offsets):
                k, shared, _ = groups[i]
                prog, vao = self._program_for(k)
                self.write_uniforms(prog, shared)
                self.write_uniforms(prog, {"u_atlas": (float(atlas_size[0]),
                                                       float(atlas_size[1]))})
                ubo.bind_to_uniform_block(1, offset=tiles_at, size=tiles_size)
                ubo.bind_to_uniform_block(0, offset=shapes_at, size=shapes_size)
                vao.render(mode=moderngl.TRIANGLE_STRIP, vertices=4, instances=n)
        except BaseException:
            ubo.release()
            raise
        return ubo

    def collect(self, b: "AtlasBatch", out=None, ids=None):
        """Wait for the pass, read it back once, cut the tiles out: (out, ids) as `render`."""
        n = len(b.scenes)
        if out is None:
            out = np.empty((n, b.height, b.width, 3), np.uint8)
        if ids is None and b.masks:
            ids = np.zeros((n, b.height, b.width), np.uint8)
        fbo = self._framebuffer(b.cols * b.width, b.rows * b.height, b.masks)[0]
        try:
            gl_finish()             # the GIL is free meanwhile: other threads encode PNGs
            used_rows = b.tiles[-1] // b.cols + 1
            shape = (used_rows * b.height, b.cols * b.width, 4)
            region = (0, 0, b.cols * b.width, used_rows * b.height)
            rgba = np.frombuffer(fbo.read(viewport=region, components=4), np.uint8).reshape(shape)
            d = None
            if b.masks:
                d = np.frombuffer(fbo.read(viewport=region, components=4, attachment=1,
                                           dtype="f4"), np.float32).reshape(shape)
        finally:
            self.discard(b)
        w, h = b.width, b.height
        for j, (t, rect) in enumerate(zip(b.tiles, b.rects)):
            out[j] = b.skies[j]
            if ids is not None:
                ids[j] = 0
            if rect is None:
                continue
            rx, ry, rw, rh = rect
            x, y = (t % b.cols) * w + rx, (t // b.cols) * h + ry
            top = h - ry - rh                       # the rectangle's first row, top-down
            out[j, top:top + rh, rx:rx + rw] = rgba[y:y + rh, x:x + rw, :3][::-1]
            if ids is not None:
                tile = d[y:y + rh, x:x + rw][::-1]
                ids[j, top:top + rh, rx:rx + rw] = np.where(
                    tile[..., 2] > 0.5, tile[..., 1] + 1.5, 0).astype(np.uint8)
        return out, ids

    def discard(self, b: "AtlasBatch") -> None:
        """Free a submitted pass's uniform buffer (collect does; so must a failed caller)."""
        if b.ubo is not None:
            b.ubo.release()
            b.ubo = None


@dataclass(eq=False)
class AtlasBatch:
    """One atlas pass between prepare, submit and collect."""
    scenes: list
    tiles: list
    width: int
    height: int
    cols: int
    rows: int
    keys: list
    shapes: np.ndarray          # (total, FLOATS_PER_SLOT): tile j's from first[j], counts[j] rows
    first: np.ndarray
    counts: np.ndarray
    rects: list
    masks: bool
    skies: list = field(default_factory=list)
    ubo: object = None


# llvmpipe renders on its own threads once draws are flushed; moderngl has no flush, and its
# read-back waits holding the GIL. These two, called through ctypes (which releases the GIL),
# start the work early and wait for it while Python threads run. Without them (no libOpenGL),
# the read-back still waits, only less politely.
@functools.cache
def _gl_entry(name: str):
    import ctypes
    for lib in ("libOpenGL.so.0", "libGL.so.1"):
        try:
            fn = getattr(ctypes.CDLL(lib), name)
        except (OSError, AttributeError):
            continue
        fn.restype, fn.argtypes = None, []
        return fn
    return lambda: None


def gl_flush() -> None:
    _gl_entry("glFlush")()


def gl_finish() -> None:
    _gl_entry("glFinish")()


_UNIT_CUBE = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], float)


def screen_rect(scene: Scene, width: int, height: int, pad: int = 2, window=None, basis=None):
    """Pixel rectangle (x, y, w, h), GL's bottom-left origin, outside which no ray can hit.

    Every surface lies inside the union shapes' boxes (intersect and subtract only remove),
    grown by ``scene.blend_reach`` (smooth unions bulge). Each shape's local
    bounding box, rotated and moved as the shape is, projects to a convex polygon holding the
    shape's image. None when nothing is on screen; the whole tile when a box reaches behind
    the camera or a shape is unbounded. `window` (ox, oy, hx, hy): the tile shows that part of
    the view, in tangent units (a ray of tile NDC (x, y) goes along f + (ox + x hx) r +
    (oy + y hy) u); default the camera's whole frame.
    """
    p = projected_box_corners(scene, basis)
    if p is None:
        return None
    if isinstance(p, str):
        return (0, 0, width, height)
    if window is None:
        tan = math.tan(math.radians(scene.camera.fov_y) / 2)
        window = (0.0, 0.0, tan * width / height, tan)
    return tangent_rect(p, window, width, height, pad)


def tangent_rect(p: np.ndarray, window, width: int, height: int, pad: int = 2):
    """The pixel rectangle (x, y, w, h), GL's origin, holding tangent-space points p (N, 2)
    seen through `window` (ox, oy, hx, hy); None when it falls outside the tile."""
    ox, oy, hx, hy = window
    x = (p[:, 0] - ox) / hx
    y = (p[:, 1] - oy) / hy
    x0 = max(0, math.floor((x.min() + 1) / 2 * width) - pad)
    x1 = min(width, math.ceil((x.max() + 1) / 2 * width) + pad)
    y0 = max(0, math.floor((y.min() + 1) / 2 * height) - pad)
    y1 = min(height, math.ceil((y.max() + 1) / 2 * height) + pad)
    if x1 <= x0 or y1 <= y0:
        return None
    return (x0, y0, x1 - x0, y1 - y0)


def projected_box_corners(scene: Scene, basis=None):
    """The union shapes' grown local boxes' corners in tangent units (x / z, y / z on the
    camera's right and up axes), (N, 2); None when no shape is visible; 'all' when a box
    reaches behind the camera or a shape is unbounded."""
    from ..scene import blend_reach
    cam = scene.camera
    f, r, u = basis if basis is not None else cam.basis()
    pts = []
    shapes = scene.visible_shapes()
    grow = blend_reach(shapes) + 1e-3
    for s in shapes:
        if s.op != Op.UNION:
            continue
        lo, hi = (np.asarray(v, float) for v in s.primitive.bounds(s.dims))
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            return "all"
        local = (lo - grow) + _UNIT_CUBE * (hi - lo + 2 * grow)
        rel = local @ s.rotation_matrix().T + np.asarray(s.position) - np.asarray(cam.position)
        z = rel @ f
        if z.min() <= 1e-3:
            return "all"
        pts.append(np.stack([(rel @ r) / z, (rel @ u) / z], 1))
    if not pts:
        return None
    return np.concatenate(pts)


def _key_tuple(key: SlotProgramKey):
    return key.types, key.ops, key.slots


def key_for(scenes: list[Scene]) -> SlotProgramKey:
    """The smallest slot program that renders all the scenes."""
    types = sorted({s.index for sc in scenes for s in sc.visible_shapes()})
    ops = sorted({int(s.op) for sc in scenes for s in sc.visible_shapes()} | {0})
    slots = max([len(sc.visible_shapes()) for sc in scenes] + [1])
    return SlotProgramKey(tuple(types), tuple(ops), slots)


_PROGRAMS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()   # per GL context
# the values last written to each slot program's uniforms (all writes go through write_uniforms)
_LAST_UNIFORMS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()
_UNSET = object()
_DEFAULT: BatchRenderer | None = None


def default_batch_renderer() -> BatchRenderer:
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = BatchRenderer()
    return _DEFAULT


def render_batch(scenes: list[Scene], resolution=(128, 128), masks: bool = False,
                 key: SlotProgramKey | None = None, renderer: BatchRenderer | None = None):
    """Render scenes to uint8 (B, H, W, 3); with masks=True returns (images, ids (B, H, W)).

    ids holds the visible shape's index + 1 per pixel, 0 where no surface is hit. `key`
    (default: fitted to these scenes) selects the slot program; pass one key for a whole
    dataset so every image comes from the same program.
    """
    if isinstance(resolution, int):
        resolution = (resolution, resolution)
    w, h = (int(v) for v in resolution)
    scenes = list(scenes)
    if not scenes:
        empty = np.zeros((0, h, w, 3), np.uint8)
        return (empty, np.zeros((0, h, w), np.uint8)) if masks else empty
    br = renderer or default_batch_renderer()
    images, ids = br.render(scenes, w, h, key or key_for(scenes), masks=masks)
    return (images, ids) if masks else images
