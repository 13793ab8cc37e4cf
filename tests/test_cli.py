"""`sdfnet render` and `sdfnet primitives` as a user runs them."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from sdfcore import csvio
from sdfcore.cli import main
from sdfcore.scene import Scene, Shape

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_render_bottle_with_depth_and_mask(tmp_path, gl_ctx, capsys):
    out, depth, mask = tmp_path / "b.png", tmp_path / "d.npy", tmp_path / "m.png"
    assert main(["render", str(EXAMPLES / "bottle.csv"), "-o", str(out), "--size", "160x120",
                 "--depth", str(depth), "--mask", str(mask)]) == 0
    assert "rendered 1 image(s) at 160x120" in capsys.readouterr().out
    img = np.asarray(Image.open(out))
    assert img.shape == (120, 160, 3)
    m = np.asarray(Image.open(mask)) > 0
    d = np.load(depth)
    assert 300 < m.sum() < 160 * 120 / 2
    assert (d[m] > 5).all() and (d[~m] == 0).all()
    # a green bottle: the covered pixels are mostly green
    assert (img[m][:, 1] > img[m][:, 0]).mean() > 0.8


def test_render_all_images_of_a_multi_image_csv(tmp_path, renderer):
    """Each file holds its own image, drawn with --original-look: pixel for pixel the render of
    that image's scene (Lambert only), which differs from the other images and from the
    default look."""
    assert main(["render", str(EXAMPLES / "blend.csv"), "--all", "-o", str(tmp_path / "all"),
                 "--size", "64x64", "--original-look"]) == 0
    names = ["blend_0.00.png", "blend_0.36.png", "blend_0.59.png", "blend_0.93.png"]
    assert sorted(p.name for p in (tmp_path / "all").iterdir()) == names
    scenes = csvio.read_scenes(EXAMPLES / "blend.csv")
    written = {n: np.asarray(Image.open(tmp_path / "all" / n)) for n in names}
    for name, scene in scenes.items():
        scene.settings.original_look = True
        expected = renderer.render(scene, 64, 64).colour
        assert np.array_equal(written[name], expected), name
        scene.settings.original_look = False
        assert (np.abs(renderer.render(scene, 64, 64).colour.astype(int) - expected).max(-1) > 8).sum() > 100
    for a, b in zip(names, names[1:]):            # a larger blend, a different picture
        assert (np.abs(written[a].astype(int) - written[b]).max(-1) > 8).sum() > 20, (a, b)


# --- the camera options, checked against a pinhole camera derived here ----------------------

SPHERE_CENTRE, SPHERE_RADIUS = np.array([2.5, 0.8, -1.2]), 0.6


def pinhole_pixel(eye, target, fov_deg, point, width, height):
    """(column, row) of a point seen by a camera at eye looking at target, y up, right = up x
    forward (a left-handed screen: x right, y up), pixel (0, 0) the top-left corner's."""
    eye, target, point = (np.asarray(v, float) for v in (eye, target, point))
    f = (target - eye) / np.linalg.norm(target - eye)
    r = np.cross([0.0, 1.0, 0.0], f)
    r /= np.linalg.norm(r)
    u = np.cross(f, r)
    rel = point - eye
    t = np.tan(np.radians(fov_deg) / 2)
    x = (rel @ r) / (rel @ f) / (t * width / height)
    y = (rel @ u) / (rel @ f) / t
    return (x + 1) / 2 * width, (1 - y) / 2 * height


def sphere_csv(tmp_path):
    path = tmp_path / "sphere.csv"
    csvio.write_scene(path, Scene([Shape.of(2, slots={"a": SPHERE_RADIUS}, position=tuple(SPHERE_CENTRE))]),
                      filename="sphere.png")
    return path


def rendered_disc(tmp_path, csv, *options, size=(128, 96)):
    """Centroid (column, row) in pixels of the sphere's mask written by the CLI, and its area."""
    mask = tmp_path / "mask.npy"
    code = main(["render", str(csv), "-o", str(tmp_path / "img.png"), "--size", f"{size[0]}x{size[1]}",
                 "--mask", str(mask), *options])
    assert code == 0
    m = np.load(mask) >= 0
    rows, cols = np.nonzero(m)
    return cols.mean() + 0.5, rows.mean() + 0.5, m.sum()


def test_camera_option_moves_the_view(tmp_path, gl_ctx):
    """The sphere's mask centre lands where a pinhole camera at --camera (looking at the
    default target, the origin, 60 degrees) projects the sphere's centre, within 1 pixel (the
    perspective offset of a sphere's outline from its centre's image is < 0.1 pixel here), and
    not where the default camera (5, 5, -10) puts it."""
    csv, (w, h) = sphere_csv(tmp_path), (128, 96)
    default = pinhole_pixel((5, 5, -10), (0, 0, 0), 60, SPHERE_CENTRE, w, h)
    x, y, _ = rendered_disc(tmp_path, csv)
    assert np.hypot(x - default[0], y - default[1]) < 1.0, ((x, y), default)
    eye = (-3.0, 2.0, 9.0)                       # behind the origin, seen from the other side
    moved = pinhole_pixel(eye, (0, 0, 0), 60, SPHERE_CENTRE, w, h)
    assert np.hypot(moved[0] - default[0], moved[1] - default[1]) > 20
    x, y, _ = rendered_disc(tmp_path, csv, "--camera=" + ",".join(map(str, eye)))
    assert np.hypot(x - moved[0], y - moved[1]) < 1.0, ((x, y), moved)


def test_target_and_fov_options_frame_the_sphere(tmp_path, gl_ctx):
    """Looking at the sphere's centre, its outline is the circle of angular radius
    asin(r / distance) about the view axis: the mask is the set of pixels whose centre's ray
    (pinhole camera, --fov vertical) lies within that angle, up to 2 outline pixels (300 and
    1240 pixels at 40 and 20 degrees)."""
    csv, (w, h) = sphere_csv(tmp_path), (128, 96)
    eye = np.array([4.0, 3.0, -9.0])
    axis = (SPHERE_CENTRE - eye) / np.linalg.norm(SPHERE_CENTRE - eye)
    half_angle = np.arcsin(SPHERE_RADIUS / np.linalg.norm(SPHERE_CENTRE - eye))
    r = np.cross([0.0, 1.0, 0.0], axis)
    r /= np.linalg.norm(r)
    u = np.cross(axis, r)
    for fov in (40.0, 20.0):
        t = np.tan(np.radians(fov) / 2)
        xs = ((np.arange(w) + 0.5) / w * 2 - 1) * t * w / h
        ys = (1 - (np.arange(h) + 0.5) / h * 2) * t
        rays = axis + xs[None, :, None] * r + ys[:, None, None] * u
        cos = (rays @ axis) / np.linalg.norm(rays, axis=-1)
        expected = cos > np.cos(half_angle)
        mask = tmp_path / "mask.npy"
        assert main(["render", str(csv), "-o", str(tmp_path / "img.png"), "--size", f"{w}x{h}",
                     "--mask", str(mask), "--camera=" + ",".join(map(str, eye)),
                     "--target=" + ",".join(map(str, SPHERE_CENTRE)), "--fov", str(fov)]) == 0
        got = np.load(mask) >= 0
        assert expected.sum() > 250
        assert (got != expected).sum() <= 2, (fov, got.sum(), expected.sum())     # measured: 0


def test_bad_csv_fails_with_row_and_column(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    text = (EXAMPLES / "bottle.csv").read_text().replace("bottle.png,1,0", "bottle.png,77,0")
    bad.write_text(text)
    assert main(["render", str(bad), "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "row 2, column 'shape': unknown shape index 77" in err
    assert not (tmp_path / "x.png").exists()


def test_unwritable_output_fails_clearly(tmp_path, gl_ctx, capsys):
    code = main(["render", str(EXAMPLES / "bottle.csv"), "-o", str(tmp_path / "no" / "x.png"),
                 "--size", "32x32"])
    assert code == 1 and "does not exist" in capsys.readouterr().err


def test_bad_size_is_an_argument_error(capsys):
    with pytest.raises(SystemExit) as e:
        main(["render", "x.csv", "-o", "y.png", "--size", "big"])
    assert e.value.code == 2 and "expected WxH" in capsys.readouterr().err


def test_primitives_json_lists_slots_and_kind(capsys):
    assert main(["primitives", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    by_index = {r["index"]: r for r in rows}
    assert by_index[2]["name"] == "Sphere" and by_index[2]["kind"] == "exact"
    assert by_index[2]["slots"][0]["slot"] == "a" and by_index[2]["slots"][0]["label"] == "radius"
    assert all(r["kind"] in ("exact", "bound", "unsigned") for r in rows)


def test_console_script_starts_without_torch():
    code = ("import sys; from sdfcore.cli import build_parser; build_parser(); "
            "print('torch' in sys.modules, 'moderngl' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
