"""The scene model's geometry and defaults, checked against answers derived here (the mutation
run's survivors in sdfcore/scene.py: docs/test_strength.md)."""
from dataclasses import replace

import numpy as np
import pytest

from sdfcore.evaluate import evaluate
from sdfcore.scene import EMPTY, Camera, Light, Op, RenderSettings, Scene, SceneError, Shape


def test_camera_rays_are_the_raymarchers(renderer):
    """Camera.rays (the rays the NeRF baseline and the editor's picking use) hit a sphere exactly
    at the pixels the GLSL raymarcher shows it: ray-sphere intersection solved here."""
    centre, radius = np.array([1.2, 0.4, -0.8]), 0.9
    cam = Camera(position=(-4.0, 3.0, -7.0), target=(0.5, 0.0, 0.3), fov_y=47.0)
    w, h = 96, 64
    origins, dirs = cam.rays(w, h)
    assert np.allclose(origins, cam.position) and np.allclose(np.linalg.norm(dirs, axis=-1), 1.0)
    oc = origins - centre
    b = (oc * dirs).sum(-1)
    disc = b * b - ((oc * oc).sum(-1) - radius * radius)
    expected = (disc > 0) & (-b - np.sqrt(np.maximum(disc, 0)) > 0)
    scene = Scene([Shape.of(2, slots={"a": radius}, position=tuple(centre))], camera=cam)
    got = renderer.render(scene, w, h).mask
    assert 150 < expected.sum() < 0.5 * w * h
    assert (got != expected).sum() <= 2, ((got != expected).sum(), expected.sum())     # measured: 0


def test_a_camera_straight_down_is_the_limit_of_one_tilted_toward_plus_z():
    """Looking straight down (up x forward is 0) the basis is the one a camera just south of the
    pole (on the default camera's -z side) has: no jump when orbiting over the top."""
    down = Camera(position=(0.0, 10.0, 0.0), target=(0.0, 0.0, 0.0)).basis()
    near = Camera(position=(0.0, 10.0, -1e-7), target=(0.0, 0.0, 0.0)).basis()
    for a, b in zip(down, near):
        assert np.allclose(a, b, atol=1e-6)
    f, r, u = down
    assert np.allclose(f, (0, -1, 0)) and np.allclose(r, (1, 0, 0)) and np.allclose(u, (0, 0, 1))
    up = Camera(position=(0.0, -10.0, 0.0), target=(0.0, 0.0, 0.0)).basis()
    m = np.stack(up)
    assert np.allclose(m @ m.T, np.eye(3)) and np.allclose(np.cross(up[1], up[2]), up[0])


def test_world_bounds_hold_the_visible_solid_shapes():
    """The union of the visible, not subtracted shapes' world boxes; a box turned 45 degrees about
    y reaches sqrt 2 times its half-size in x and z."""
    box = Shape.of(13, slots={"a": 1.0}, position=(2.0, 0.0, 0.0))
    cut = Shape.of(2, slots={"a": 0.5}, position=(-3.0, 0.0, 0.0), op=Op.SUBTRACT)
    hidden = Shape.of(2, position=(10.0, 0.0, 0.0), visible=False)
    lo, hi = Scene([box, cut, hidden]).world_bounds()
    assert np.allclose(lo, (1, -1, -1)) and np.allclose(hi, (3, 1, 1))
    ball = Shape.of(2, slots={"a": 0.5}, position=(0.0, 3.0, 0.0))
    lo, hi = Scene([box, cut, ball, hidden]).world_bounds()
    assert np.allclose(lo, (-0.5, -1, -1)) and np.allclose(hi, (3, 3.5, 1))
    turned = Shape.of(13, slots={"a": 1.0}, rotation=(0.0, 45.0, 0.0))
    lo, hi = Scene([turned]).world_bounds()
    assert np.allclose(hi, (2 ** 0.5, 1, 2 ** 0.5)) and np.allclose(lo, -hi)
    for empty in (Scene([]), Scene([hidden]), Scene([cut])):
        with pytest.raises(SceneError, match="no visible shapes"):
            empty.world_bounds()


@pytest.mark.parametrize("blend, ok", [(0.0, True), (1.0, True), (-1e-9, False), (1.0 + 1e-9, False)])
def test_the_blend_range_is_zero_to_one_inclusive(blend, ok):
    scene = Scene([Shape.of(2), Shape.of(13, blend=blend)])
    if ok:
        scene.validate()
    else:
        with pytest.raises(SceneError, match="blend factor") as e:
            scene.validate()
        assert (e.value.row, e.value.column) == (1, "blend")


def test_the_originals_constants():
    """What the original SDFNet used and this project keeps: the fold's start 1000 ('nothing
    here'), 225 march steps, the sky gradient, a white light travelling (0.5, -0.707, 0.5)."""
    assert EMPTY == 1000.0
    d, _ = evaluate(Scene([]), np.zeros((3, 3)))
    assert np.all(d == 1000.0)
    st = RenderSettings()
    assert st.max_steps == 225 and st.sky_bottom == (0.863, 0.983, 1.0) and st.sky_top == (1.0, 1.0, 1.0)
    light = Light()
    assert light.direction == (0.5, -0.707, 0.5) and light.colour == (1.0, 1.0, 1.0)


def test_blend_reach_is_the_smooth_unions_whole_bulge_and_no_more():
    """Every bound grows by scene.blend_reach: the field never lies further below the hard CSG
    field than it, and two equal spheres blended reach it exactly midway between them."""
    from sdfcore.scene import BLEND_SCALE, blend_reach
    two = Scene(shapes=[Shape.of(2, position=(-1.2, 0, 0), slots={"a": 1.0}),
                        Shape.of(2, position=(1.2, 0, 0), slots={"a": 1.0}, blend=0.3)])
    d, _ = evaluate(two, [[0.0, 0.0, 0.0]], with_colour=False)
    assert blend_reach(two.shapes) == pytest.approx(0.3 * BLEND_SCALE / 4)
    assert 0.2 - d[0] == pytest.approx(blend_reach(two.shapes), abs=1e-12)
    rng = np.random.default_rng(11)
    ops = (Op.UNION, Op.UNION, Op.INTERSECT, Op.SUBTRACT)
    for _ in range(6):
        shapes = [Shape.of(int(rng.choice([0, 1, 2, 3, 5])), position=tuple(rng.uniform(-1.5, 1.5, 3)),
                           rotation=tuple(rng.uniform(-90, 90, 3)), op=ops[int(rng.integers(4))] if i else Op.UNION,
                           blend=float(rng.uniform(0, 1)) if rng.uniform() < 0.7 else 0.0)
                  for i in range(6)]
        smooth = Scene(shapes=shapes)
        hard = Scene(shapes=[replace(s, blend=0.0) for s in shapes])
        pts = rng.uniform(-4, 4, (20000, 3))
        ds, _ = evaluate(smooth, pts, with_colour=False)
        dh, _ = evaluate(hard, pts, with_colour=False)
        reach = blend_reach(shapes)
        assert (ds >= dh - reach - 1e-9).all()
        # smooth intersections and subtractions only raise the field: a reach of the unions alone
        assert reach == pytest.approx(sum(s.blend * BLEND_SCALE / 4 for s in shapes if s.op == Op.UNION))
