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


def _resampled(mask, shape):
    """`mask` (nearest) at `shape`: the ground truth in the frame of a downsampled input."""
    yi = np.arange(shape[0]) * mask.shape[0] // shape[0]
    xi = np.arange(shape[1]) * mask.shape[1] // shape[1]
    return mask[yi][:, xi]


def _iou(a, b):
    return float((a & b).sum() / (a | b).sum())


def _odd_images(tmp_path, img, truth):
    """name: (source, the segmentation it must use or None: any that finds the object, the
    RGB in 0..1 it must read as, its alpha or None), for a render `img` and its mask."""
    f = img / 255.0
    grey = tmp_path / "grey.png"
    Image.fromarray(img).convert("L").save(grey)
    g = np.asarray(Image.open(grey), np.float64)[..., None].repeat(3, 2) / 255
    rgba = np.dstack([img, np.where(truth, 255, 0).astype(np.uint8)])
    alpha = tmp_path / "alpha.png"
    Image.fromarray(rgba, "RGBA").save(alpha)
    sixteen = tmp_path / "sixteen.png"
    Image.fromarray((img[..., 1].astype(np.uint16) * 257)).save(sixteen)
    huge = np.kron(img, np.ones((24, 24, 1), np.uint8))            # 3072 x 3072
    noisy = np.clip(img + np.random.default_rng(0).normal(0, 25, img.shape), 0, 255).astype(np.uint8)
    return {"grey": (grey, None, g, None),
            "alpha": (alpha, "alpha", f, truth.astype(float)),
            "16-bit": (sixteen, None, f[..., 1:2].repeat(3, 2), None),
            # read at 1024 x 1024 (area average of 3 x 3): the render's pixels 8 x 8 each
            "huge": (huge, "render background", np.kron(f, np.ones((8, 8, 1))), None),
            "float with NaN": (np.where(truth[..., None], f, np.nan), None,
                               np.where(truth[..., None], f, 0.0), None),
            "jpeg-ish noise": (noisy, None, noisy / 255.0, None)}


def test_odd_but_valid_images_read_as_their_pixels(tmp_path, rendered):
    """Grey, alpha, 16-bit, huge, NaN-holed float and noisy images read as the numbers they
    hold (to float32 precision), with the alpha channel only where there is one."""
    from sdfcore.learn.image_input import load_image
    _, colour, mask = rendered
    for name, (source, _, rgb, alpha) in _odd_images(tmp_path, colour[0], mask[0]).items():
        got, got_alpha = load_image(source)
        assert got.shape == rgb.shape and got.dtype == np.float32, name
        err = float(np.abs(got - rgb).max())
        assert err < 1e-6, (name, err)
        if alpha is None:
            assert got_alpha is None, name
        else:
            assert np.abs(got_alpha - alpha).max() < 1e-6, name


def test_odd_but_valid_images_predict(tmp_path, rendered):
    """Each odd input is read, separated and explained: the object mask is the render's own
    (IoU > 0.88; measured 0.917 for the NaN background, 0.954-1.0 for the rest), by alpha where
    there is one and by the render's background for the exact picture, and the scene's
    silhouette covers the object (IoU with the render's mask > 0.65; measured 0.75-0.85 at
    300 renders). Rejecting every image without alpha fails here."""
    _, colour, mask = rendered
    truth = mask[0]
    for name, (source, method, _, _) in _odd_images(tmp_path, colour[0], truth).items():
        # a render budget: the same search on any machine and load
        scene, info = predict_image(source, refine_seconds=1.0, renders=300)
        assert isinstance(info["message"], str) and info["message"], name
        assert 0.0 < info["confidence"] <= 1.0, (name, info["message"])
        assert len(scene.shapes) >= 1, (name, info["message"])
        scene.validate()
        if method is not None:
            assert info["segmentation"] == method, (name, info["segmentation"])
        assert info["segmentation"] != "alpha" or name == "alpha", name
        m = info["mask"]
        assert m.dtype == bool and m.shape == info["silhouette"].shape, name
        gt = _resampled(truth, m.shape)
        assert _iou(m, gt) > 0.88, (name, info["segmentation"], _iou(m, gt))
        assert _iou(info["silhouette"], gt) > 0.65, (name, _iou(info["silhouette"], gt))
        assert info["silhouette_iou"] == pytest.approx(_iou(info["silhouette"], m), abs=1e-6)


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
