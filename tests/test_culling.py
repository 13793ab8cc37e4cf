"""The deferred path (one draw per shape, culled by the rasteriser) against the single-pass shader.

What may differ, and why the tolerances: the deferred passes build each pixel's ray from
gl_FragCoord instead of the interpolated full-screen coordinate (a rounding level on some
pixels, as the dataset's tile positions show); each shape is marched from where the ray
enters its bounding sphere and box, so a hit lands at another point within the hit epsilon
(depths within 3e-3, a normal a little different on thin or grazing features, a silhouette
pixel in or out); the soft shadow is marched shape by shape, so its penumbra is sampled at
other points and is not cut short by the union march's 64-step budget; and each shape is
marched with its own step scale (the single pass under-relaxes every shape when one distance
is a bound, and then runs out of steps on a few grazing rays the deferred path hits).
Identical masks and ids up to a few silhouette pixels, and fewer than 1% of the hit pixels
more than 8 levels apart, hold all of that with shadows and occlusion at every pixel
(lighting_scale=1). The default samples them at every other pixel and interpolates along
surfaces: test_half_resolution_lighting_keeps_the_picture states what that adds.
"""
import math

import numpy as np
import pytest

from sdfcore import codegen, deferred_codegen
from sdfcore import primitives as prims
from sdfcore.render import Renderer
from sdfcore.scene import Camera, Light, Op, Scene, Shape


def lattice(n_side=4, spacing=3.0) -> Scene:
    """bench/viewport.py's spread-out scene: n_side^3 small shapes of the dataset's types."""
    kinds = list(prims.DATASET_SHAPES)
    shapes, extent, k = [], spacing * (n_side - 1) / 2, 0
    for i in range(n_side):
        for j in range(n_side):
            for m in range(n_side):
                p = prims.get(kinds[k % len(kinds)])
                slots = {s.key: max(s.lo, min(s.hi, s.default * 0.45)) for s in p.slots}
                pos = tuple(-extent + spacing * v for v in (i, j, m))
                shapes.append(Shape.of(p.index, slots=slots, position=pos,
                                       hsv=((k * 0.13) % 1.0, 0.6, 0.9)))
                k += 1
    return Scene(shapes, camera=Camera(position=(14.0, 11.0, -18.0)))


def overlapping() -> Scene:
    """Interpenetrating hard unions (the depth test decides), rotated, a bound-kind ellipsoid."""
    rng = np.random.default_rng(5)
    shapes = [Shape.of(int(rng.choice([0, 2, 3, 13, 23])), position=tuple(rng.uniform(-1.5, 1.5, 3)),
                       rotation=tuple(rng.uniform(0, 90, 3)), rgb=tuple(rng.uniform(0.2, 1, 3)))
              for _ in range(10)]
    return Scene(shapes, camera=Camera(position=(4, 3, -6)))


def drawn(renderer, scene, width, height, pipeline):
    """renderer.render, checking which pipeline drew the frame: a "deferred" picture compared
    with the single pass must really come from the deferred path."""
    res = renderer.render(scene, width, height)
    assert renderer.last_pipeline == pipeline, (
        f"expected the {pipeline} pipeline, {renderer.last_pipeline} drew (error: {renderer.error})")
    return res


def single_pass(gl_ctx, scene, width, height):
    return drawn(Renderer(gl_ctx, cull=False, deferred=False), scene, width, height, "single")


def compare(gl_ctx, scene, size=(240, 160), lighting_scale=1):
    single = single_pass(gl_ctx, scene, *size)
    deferred = drawn(Renderer(gl_ctx, deferred=True, lighting_scale=lighting_scale), scene, *size, "deferred")
    both = single.mask & deferred.mask
    diff = np.abs(single.colour.astype(int) - deferred.colour.astype(int)).max(-1)
    return single, deferred, both, diff


@pytest.mark.parametrize("make, shading", [(lattice, "full"), (lattice, "plain"),
                                           (overlapping, "full"), (overlapping, "original")])
def test_deferred_draws_the_single_pass_picture(gl_ctx, make, shading):
    """With shadows and occlusion at full resolution (lighting_scale=1)."""
    scene = make()
    scene.settings.shadows = scene.settings.ambient_occlusion = shading == "full"
    scene.settings.original_look = shading == "original"
    assert deferred_codegen.deferred_eligible(scene)
    single, deferred, both, diff = compare(gl_ctx, scene)
    assert single.mask.sum() > 1500
    assert (single.mask != deferred.mask).sum() <= 4
    # where two interpenetrating shapes meet, which is first is decided within the epsilon
    assert (single.shape_id != deferred.shape_id)[both].sum() <= max(2, 0.001 * both.sum())
    assert np.abs(single.depth - deferred.depth)[both].max() < 3e-3
    assert (diff > 8).sum() < 0.01 * single.mask.sum()
    assert (diff[~single.mask & ~deferred.mask] == 0).all()        # the sky is the sky


@pytest.mark.parametrize("make, over8, over24", [(lattice, 0.07, 0.03), (overlapping, 0.025, 0.012)])
def test_half_resolution_lighting_keeps_the_picture(gl_ctx, make, over8, over24):
    """Shadows and occlusion sampled at every other pixel along x and y (the default) and
    upsampled along each surface: the geometry is the full-resolution deferred picture's
    exactly, and so are the colours at the sample pixels (even x and y counted from the bottom
    row, as GL counts); between them shadow edges and small features' creases are
    interpolated. Against the single pass at 480x270 (measured, December 2026): the 64-shape
    lattice, whose shapes are 10-20 pixels across, 5.8% of hit pixels more than 8 levels apart
    (2.4% more than 24; at 1280x720 2.0% and 0.7%, against 0.5% and 0.15% with every pixel
    lit); the overlapping shapes 1.7% (0.9%)."""
    scene = make()
    w, h = 480, 270
    full = drawn(Renderer(gl_ctx, deferred=True, lighting_scale=1), scene, w, h, "deferred")
    half = drawn(Renderer(gl_ctx, deferred=True, lighting_scale=2), scene, w, h, "deferred")
    assert np.array_equal(full.mask, half.mask) and np.array_equal(full.shape_id, half.shape_id)
    assert np.array_equal(full.depth, half.depth)
    sample = ((np.arange(h)[::-1] % 2 == 0)[:, None] & (np.arange(w) % 2 == 0)[None, :])
    assert np.array_equal(full.colour[sample], half.colour[sample])
    assert not np.array_equal(full.colour, half.colour)      # the others are interpolated
    single = single_pass(gl_ctx, scene, w, h)
    diff = np.abs(single.colour.astype(int) - half.colour.astype(int)).max(-1)
    hits = single.mask.sum()
    assert (diff > 8).sum() < over8 * hits and (diff > 24).sum() < over24 * hits
    assert (diff[~single.mask & ~half.mask] == 0).all()


def test_deferred_pixels_repeat_and_ids_count_visible_shapes(gl_ctx):
    scene = overlapping()
    scene.shapes[1].visible = False
    r = Renderer(gl_ctx, deferred=True)
    a, b = drawn(r, scene, 120, 80, "deferred"), drawn(r, scene, 120, 80, "deferred")
    assert np.array_equal(a.colour, b.colour) and np.array_equal(a.depth, b.depth)
    single = single_pass(gl_ctx, scene, 120, 80)
    both = a.mask & single.mask
    assert set(np.unique(a.shape_id)) == set(np.unique(single.shape_id))
    assert (a.shape_id != single.shape_id)[both].sum() <= 2


def test_lighting_switches_reach_the_deferred_picture(gl_ctx):
    scene = Scene([Shape.of(13, slots={"a": 1.0}, position=(0, 1.2, 0)),
                   Shape.of(0, slots={"a": 3.0, "b": 0.2}, position=(0, -0.2, 0))])
    r = Renderer(gl_ctx, deferred=True)
    full = drawn(r, scene, 128, 128, "deferred").colour.astype(int)
    scene.settings.shadows = False
    no_shadow = drawn(r, scene, 128, 128, "deferred").colour.astype(int)
    scene.settings.ambient_occlusion = False
    plain = drawn(r, scene, 128, 128, "deferred").colour.astype(int)
    assert (np.abs(full - no_shadow).sum(-1) > 30).sum() > 50       # the cast shadow
    assert (np.abs(no_shadow - plain).sum(-1) > 6).sum() > 20        # the contact occlusion


@pytest.mark.parametrize("change", ["smooth", "subtract", "intersect", "plane"])
def test_scenes_the_deferred_path_cannot_draw_exactly_take_the_single_pass(gl_ctx, change):
    scene = overlapping()
    if change == "smooth":
        scene.shapes[3].blend = 0.4
    elif change == "plane":
        scene.shapes.append(Shape.of(8, position=(0, -2, 0)))
    else:
        scene.shapes[4].op = Op.SUBTRACT if change == "subtract" else Op.INTERSECT
    assert not deferred_codegen.deferred_eligible(scene)
    single = single_pass(gl_ctx, scene, 96, 64)
    asked = drawn(Renderer(gl_ctx, cull=False, deferred=True), scene, 96, 64, "single")
    assert np.array_equal(single.colour, asked.colour)


def test_eligibility_ignores_hidden_shapes(gl_ctx):
    scene = overlapping()
    assert deferred_codegen.deferred_eligible(scene)
    scene.shapes[2].blend = 0.5
    assert not deferred_codegen.deferred_eligible(scene)
    scene.shapes[2].visible = False
    assert deferred_codegen.deferred_eligible(scene)
    empty = Scene([])
    assert deferred_codegen.deferred_eligible(empty)                 # the sky pass alone
    sky = drawn(Renderer(gl_ctx, deferred=True), empty, 40, 30, "deferred")
    assert np.array_equal(sky.colour, drawn(Renderer(gl_ctx, deferred=False), empty, 40, 30, "single").colour)
    assert not sky.mask.any()


def test_a_drag_uploads_uniforms_and_compiles_nothing(gl_ctx):
    r = Renderer(gl_ctx, deferred=True)
    scene = lattice(2, spacing=2.5)
    before = drawn(r, scene, 160, 120, "deferred")
    compiled = r.compiles
    ys, xs = np.nonzero(before.shape_id == 0)
    scene.shapes[0] = scene.shapes[0].copy(position=(0.0, 3.5, 0.0))    # up and to the middle
    scene.camera = Camera(position=(8.0, 5.0, -9.0))
    after = drawn(r, scene, 160, 120, "deferred")
    assert r.compiles == compiled
    ys2, xs2 = np.nonzero(after.shape_id == 0)
    assert ys2.mean() < ys.mean() - 10                                   # it moved up the image
    single = single_pass(gl_ctx, scene, 160, 120)
    assert (single.mask != after.mask).sum() <= 4


def test_bands_drawn_through_a_scissor_make_the_whole_picture(gl_ctx):
    scene = lattice(2, spacing=2.5)
    r = Renderer(gl_ctx, deferred=True)
    w, h = 120, 90
    whole = drawn(r, scene, w, h, "deferred")
    fbo, colour, data = r._fbo(w, h)
    fbo.scissor = None
    fbo.clear(0.0, 0.0, 0.0, 0.0)
    for y0, y1 in ((0, 30), (30, 61), (61, 90)):
        fbo.scissor = (0, y0, w, y1 - y0)
        r.draw(scene, fbo, w, h)
        assert r.last_pipeline == "deferred"
    fbo.scissor = None
    banded = np.frombuffer(colour.read(), np.uint8).reshape(h, w, 4)[::-1, :, :3]
    assert np.array_equal(banded, whole.colour)


def test_a_deferred_compile_failure_falls_back_to_the_single_pass(gl_ctx, monkeypatch):
    scene = overlapping()
    real = deferred_codegen.deferred_source
    monkeypatch.setattr(deferred_codegen, "deferred_source",
                        lambda *a, **k: real(*a, **k).replace("void main() {", "void main() { oops;"))
    r = Renderer(gl_ctx, deferred=True)
    res = r.render(scene, 96, 64)
    assert r.error is not None and "oops" in r.error and r.last_pipeline == "single"
    single = single_pass(gl_ctx, scene, 96, 64)
    assert np.array_equal(res.colour, single.colour)


def project(camera, points, width, height):
    f, r, u = camera.basis()
    rel = points - np.asarray(camera.position, float)
    z = rel @ f
    th = math.tan(math.radians(camera.fov_y) / 2)
    return np.stack([(rel @ r) / (z * th * width / height), (rel @ u) / (z * th)], 1), z


def inside(rect, ndc):
    on_screen = (np.abs(ndc) <= 1).all(1)
    x0, y0, x1, y1 = rect
    held = (ndc[:, 0] >= x0) & (ndc[:, 0] <= x1) & (ndc[:, 1] >= y0) & (ndc[:, 1] <= y1)
    return held | ~on_screen


def in_polygon(poly, pts):
    """Inside a counter-clockwise convex polygon (edges included)."""
    ok = np.ones(len(pts), bool)
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        ok &= (b[0] - a[0]) * (pts[:, 1] - a[1]) - (b[1] - a[1]) * (pts[:, 0] - a[0]) >= -1e-9
    return ok


def check_rectangles(scene, w=320, h=200, seed=0):
    rng = np.random.default_rng(seed)
    rects = deferred_codegen.impostor_rects(scene, w, h)
    dirs = rng.normal(size=(400, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    toward = -np.asarray(scene.light.direction) / np.linalg.norm(scene.light.direction)
    bx, by, bz, br = codegen.scene_bound(scene)
    centres = np.array([s.bounding_sphere()[0] for s in scene.shapes])
    radii = np.array([s.bounding_sphere()[1] for s in scene.shapes])
    eye = np.asarray(scene.camera.position, float)
    reach = np.linalg.norm(centres - eye, axis=1) + radii
    padded = radii + 0.05 + 2 * scene.settings.hit_epsilon * np.maximum(1.0, reach)
    for i, s in enumerate(scene.shapes):
        c, rad = s.bounding_sphere()
        lo, hi = s.world_bounds()
        # where the shape can be: inside both its bounding sphere and its world box
        solid = np.clip(c + dirs * rad * rng.uniform(0, 1, (400, 1)), lo, hi)
        for name, pts in (("primary", solid),
                          ("ao", solid + dirs[::-1] * deferred_codegen.AO_REACH * rng.uniform(0, 1, (400, 1))),
                          ("shadow", solid - np.outer(rng.uniform(0, 2 * br, 400), toward))):
            if name == "shadow":   # hit points lie in some shape's sphere (padded as the hit
                # test reaches: deferred.glsl's shapeSphere) and inside the scene's bound
                pts = pts[np.linalg.norm(pts - (bx, by, bz), axis=1) <= br]
                pts = pts[(np.linalg.norm(pts[:, None] - centres, axis=2) <= padded).any(1)]
                assert len(pts) > 20
            ndc, z = project(scene.camera, pts, w, h)
            ok = inside(rects[name][i], ndc) | (z <= 0)
            assert ok.all(), (name, i)
            if name != "primary":  # the outline lies in front of every point it stands for
                depth = np.linalg.norm(pts - eye, axis=1) / scene.settings.max_distance
                assert (depth > rects[name + "_depth"][i]).all(), (name, "depth", i)
            if name == "shadow":
                ok = in_polygon(rects["shadow_polygon"][i], ndc) | (np.abs(ndc) > 1).any(1) | (z <= 0)
                assert ok.all(), ("shadow polygon", i)


def test_rectangles_hold_every_point_a_pass_can_shade():
    """Points inside each shape's bounding sphere and world box (primary), within the occlusion
    reach of those (ao), and those swept away from the light that lie in some shape's sphere
    (shadow: a surface there may be shadowed by the shape) project inside the pass's
    rectangle, and the swept ones inside the shadow pass's polygon."""
    scene = lattice(3, spacing=2.0)
    scene.camera = Camera(position=(3.0, 2.5, -5.5))            # close: some spheres near the eye
    scene.light = Light(direction=(0.3, -0.8, 0.52))
    check_rectangles(scene)


def test_shadow_region_of_a_shape_at_the_edge_of_the_scene():
    """Light along the edge of the scene's bound: a shadow ray from deep inside the bound passes
    a shape near its rim after a longer chord than the shape's centre has."""
    scene = Scene([Shape.of(2, slots={"a": 9.0}), Shape.of(2, slots={"a": 0.5}, position=(0, 9.5, 0))],
                  camera=Camera(position=(0.0, 12.0, -30.0)), light=Light(direction=(1.0, -0.05, 0.0)))
    check_rectangles(scene, seed=1)


def test_a_sphere_off_screen_gets_an_empty_rectangle():
    scene = Scene([Shape.of(2, slots={"a": 0.5}, position=(0, 0, 0)),
                   Shape.of(2, slots={"a": 0.5}, position=(40, 0, 0))],
                  camera=Camera(position=(0, 0, -5)))
    rects = deferred_codegen.impostor_rects(scene, 100, 100)["primary"]
    assert rects[0, 0] < rects[0, 2] and rects[0, 1] < rects[0, 3]
    assert rects[1, 0] >= rects[1, 2]                             # clipped away: not drawn


def test_the_deferred_records_are_the_single_pass_records():
    """shape_geometry computes a whole scene at once what Shape computes shape by shape: the
    same spheres, and from them and its boxes' transforms the same uniform block."""
    scene = overlapping()
    scene.shapes.append(Shape.of(8, position=(0, -2, 0)))              # an unbounded plane
    boxes, spheres = deferred_codegen.shape_geometry(scene)
    for (c, r), (c2, r2) in zip(spheres, codegen.shape_spheres(scene)):
        assert np.allclose(c, c2, atol=1e-12) and (r == r2 or abs(r - r2) < 1e-12)
    assert math.isinf(spheres[-1][1])
    packed = codegen.pack_shapes(scene, spheres, 64, boxes[2:])
    assert np.array_equal(packed[:len(scene.shapes)], codegen.pack_shapes(scene))
    assert not packed[len(scene.shapes):].any()


def test_a_smaller_frame_after_a_larger_one_is_the_same_picture(gl_ctx):
    """The G-buffer stays at the largest size drawn: a smaller frame must not read
    the lighting samples a larger frame left beyond its edge."""
    scene = lattice(2, spacing=2.5)
    used = Renderer(gl_ctx, deferred=True, lighting_scale=2)
    drawn(used, scene, 321, 201, "deferred")
    scene.camera = Camera(position=(0.5, 0.5, -3.5), target=(-1.25, -1.25, 1.25))   # shapes at the edges
    small = drawn(used, scene, 160, 100, "deferred")
    fresh = drawn(Renderer(gl_ctx, deferred=True, lighting_scale=2), scene, 160, 100, "deferred")
    assert small.mask[:, -1].sum() > 10 and small.mask[0].sum() > 10
    assert np.array_equal(small.colour, fresh.colour)


def test_lighting_scale_is_one_or_two(gl_ctx, monkeypatch):
    with pytest.raises(ValueError, match="lighting_scale"):
        Renderer(gl_ctx, lighting_scale=3)
    monkeypatch.setenv("SDFNET_LIGHTING_SCALE", "4")
    with pytest.raises(ValueError, match="SDFNET_LIGHTING_SCALE"):
        Renderer(gl_ctx)
    monkeypatch.setenv("SDFNET_LIGHTING_SCALE", "1")
    assert Renderer(gl_ctx).lighting_scale == 1
