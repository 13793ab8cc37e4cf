"""`predict_image` and `sdfnet predict` never crash on bad images and say why."""
import numpy as np
import pytest
from PIL import Image

from sdfcore.learn.predict import predict_image


@pytest.fixture(scope="module")
def rendered(gl_ctx):
    from sdfcore.dataset import DatasetOptions
    from sdfcore.learn.data import render_scenes, sample
    scenes = sample(DatasetOptions(seed=99, max_shapes=2), 2)
    colour, mask = render_scenes(scenes, 128)
    return scenes, colour, mask


def _check_failure(scene, info, *words):
    assert scene.shapes == [] and info["low_confidence"] and info["confidence"] == 0.0
    msg = info["message"].lower()
    assert any(w in msg for w in words), msg


def test_bad_files_give_clear_messages(tmp_path, gl_ctx):
    corrupt = tmp_path / "corrupt.png"
    corrupt.write_bytes(b"\x89PNG\r\n\x1a\n" + b"garbage" * 50)
    _check_failure(*predict_image(corrupt), "corrupt", "not an image")
    text = tmp_path / "notes.png"
    text.write_text("hello")
    _check_failure(*predict_image(text), "not an image")
    _check_failure(*predict_image(tmp_path / "missing.png"), "does not exist")
    _check_failure(*predict_image(tmp_path), "folder")
    good = tmp_path / "t.png"
    Image.fromarray(np.full((64, 64, 3), 200, np.uint8)).save(good)
    truncated = tmp_path / "truncated.png"
    truncated.write_bytes(good.read_bytes()[:60])
    _check_failure(*predict_image(truncated), "corrupt", "truncated", "not an image")


def test_bad_arrays_give_clear_messages(gl_ctx):
    _check_failure(*predict_image(np.zeros((4, 4, 3), np.uint8)), "at least")
    _check_failure(*predict_image(np.zeros((0, 0))), "empty")
    _check_failure(*predict_image(np.zeros((10,))), "shape", "expected")
    _check_failure(*predict_image(np.full((80, 80), 128, np.uint8)), "no object", "background")
    _check_failure(*predict_image(np.zeros((20, 900, 3), np.uint8)), "elongated")
    _check_failure(*predict_image(np.array([["a"]], dtype=object)), "not numeric", "empty")


def test_odd_but_valid_images_predict(tmp_path, rendered):
    _, colour, mask = rendered
    img = colour[0]
    grey = tmp_path / "grey.png"
    Image.fromarray(img).convert("L").save(grey)
    rgba = np.dstack([img, np.where(mask[0], 255, 0).astype(np.uint8)])
    alpha = tmp_path / "alpha.png"
    Image.fromarray(rgba, "RGBA").save(alpha)
    sixteen = tmp_path / "sixteen.png"
    Image.fromarray((img[..., 1].astype(np.uint16) * 257)).save(sixteen)
    huge = np.kron(img, np.ones((24, 24, 1), np.uint8))            # 3072 x 3072
    cases = {"grey": grey, "alpha": alpha, "16-bit": sixteen, "huge": huge,
             "float with NaN": np.where(mask[0][..., None], img / 255.0, np.nan),
             "jpeg-ish noise": np.clip(img + np.random.default_rng(0).normal(0, 25, img.shape),
                                       0, 255).astype(np.uint8)}
    for name, source in cases.items():
        scene, info = predict_image(source)
        assert isinstance(info["message"], str) and info["message"], name
        assert 0.0 <= info["confidence"] <= 1.0, name
        if scene.shapes:
            scene.validate()
            assert info["mask"].dtype == bool and info["mask"].any(), name
    _, info = predict_image(alpha)
    assert info["segmentation"] == "alpha"


def test_cli_predict_writes_a_scene_or_says_why(tmp_path, rendered):
    from sdfcore.cli import main
    from sdfcore.csvio import read_scene
    _, colour, _ = rendered
    img = tmp_path / "render.png"
    Image.fromarray(colour[1]).save(img)
    out = tmp_path / "scene.csv"
    assert main(["predict", str(img), "-o", str(out), "--max-shapes", "2"]) == 0
    scene = read_scene(out)
    assert 1 <= len(scene.shapes) <= 2
    # written as a person would: at most 4 decimals (degrees 3), no 1e-9 noise
    cells = [c for line in out.read_text().splitlines()[1:] for c in line.split(",")[1:]]
    assert cells and all("e" not in c and len(c.partition(".")[2]) <= 4 for c in cells)
    bad = tmp_path / "bad.jpg"
    bad.write_bytes(b"not a jpeg")
    assert main(["predict", str(bad), "-o", str(tmp_path / "x.csv")]) == 2
    assert not (tmp_path / "x.csv").exists()


def test_holes_the_background_shows_through_stay_background(renderer):
    """A torus face-on and a box frame: the sky seen through them is not object (a filled
    target made a box frame's fit a solid square)."""
    from sdfcore.learn.decode import dataset_look
    from scipy import ndimage
    from sdfcore.learn.segment import object_mask
    from sdfcore.scene import Camera, Scene, Shape
    for shape in (Shape.of(3, slots={"a": 2.5, "b": 0.5}, rgb=(0.9, 0.2, 0.2)),
                  Shape.of(17, slots={"a": 2.0, "b": 2.0, "c": 2.0, "d": 0.2},
                           rgb=(0.2, 0.8, 0.3))):
        sc = dataset_look(Scene(shapes=[shape], camera=Camera(position=(0.0, 0.0, -12.0))))
        res = renderer.render(sc, 128, 128)
        rgb = res.colour.astype(np.float32) / 255
        mask, method = object_mask(rgb)
        assert method == "render background"
        union = (mask | res.mask).sum()
        assert (mask & res.mask).sum() / union > 0.97
        assert res.mask.sum() < 0.85 * ndimage.binary_fill_holes(res.mask).sum()     # a real hole
        # an alpha channel's holes are transparent: they stay background too
        amask, how = object_mask(rgb, res.mask.astype(np.float32))
        assert how == "alpha" and np.array_equal(amask, res.mask)
