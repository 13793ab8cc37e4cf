"""The GLSL renderer against analytic answers: projected areas, depths, ids, determinism."""
import math

import numpy as np
import pytest

from sdfcore import codegen
from sdfcore.render import Renderer, ShaderError
from sdfcore.scene import Camera, Op, Scene, Shape


def sphere_disc_area(radius, distance, fov_y, height):
    """Pixels covered by a sphere centred on the optical axis (a disc on the image plane)."""
    half_angle = math.asin(radius / distance)
    r_px = math.tan(half_angle) / math.tan(math.radians(fov_y) / 2) * height / 2
    return math.pi * r_px ** 2


@pytest.mark.parametrize("radius, size", [(2.0, (512, 512)), (3.0, (640, 400))])
def test_sphere_covers_its_projected_disc(renderer, radius, size):
    scene = Scene([Shape.of(2, slots={"a": radius})])
    res = renderer.render(scene, *size)
    expected = sphere_disc_area(radius, math.dist((5, 5, -10), (0, 0, 0)), 60, size[1])
    assert res.mask.sum() == pytest.approx(expected, rel=0.01)
    ys, xs = np.nonzero(res.mask)
    # centred on the image
    assert xs.mean() == pytest.approx(size[0] / 2 - 0.5, abs=0.5)
    assert ys.mean() == pytest.approx(size[1] / 2 - 0.5, abs=0.5)


def test_depth_and_distance_at_the_centre(renderer):
    scene = Scene([Shape.of(2, slots={"a": 2.0})])
    res = renderer.render(scene, 257, 257)
    d = math.dist((5, 5, -10), (0, 0, 0))
    assert res.distance[128, 128] == pytest.approx(d - 2.0, abs=2e-3)
    assert res.depth[128, 128] == pytest.approx(d - 2.0, abs=2e-3)
    assert res.distance[0, 0] == 0 and not res.mask[0, 0]


def test_same_scene_renders_identical_pixels(renderer):
    scene = Scene([Shape.of(13, rotation=(20, 30, 40), rgb=(0.2, 0.5, 0.9)),
                   Shape.of(2, position=(1, 1, 0), blend=0.5, op=Op.SUBTRACT)])
    a = renderer.render(scene, 200, 150)
    b = renderer.render(scene, 200, 150)
    assert np.array_equal(a.colour, b.colour) and np.array_equal(a.depth, b.depth)
    assert a.colour.shape == (150, 200, 3)


def test_shape_ids_and_screen_orientation(renderer):
    """Unity convention: from the default camera +x is to the right, +y up."""
    cam = Camera(position=(0, 0, -10))
    scene = Scene([Shape.of(2, slots={"a": 1.0}, position=(2.5, 0, 0)),
                   Shape.of(2, slots={"a": 1.0}, position=(0, 2.5, 0))], camera=cam)
    res = renderer.render(scene, 256, 256)
    ys, xs = np.nonzero(res.shape_id == 0)
    assert xs.mean() > 170 and abs(ys.mean() - 127.5) < 2
    ys, xs = np.nonzero(res.shape_id == 1)
    assert ys.mean() < 85 and abs(xs.mean() - 127.5) < 2
    assert set(np.unique(res.shape_id)) == {-1, 0, 1}


def test_parameter_edit_does_not_recompile(gl_ctx):
    r = Renderer(gl_ctx)
    scene = Scene([Shape.of(2), Shape.of(13, position=(2, 0, 0), blend=0.7)])
    r.render(scene, 64, 64)                       # a smooth blend: the single-pass shader
    scene.shapes[1].blend = 0.0                   # hard unions only: the deferred programs
    r.render(scene, 64, 64)
    compiled = r.compiles
    scene.shapes[0].dims = (3.0,) + scene.shapes[0].dims[1:]
    scene.shapes[1].position = (1, 1, 1)
    scene.shapes[1].hsv = (0.5, 1, 1)
    r.render(scene, 64, 64)
    scene.shapes[1].blend = 0.7                   # hard to smooth and back is a uniform too
    r.render(scene, 64, 64)
    scene.shapes[1].blend = 0.0
    r.render(scene, 64, 64)
    assert r.compiles == compiled
    scene.shapes[1].op = Op.SUBTRACT
    r.render(scene, 64, 64)
    assert r.compiles == compiled + 1


def test_failed_compile_keeps_the_last_good_program(gl_ctx, monkeypatch):
    r = Renderer(gl_ctx, deferred=False)      # the deferred path's fallback: test_culling.py
    good = Scene([Shape.of(2)])
    first = r.render(good, 64, 64)
    real = codegen.fragment_source
    monkeypatch.setattr(codegen, "fragment_source",
                        lambda scene, cull=True: real(scene, cull).replace("float mapD(vec3 p) {",
                                                                       "float mapD(vec3 p) { oops;"))
    broken = Scene([Shape.of(13)])
    res = r.render(broken, 64, 64)
    assert r.error is not None and "oops" in r.error
    assert np.array_equal(res.colour, first.colour)       # still the sphere
    fresh = Renderer(gl_ctx, deferred=False)
    with pytest.raises(ShaderError):
        fresh.render(broken, 64, 64)


def test_culling_does_not_change_the_picture(gl_ctx):
    rng = np.random.default_rng(3)
    shapes = [Shape.of(int(rng.choice([0, 2, 13])), position=tuple(rng.uniform(-4, 4, 3)),
                       rotation=tuple(rng.uniform(0, 90, 3)), op=Op(int(rng.choice([0, 0, 0, 2]))),
                       blend=float(rng.choice([0, 0.4])), rgb=tuple(rng.uniform(0, 1, 3)))
              for _ in range(12)]
    shapes[0].op = Op.UNION
    shapes.append(Shape.of(2, slots={"a": 4.5}, op=Op.INTERSECT, blend=0.2))
    scene = Scene(shapes)
    culled = Renderer(gl_ctx, cull=True).render(scene, 160, 120)
    plain = Renderer(gl_ctx, cull=False).render(scene, 160, 120)
    assert plain.mask.sum() > 2000
    assert (culled.mask != plain.mask).sum() <= 3
    diff = np.abs(culled.colour.astype(int) - plain.colour.astype(int))
    assert (diff > 8).any(-1).mean() < 0.002


def test_lighting_switches_change_the_image(renderer):
    scene = Scene([Shape.of(13, slots={"a": 1.0}, position=(0, 1.2, 0)),
                   Shape.of(0, slots={"a": 3.0, "b": 0.2}, position=(0, -0.2, 0))])
    full = renderer.render(scene, 128, 128).colour.astype(int)
    scene.settings.shadows = False
    no_shadow = renderer.render(scene, 128, 128).colour.astype(int)
    scene.settings.original_look = True
    original = renderer.render(scene, 128, 128)
    assert (np.abs(full - no_shadow).sum(-1) > 30).sum() > 50       # a cast shadow vanished
    # the original look is Lambert only: albedo (white) times cos, nothing else
    n_dot_l = 0.707 / np.linalg.norm((0.5, -0.707, 0.5))
    top = original.colour[original.mask & (original.shape_id == 0)]
    assert np.abs(top.max(0) / 255 - n_dot_l).max() < 0.02


def test_empty_scene_is_all_sky(renderer):
    res = renderer.render(Scene([]), 32, 32)
    assert not res.mask.any()
    # the original's gradient: white at the top, (0.863, 0.983, 1) at the bottom
    assert res.colour[0, 0].tolist() == pytest.approx([255, 255, 255], abs=2)
    assert res.colour[-1, 0].tolist() == pytest.approx([220, 251, 255], abs=2)


def test_leading_intersect_leaves_nothing_as_in_the_original(renderer):
    res = renderer.render(Scene([Shape.of(2, op=Op.INTERSECT)]), 32, 32)
    assert not res.mask.any()
    legacy = renderer.render(Scene([Shape.of(2, op=Op.SUBTRACT_REVERSED)]), 64, 64)
    plain = renderer.render(Scene([Shape.of(2)]), 64, 64)
    assert np.array_equal(legacy.mask, plain.mask)     # shape minus nothing is the shape


def test_scene_bounding_sphere_changes_no_pixel(gl_ctx, monkeypatch):
    """Marching only inside the scene's bounding sphere is an optimisation, not an approximation."""
    scene = Scene([Shape.of(13, slots={"a": 1.2}, position=(-1, 0, 0), rgb=(0.2, 0.4, 0.9)),
                   Shape.of(2, slots={"a": 1.0}, position=(1.2, 0.5, 0), blend=0.93),
                   Shape.of(0, slots={"a": 0.5, "b": 3.0}, op=Op.SUBTRACT),
                   Shape.of(6, position=(0, 2.5, 0), blend=0.5)])
    bounded = Renderer(gl_ctx).render(scene, 200, 150)
    monkeypatch.setattr(codegen, "scene_bound", lambda s, spheres=None: (0.0, 0.0, 0.0, 0.0))
    unbounded = Renderer(gl_ctx).render(scene, 200, 150)
    assert bounded.mask.sum() > 1500
    assert (bounded.mask != unbounded.mask).sum() <= 2
    diff = np.abs(bounded.colour.astype(int) - unbounded.colour.astype(int)).max(-1)
    assert (diff > 8).mean() < 0.003


def test_scene_bound_encloses_every_shape_and_ignores_subtraction():
    scene = Scene([Shape.of(2, slots={"a": 1.0}, position=(3, 0, 0)),
                   Shape.of(2, slots={"a": 1.0}, position=(-3, 0, 0), blend=0.5),
                   Shape.of(2, slots={"a": 9.0}, op=Op.SUBTRACT)])
    x, y, z, r = codegen.scene_bound(scene)
    for c in ((3, 0, 0), (-3, 0, 0)):
        assert math.dist((x, y, z), c) + 1.0 <= r
    assert r < 9.0                                  # the subtracted sphere does not count
    assert codegen.scene_bound(Scene([Shape.of(8)]))[3] == 0.0   # a plane: unbounded


def test_the_interpreter_draws_what_the_specialised_shader_draws(gl_ctx):
    """bench/render.py's baseline (shaders/interpreter.glsl: one program for every scene, a
    run-time switch on type and operation) renders a CSG scene with a blend as the generated
    shader does, so the bench compares equal pictures."""
    scene = Scene(camera=Camera(), shapes=[
        Shape.of(11, position=(0.0, 0.0, 0.0), rgb=(0.9, 0.2, 0.2)),
        Shape.of(2, position=(0.8, 0.5, 0.0), slots={"a": 1.2}, op=Op.SUBTRACT, rgb=(0.2, 0.3, 0.9)),
        Shape.of(3, position=(0.0, -1.0, 0.0), op=Op.UNION, blend=0.3, rgb=(0.2, 0.8, 0.3))])
    w, h = 96, 72
    r = Renderer(gl_ctx, deferred=False)
    fbo = gl_ctx.framebuffer([gl_ctx.texture((w, h), 4), gl_ctx.texture((w, h), 4, dtype="f4")])
    r.draw(scene, fbo, w, h)
    ref = np.frombuffer(fbo.color_attachments[0].read(), np.uint8).reshape(h, w, 4)[..., :3].astype(int)
    hit = np.frombuffer(fbo.color_attachments[1].read(), np.float32).reshape(h, w, 4)[..., 2] > 0.5
    prog = gl_ctx.program(vertex_shader=codegen.VERTEX_SOURCE, fragment_shader=codegen.interpreter_source(8))
    r.set_uniforms(prog, scene, w, h)
    prog["u_count"].value = len(scene.shapes)
    ubo = gl_ctx.buffer(codegen.pack_interpreter(scene, 8).tobytes())
    prog["Shapes"].binding = 0
    ubo.bind_to_uniform_block(0)
    fbo.use()
    fbo.viewport = (0, 0, w, h)
    gl_ctx.vertex_array(prog, []).render(vertices=3)
    img = np.frombuffer(fbo.color_attachments[0].read(), np.uint8).reshape(h, w, 4)[..., :3].astype(int)
    hit2 = np.frombuffer(fbo.color_attachments[1].read(), np.float32).reshape(h, w, 4)[..., 2] > 0.5
    assert 0.04 < hit.mean() < 0.8                               # the scene is in view
    assert (hit != hit2).sum() <= 3
    diff = np.abs(img - ref).max(-1)
    assert (diff > 8).mean() < 0.01 and np.median(diff[hit]) <= 2
    r.bind_resting_framebuffer()
    for obj in (ubo, prog, fbo):
        obj.release()


def test_shader_includes_expand_and_a_cycle_is_named(tmp_path, monkeypatch):
    (tmp_path / "a.glsl").write_text('// a\n#include "b.glsl"\n')
    (tmp_path / "b.glsl").write_text('// b\n#include "c.glsl"\n')
    (tmp_path / "c.glsl").write_text('float c() { return 1.0; }\n')
    monkeypatch.setattr(codegen.resources, "files", lambda package: tmp_path)
    assert codegen.shader_text("a.glsl") == "// a\n// b\nfloat c() { return 1.0; }"
    (tmp_path / "c.glsl").write_text('#include "a.glsl"\n')
    with pytest.raises(ValueError, match=r"include cycle a\.glsl -> b\.glsl -> c\.glsl -> a\.glsl"):
        codegen.shader_text("a.glsl")


def test_every_shader_file_is_packaged():
    """pyproject's package data names every file of shaders/ (a .vert once went unlisted)."""
    import fnmatch
    import re
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]
    block = re.search(r"\[tool\.setuptools\.package-data\]\s*\nshaders = \[([^\]]*)\]",
                      (root / "pyproject.toml").read_text())
    patterns = re.findall(r'"([^"]+)"', block.group(1))
    files = [p.name for p in (root / "shaders").iterdir() if p.is_file() and p.suffix != ".py"]
    assert len(files) >= 15
    assert [f for f in files if not any(fnmatch.fnmatch(f, pat) for pat in patterns)] == []
