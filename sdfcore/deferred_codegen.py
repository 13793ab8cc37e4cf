"""GLSL and screen regions for the deferred renderer: hard-union scenes drawn one shape per draw.

llvmpipe never skips the body of an ``if`` (measured: bench/render.py --branching), so culling
inside one shader only adds tests; the rasteriser does skip pixels. A hard union is a per-pixel
nearest hit, i.e. a depth test, so each shape is drawn over the screen rectangle of its bounds,
marching that shape alone (``shaders/deferred.glsl``); shadow and occlusion passes combine the
shapes with MIN blending, and the resolve pass shades only the tiles some shape touches.
``render.Renderer._draw_deferred`` drives the passes; ``codegen`` keeps the single-pass shader.
"""
from __future__ import annotations

import math

import numpy as np

from . import primitives as prims
from .codegen import (GLSL_VERSION, _slot, scene_bound, select, shader_text, shape_spheres, shapes_block,
                      step_scale)
from .scene import Op, Scene

IMPOSTOR_VERTEX = GLSL_VERSION + shader_text("impostor.vert")
POLYGON_VERTEX = GLSL_VERSION + shader_text("shadow_polygon.vert")
TILES_VERTEX = GLSL_VERSION + shader_text("screen_tiles.vert")
DEFERRED_PASSES = ("primary", "shadow", "ao")
TILE = 32                       # pixels: the resolve pass shades the tiles shapes touch
DEFERRED_MAX_SHAPES = 448       # 448 x 144 bytes fits the 64 KiB uniform block every driver has
AO_REACH = 0.67                 # march.glsl: the last occlusion tap lies 0.62 along the normal


def deferred_eligible(scene: Scene) -> bool:
    """A scene the deferred path draws exactly: bounded shapes folded by hard unions only."""
    return deferred_geometry(scene) is not None


def deferred_geometry(scene: Scene):
    """shape_geometry(scene) for a scene the deferred path draws exactly, else None (and the
    geometry not computed where the operations already rule the scene out).

    The first hit of a hard union is the nearest first hit of its shapes, and its distance the
    minimum of theirs, so each shape can be drawn on its own. Blends are uniforms (k = 0 is
    checked per frame), so a smooth blend switches to the single-pass shader without a compile
    of this path.
    """
    shapes = scene.visible_shapes()
    if len(shapes) > DEFERRED_MAX_SHAPES:
        return None                 # (no shapes: the deferred sky pass alone, the cheapest frame)
    if not all(s.op == Op.UNION and s.blend == 0 for s in shapes):
        return None
    geometry = shape_geometry(scene)
    return geometry if all(math.isfinite(r) for _, r in geometry[1]) else None


def deferred_capacity(n: int) -> int:
    """The uniform array size of the deferred programs: a few sizes, so programs are shared."""
    return min(DEFERRED_MAX_SHAPES, 64 * max(1, -(-n // 64)))


def deferred_source(pass_name: str, index: int | None = None, capacity: int = 64) -> str:
    """Fragment source of one deferred pass: for shape type `index`, or the resolve pass."""
    head = GLSL_VERSION + "precision highp float;\n" + f"const float AO_REACH = {AO_REACH};\n"
    records = shapes_block(capacity)
    if pass_name == "resolve":      # reads each pixel's colour from its shape's record
        return head + "#define PASS_RESOLVE\n" + records + shader_text("deferred.glsl")
    if pass_name in ("sky", "depth", "light"):
        return head + f"#define PASS_{pass_name.upper()}\n" + shader_text("deferred.glsl")
    if pass_name not in DEFERRED_PASSES:
        raise ValueError(f"unknown deferred pass {pass_name!r}: one of {DEFERRED_PASSES}, "
                         "resolve, sky, depth or light")
    p = prims.get(index)
    args = ", ".join(["q"] + [_slot("u_index", sl.index) for sl in p.slots])
    # an exact distance never steps inside: its march needs no bisection (deferred.glsl)
    exact = "#define EXACT_DISTANCE\n" if p.kind == "exact" else ""
    return (head + f"#define PASS_{pass_name.upper()}\n" + exact + select({p.fn}) + "\n" + records +
            "struct BoxData { vec4 lo; vec4 hi; };\n"
            f"layout(std140) uniform Boxes {{ BoxData u_boxes[{capacity}]; }};\n"
            "uniform int u_index;\n"
            f"float mapD(vec3 p) {{\n    vec3 q = (u_shapes[u_index].inv * vec4(p, 1.0)).xyz;\n"
            f"    return {p.fn}({args});\n}}\n\n" + shader_text("deferred.glsl"))


def pack_boxes(scene: Scene, boxes, capacity: int) -> np.ndarray:
    """The Boxes uniform block, float32 (capacity, 8): per shape its local box (local_boxes)
    lo.xyz, the march's step scale, hi.xyz, 0. Each shape is marched alone, so only a shape
    whose distance is not exact is under-relaxed (codegen.step_scale does it for a whole
    scene, as the single pass must)."""
    lo, hi = boxes[0], boxes[1]
    out = np.zeros((capacity, 8), np.float32)
    out[:len(lo), 0:3] = lo
    out[:len(lo), 3] = [step_scale(Scene([s])) for s in scene.visible_shapes()]
    out[:len(hi), 4:7] = hi
    return out


def _sphere_rects(camera, centres: np.ndarray, radii: np.ndarray, width: int, height: int,
                  clip: bool = True):
    """Screen rectangles (NDC x0, y0, x1, y1) holding each sphere's projection, a little padded.

    The projection's extent along screen x is bounded by the two planes through the eye that
    contain the screen's y axis and touch the sphere (likewise for y); a sphere reaching behind
    the eye, or to within 4 degrees of the eye's plane, gets the whole screen. Unclipped
    rectangles may reach far outside the screen (a hull built from them stays conservative).
    """
    f, r, u = camera.basis()
    rel = centres - np.asarray(camera.position, float)
    x, y, z = rel @ r, rel @ u, rel @ f
    th = math.tan(math.radians(camera.fov_y) / 2)
    full = z <= radii + 1e-3
    zs = np.where(full, 1.0, z)
    ext = []
    for a in (x, y):
        dist = np.sqrt(a * a + zs * zs)
        alpha = np.arcsin(np.clip(radii / dist, 0.0, 1.0))
        phi = np.arctan2(a, zs)
        full |= np.abs(phi) + alpha > 1.5
        ext.append((phi - alpha, phi + alpha))
    out = np.empty((len(radii), 4))
    for axis, (lo, hi), scale, px in ((0, ext[0], th * width / height, width), (1, ext[1], th, height)):
        lo = np.tan(np.clip(lo, -1.5, 1.5)) / scale - 4.0 / px
        hi = np.tan(np.clip(hi, -1.5, 1.5)) / scale + 4.0 / px
        out[:, axis] = np.where(full, -1.0, np.clip(lo, -1.0, 1.0) if clip else lo)
        out[:, axis + 2] = np.where(full, 1.0, np.clip(hi, -1.0, 1.0) if clip else hi)
    return out


def local_boxes(scene: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per visible shape its primitive's local box (lo, hi: (n, 3)), rotation (n, 3, 3) and
    position (n, 3): a world point p is in the box when rot.T @ (p - position) is."""
    shapes = scene.visible_shapes()
    boxes = [s.primitive.bounds(s.dims) for s in shapes]
    lo = np.array([b[0] for b in boxes], float).reshape(-1, 3)
    hi = np.array([b[1] for b in boxes], float).reshape(-1, 3)
    rot = np.array([s.rotation_matrix() for s in shapes], float).reshape(-1, 3, 3)
    pos = np.array([s.position for s in shapes], float).reshape(-1, 3)
    return lo, hi, rot, pos


def shape_geometry(scene: Scene):
    """(local_boxes(scene), spheres): the boxes and, from them, each visible shape's bounding
    sphere as Shape.bounding_sphere gives it (radius inf where unbounded), for a whole scene
    at once: a frame needs both."""
    boxes = local_boxes(scene)
    lo, hi, rot, pos = boxes
    with np.errstate(invalid="ignore"):
        centres = np.einsum("nij,nj->ni", rot, (lo + hi) / 2) + pos
        radii = np.linalg.norm((hi - lo) / 2, axis=1)
    bounded = np.isfinite(lo).all(1) & np.isfinite(hi).all(1)
    spheres = [(c if ok else p, float(r) if ok else math.inf)
               for c, r, p, ok in zip(centres, radii, pos, bounded)]
    return boxes, spheres


def box_corners(lo: np.ndarray, hi: np.ndarray, rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """The eight world corners (n, 8, 3) of oriented boxes."""
    local = np.stack([np.where(np.array(bits, bool), hi, lo) for bits in np.ndindex(2, 2, 2)], axis=1)
    return np.einsum("nij,nkj->nki", rot, local) + pos[:, None, :]


def impostor_rects(scene: Scene, width: int, height: int, spheres=None, boxes=None) -> dict[str, np.ndarray]:
    """Per visible shape and deferred pass, the screen rectangle (NDC) its fragments can be in.

    primary: the shape's padded bounding sphere (deferred.glsl's shapeSphere) and padded
    oriented box (its primitive's local box, grown as the sphere is). shadow: the points whose
    ray toward the light meets that sphere, i.e. the sphere swept away from the light to where
    the ray leaves the scene's bound. ao: the points within AO_REACH of both. A rectangle with
    x0 >= x1 or y0 >= y1 is off screen and is not drawn. shadow_polygon: per shape the convex
    hull (NDC, 8 vertices counter-clockwise, some repeated; may reach off screen) of the swept
    sphere's or the swept box's end rectangles, whichever is smaller: the shadow pass's tighter
    outline inside its rectangle. shadow_depth, ao_depth: per shape the window depth (ray
    distance over max distance, as the primary pass writes it) nearer than which no point
    lies in the swept sphere, or within AO_REACH of the sphere: drawn at that depth, the pass's
    outline fails the early depth test over every surface in front of it (and over the sky,
    which the passes' depth buffer holds at 0).
    `boxes`: local_boxes(scene), if already computed.
    """
    spheres = spheres or shape_spheres(scene)
    centres = np.array([c for c, _ in spheres], float).reshape(-1, 3)
    radii = np.array([rad for _, rad in spheres], float)
    eps = scene.settings.hit_epsilon
    reach = np.linalg.norm(centres - np.asarray(scene.camera.position, float), axis=1) + radii
    radii = radii + 0.05 + 2.0 * eps * np.maximum(1.0, reach)
    pad = (radii - np.array([rad for _, rad in spheres], float))[:, None]
    lo, hi, rot, pos = boxes if boxes is not None else local_boxes(scene)
    corners = box_corners(lo - pad, hi + pad, rot, pos)
    reach_corners = box_corners(lo - pad - AO_REACH, hi + pad + AO_REACH, rot, pos)
    cam = scene.camera
    # the sphere's rectangle and the box's, whichever is tighter along each side
    primary = _intersect_rects(_sphere_rects(cam, centres, radii, width, height),
                               _box_rects(cam, corners, width, height))
    ao = _intersect_rects(_sphere_rects(cam, centres, radii + AO_REACH, width, height),
                          _box_rects(cam, reach_corners, width, height))
    toward = -np.asarray(scene.light.direction, float)
    toward /= np.linalg.norm(toward)
    bx, by, bz, br = scene_bound(scene, spheres)
    oc = centres - np.array([bx, by, bz])
    b = oc @ -toward
    # a hit point x - s * toward (x in the sphere) lies in the bound, so the centre's point
    # c - s * toward lies within br + radius of the bound's centre: that sphere's exit caps s
    length = -b + np.sqrt(np.maximum(b * b - (oc * oc).sum(1) + (br + radii) ** 2, 0.0))
    length = np.minimum(length, _receiver_reach(centres, radii, toward))
    near = _sphere_rects(cam, centres, radii, width, height, clip=False)
    sweep = np.outer(length, toward)
    far = _sphere_rects(cam, centres - sweep, radii, width, height, clip=False)
    shadow = np.clip(np.concatenate([np.minimum(near[:, :2], far[:, :2]),
                                     np.maximum(near[:, 2:], far[:, 2:])], axis=1), -1.0, 1.0)
    shadow[(shadow[:, 0] >= shadow[:, 2]) | (shadow[:, 1] >= shadow[:, 3])] = (1, 1, 1, 1)
    # the same sweep of the box: each hull holds the shadow region, keep the smaller
    box_near = _box_rects(cam, corners, width, height, clip=False)
    box_far = _box_rects(cam, corners - sweep[:, None, :], width, height, clip=False)
    spheres_hull, boxes_hull = _hulls(near, far), _hulls(box_near, box_far)
    smaller = (_areas(boxes_hull) < _areas(spheres_hull))[:, None, None]
    eye = np.asarray(cam.position, float)
    # the swept sphere is the capsule around the segment from c to c - sweep: no point of it
    # is nearer the eye than the segment's nearest point less the radius
    seg = -sweep
    s = np.clip(np.einsum("ij,ij->i", eye - centres, seg) / np.maximum((seg * seg).sum(1), 1e-12), 0, 1)
    shadow_near = np.linalg.norm(centres + s[:, None] * seg - eye, axis=1) - radii
    ao_near = np.linalg.norm(centres - eye, axis=1) - radii - AO_REACH
    return {"primary": primary, "shadow": shadow, "ao": ao,
            "shadow_polygon": np.where(smaller, boxes_hull, spheres_hull),
            "shadow_depth": _window_depth(shadow_near, scene), "ao_depth": _window_depth(ao_near, scene)}


def _receiver_reach(centres: np.ndarray, radii: np.ndarray, toward: np.ndarray) -> np.ndarray:
    """Per shape how far from its centre, away from the light, a surface it shadows can lie.

    Surfaces lie in the (padded) spheres of the shapes. A point x of sphere j whose ray
    toward the light meets sphere i is x = c_i + v - s * toward with |v| <= r_i, so sphere j
    meets that cylinder (its centre within r_i + r_j of the axis) and s <= (c_i - c_j) .
    toward + r_j + r_i; the farthest such sphere sets the sweep (at least r_i: itself)."""
    rel = centres[:, None, :] - centres[None, :, :]              # c_i - c_j
    along = rel @ toward                                           # (i, j)
    perp = np.linalg.norm(rel - along[..., None] * toward, axis=2)
    reach = np.where(perp <= radii[:, None] + radii[None, :], along + radii[None, :] + radii[:, None],
                     -np.inf)
    return np.maximum(reach.max(axis=1, initial=-np.inf), radii)


def _window_depth(distance: np.ndarray, scene: Scene) -> np.ndarray:
    """Ray distances as window depths (deferred.glsl's gl_FragDepth), rounded down by more
    than a 24-bit depth buffer's step, at least 0 (the near plane)."""
    return np.maximum(distance / scene.settings.max_distance - 2.0 ** -16, 0.0)


def _areas(polys: np.ndarray) -> np.ndarray:
    """Rough on-screen areas of polygons (n, k, 2) (vertices clamped to the screen): which of
    two conservative outlines to draw."""
    x, y = np.clip(polys[..., 0], -1, 1), np.clip(polys[..., 1], -1, 1)
    return 0.5 * np.abs((x * np.roll(y, -1, axis=1) - y * np.roll(x, -1, axis=1)).sum(1))


def _box_rects(camera, corners: np.ndarray, width: int, height: int, clip: bool = True) -> np.ndarray:
    """Screen rectangles (NDC, padded) of boxes given by their world corners (n, 8, 3): the
    corners' projections' bounds, or the whole screen for a box reaching behind the eye
    (clip=False: not clipped to the screen)."""
    f, r, u = camera.basis()
    rel = corners - np.asarray(camera.position, float)
    z = rel @ f
    th = math.tan(math.radians(camera.fov_y) / 2)
    full = (z <= 1e-3).any(axis=1)
    zs = np.where(z <= 1e-3, 1.0, z)
    x = (rel @ r) / (zs * th * width / height)
    y = (rel @ u) / (zs * th)
    out = np.stack([x.min(1) - 4.0 / width, y.min(1) - 4.0 / height,
                    x.max(1) + 4.0 / width, y.max(1) + 4.0 / height], axis=1)
    out[full] = (-1.0, -1.0, 1.0, 1.0)
    return np.clip(out, -1.0, 1.0) if clip else out


def _intersect_rects(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.concatenate([np.maximum(a[:, :2], b[:, :2]), np.minimum(a[:, 2:], b[:, 2:])], axis=1)


def _hulls(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Convex hulls (n, 8, 2), counter-clockwise, of pairs of rectangles (n, 4 each): they
    hold the projection of a swept sphere (the hull of its end spheres' projections) and, for
    a sweep across the view, a fraction of the pair's bounding rectangle.

    The hull of two axis-aligned rectangles is their bounding rectangle with up to four
    corners cut: at each corner, the rectangle reaching furthest along one side meets the one
    reaching furthest along the other; where one rectangle reaches both, the corner stays
    (as two equal vertices)."""
    def pick(side: int, sign: float, tie: int, tie_sign: float) -> np.ndarray:
        # which rectangle reaches furthest along `side`, ties broken along `tie`
        da, db = sign * (a[:, side] - b[:, side]), tie_sign * (a[:, tie] - b[:, tie])
        return ((da > 0) | ((da == 0) & (db >= 0)))[:, None]

    def corner(use_a, xi: int, yi: int) -> np.ndarray:
        return np.where(use_a, a[:, [xi, yi]], b[:, [xi, yi]])
    x0, y0, x1, y1 = 0, 1, 2, 3
    left_low, low_left = pick(x0, -1, y0, -1), pick(y0, -1, x0, -1)
    low_right, right_low = pick(y0, -1, x1, 1), pick(x1, 1, y0, -1)
    right_high, high_right = pick(x1, 1, y1, 1), pick(y1, 1, x1, 1)
    high_left, left_high = pick(y1, 1, x0, -1), pick(x0, -1, y1, 1)
    return np.stack([corner(left_low, x0, y0), corner(low_left, x0, y0),
                     corner(low_right, x1, y0), corner(right_low, x1, y0),
                     corner(right_high, x1, y1), corner(high_right, x1, y1),
                     corner(high_left, x0, y1), corner(left_high, x0, y1)], axis=1)


def covered_tiles(rects: np.ndarray, width: int, height: int) -> np.ndarray:
    """(rows, cols) bool: the TILE x TILE pixel tiles that some rectangle (NDC) touches."""
    rows, cols = -(-height // TILE), -(-width // TILE)
    grid = np.zeros((rows, cols), bool)
    for x0, y0, x1, y1 in rects:
        if x0 >= x1 or y0 >= y1:
            continue
        c0, c1 = int((x0 + 1) / 2 * width) // TILE, int(math.ceil((x1 + 1) / 2 * width))
        r0, r1 = int((y0 + 1) / 2 * height) // TILE, int(math.ceil((y1 + 1) / 2 * height))
        grid[r0:-(-r1 // TILE), c0:-(-c1 // TILE)] = True
    return grid


def pass_bands(tiles: np.ndarray, scissor, width: int, height: int, scale: int):
    """(work, low_size, low_band) of a frame: the pixel rectangle (x, y, w, h) the G-buffer
    passes draw, the lighting targets' size and their rectangle; None when no covered tile
    meets the caller's scissor. The resolve pass of a band (the scissor, within the covered
    tiles' bounds) reads lighting samples up to `scale` pixels beyond it: the G-buffer is
    drawn that much wider, so a picture drawn in bands is the whole picture."""
    if not tiles.any():
        return None
    rows, cols = np.nonzero(tiles)
    x0, y0 = int(cols.min()) * TILE, int(rows.min()) * TILE
    covered = (x0, y0, (int(cols.max()) + 1) * TILE - x0, (int(rows.max()) + 1) * TILE - y0)
    band = _clip_rect(_clip_rect(scissor, (0, 0, width, height)), covered)
    if band[2] <= 0 or band[3] <= 0:
        return None
    work = _clip_rect((band[0] - scale, band[1] - scale, band[2] + 2 * scale, band[3] + 2 * scale),
                      (0, 0, width, height))
    low_size = (-(-width // scale), -(-height // scale))
    lx, ly = work[0] // scale, work[1] // scale
    low_band = _clip_rect((lx, ly, -(-(work[0] + work[2]) // scale) - lx,
                           -(-(work[1] + work[3]) // scale) - ly), (0, 0) + low_size)
    return work, low_size, low_band


def _clip_rect(a, b) -> tuple[int, int, int, int]:
    """Intersection of two (x, y, width, height) rectangles; width or height 0 when empty."""
    x0, y0 = max(a[0], b[0]), max(a[1], b[1])
    x1, y1 = min(a[0] + a[2], b[0] + b[2]), min(a[1] + a[3], b[1] + b[3])
    return (x0, y0, max(0, x1 - x0), max(0, y1 - y0))


def tile_vertices(grid: np.ndarray, width: int, height: int) -> np.ndarray:
    """Two triangles per covered tile, NDC float32 (6 per tile, 2 each)."""
    r, c = np.nonzero(grid)
    x0, x1 = c * TILE / width * 2 - 1, np.minimum((c + 1) * TILE / width, 1.0) * 2 - 1
    y0, y1 = r * TILE / height * 2 - 1, np.minimum((r + 1) * TILE / height, 1.0) * 2 - 1
    quads = np.stack([x0, y0, x1, y0, x0, y1, x0, y1, x1, y0, x1, y1], axis=1)
    return quads.astype(np.float32).reshape(-1)


# The largest scenes the two pipelines take (issue 13 item 3), measured on llvmpipe (the 2-core
# VM, docs/status.md "Measured limits"): the deferred path's records live in one 64 KiB uniform
# block (448 x 144 bytes); the single-pass shader unrolls one call per shape, and its compile
# time grows faster than the shape count (see SINGLE_PASS_MAX_SHAPES's measurement), and past 455
# shapes its uniform block no longer links at all. Refusing at once with the number beats a
# compile that runs for minutes and then fails in the linker.
SINGLE_PASS_MAX_SHAPES = 128


def render_size_error(n_visible: int, deferred: bool) -> str | None:
    """Why a scene of `n_visible` shapes cannot be drawn (None when it can); `deferred`: every
    visible shape a bounded hard union (the one-draw-per-shape path)."""
    if deferred and n_visible <= DEFERRED_MAX_SHAPES:
        return None
    if not deferred and n_visible <= SINGLE_PASS_MAX_SHAPES:
        return None
    return (f"{n_visible} visible shapes: the renderer draws at most {DEFERRED_MAX_SHAPES} "
            f"when all are hard unions of bounded shapes, {SINGLE_PASS_MAX_SHAPES} otherwise "
            "(smooth blends, intersections, subtractions, unbounded shapes)")


def check_render_size(scene: Scene) -> None:
    """SceneError when `scene` is beyond what the renderer draws, with the numbers; one check
    for the CLI and the editor (the CSV reader's max_rows refuses huge images before their
    shapes are built)."""
    from .scene import SceneError
    shapes = scene.visible_shapes()
    deferred = all(s.op == Op.UNION and s.blend == 0 and math.isfinite(s.bounding_sphere()[1])
                   for s in shapes)
    message = render_size_error(len(shapes), deferred)
    if message:
        raise SceneError((f"image '{scene.name}': " if scene.name else "") + message)
