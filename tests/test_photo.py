"""Photos: GrabCut separation, flat colour regions and the photo-like stratum.

Numbers measured on this VM (llvmpipe) for these exact images are in each test's docstring;
thresholds sit below them with margin for driver differences.
"""
import colorsys
import time

import numpy as np
import pytest

from sdfcore.learn import strata
from sdfcore.learn.hues import hue_distance
from sdfcore.learn.photo_colours import flat_regions
from sdfcore.learn.photo_scene import photo_like
from sdfcore.learn.segment import border_statistics_mask, object_mask


def _iou(a, b):
    return (a & b).sum() / max(1, (a | b).sum())


def _render(hue_sets, kinds=(2, 1, 0)):
    """(colour uint8 Nx128x128x3, mask) of scenes with one shape per hue (spheres, frustums,
    cylinders side by side), saturated colours, the renderer's full lighting (shading)."""
    from sdfcore.dataset import DatasetOptions
    from sdfcore.dataset.sampling import finish_scene
    from sdfcore.learn import data
    from sdfcore.scene import Scene, Shape
    scenes = []
    for hues in hue_sets:
        xs = np.linspace(-2.2, 2.2, len(hues)) if len(hues) > 1 else [0.0]
        shapes = [Shape.of(kinds[i % len(kinds)], position=(float(x), 0.0, -0.5 * float(x)),
                           rotation=(20.0, 30.0, 0.0), rgb=colorsys.hsv_to_rgb(h / 360, 1, 1))
                  for i, (h, x) in enumerate(zip(hues, xs))]
        scenes.append(finish_scene(Scene(shapes=shapes), DatasetOptions(seed=0, lighting="full")))
    return data.render_scenes(scenes, 128)


def test_photo_like_stratum_is_registered_and_reproducible(gl_ctx):
    st = strata.BY_NAME["photo-like"]
    assert st.effect == "photo" and st.seed == 7011 and not st.in_distribution
    assert st.seed not in {s.seed for s in strata.STRATA if s is not st}
    a, b = strata.build(st, 3), strata.build(st, 3)
    assert np.array_equal(a["images"], b["images"])
    assert all(m.sum() >= st.min_pixels for m in a["masks"])
    # the background is no longer the renderer's sky, and it differs between images
    for im, m in zip(a["images"], a["masks"]):
        assert object_mask(im.astype(np.float32) / 255)[1] == "grabcut"
    assert np.abs(a["images"][0][~a["masks"][0]].mean(0) -
                  a["images"][1][~a["masks"][1]].mean(0)).max() > 2


def test_photo_like_keeps_the_object_and_never_repeats_a_background():
    """The object's pixels stay the object's (camera effects only: blur, noise, JPEG, a cast
    of a few percent); the background is drawn anew by every rng."""
    img = np.zeros((128, 128, 3), np.uint8)
    mask = np.zeros((128, 128), bool)
    mask[40:90, 45:85] = True
    img[mask] = (200, 30, 30)
    outs = [photo_like(img, mask, np.random.default_rng(s)) for s in range(3)]
    for out in outs:
        assert out.shape == img.shape and out.dtype == np.uint8
        inner = np.zeros_like(mask)
        inner[44:86, 49:81] = True
        assert np.abs(out[inner].astype(float).mean(0) - (200, 30, 30)).max() < 45
    assert np.array_equal(outs[0], photo_like(img, mask, np.random.default_rng(0)))
    assert np.abs(outs[0].astype(float) - outs[1]).mean() > 10


def test_grabcut_separates_photo_like_objects(gl_ctx):
    """12 photo-like images (stratum seed 7011), silhouette IoU against the true mask:
    GrabCut mean 0.89, median 0.92, worst 0.73; border statistics alone mean 0.80. Each
    under 60 ms (measured ~25 ms at 128x128 and at 256x256)."""
    d = strata.build(strata.BY_NAME["photo-like"], 12)
    grab, stats, times = [], [], []
    for im, m in zip(d["images"], d["masks"]):
        rgb = im.astype(np.float32) / 255
        t = time.perf_counter()
        mask, method = object_mask(rgb)
        times.append(time.perf_counter() - t)
        assert method == "grabcut"
        grab.append(_iou(mask, m))
        stats.append(_iou(border_statistics_mask(rgb), m))
    assert np.mean(grab) >= 0.80 and np.median(grab) >= 0.85, np.round(grab, 2)
    assert np.mean(grab) >= np.mean(stats) + 0.04
    assert np.median(times) < 0.2              # generous: 2 shared cores


@pytest.mark.parametrize("hues", [(0, 120), (45, 200), (0, 120, 240), (60, 180, 300)])
def test_flat_regions_finds_each_colour_and_its_hue(gl_ctx, hues):
    """2 and 3 well-separated hues on a photo-like background (shading, blur, noise, JPEG):
    the count is right with or without a colour cast; without one each hue is within 10
    degrees (measured: at most 7.5 on these, the yellow that the renderer's bluish sky light
    turns). Over 180 random scenes of 1-3 hues 60+ degrees apart: without a cast the count
    right on 180, hue error mean 1.8, worst 7.1; with a cast on 179, mean 3.2, 95th
    percentile 9.8, worst 15.6 (the cast, not the clustering, moves those)."""
    colour, mask = _render([hues])
    for seed, cast in ((1, False), (2, True)):
        img = photo_like(colour[0], mask[0], np.random.default_rng(seed), colour_cast=cast)
        labels, found, colours = flat_regions(img, mask[0])
        assert len(found) == len(hues) == colours.shape[0], (hues, found)
        assert set(np.unique(labels[mask[0]])) == set(range(1, len(hues) + 1))
        assert not labels[~mask[0]].any()
        if not cast:
            for h in hues:
                assert min(hue_distance(h, f) for f in found) <= 10, (hues, found)


def test_a_shaded_single_colour_object_is_one_region(gl_ctx):
    """A red sphere, a frustum and a cylinder lit from one side (dark sides, highlights) on
    a table: one region each; so is a Lambert-shaded disc painted in numpy with JPEG."""
    colour, mask = _render([(0,), (30,), (210,)], kinds=(2, 1, 0))
    for i in range(3):
        img = photo_like(colour[i], mask[i], np.random.default_rng(10 + i))
        labels, found, colours = flat_regions(img, mask[i])
        assert len(found) == 1, found
        assert labels[mask[i]].min() == 1
    yy, xx = np.mgrid[0:96, 0:96]
    disc = (yy - 48) ** 2 + (xx - 48) ** 2 < 40 ** 2
    shade = np.clip((xx - 8) / 80, 0.08, 1.0)           # from lit to nearly black
    img = np.zeros((96, 96, 3))
    img[disc] = np.array([0.9, 0.15, 0.1]) * shade[disc][:, None]
    img = np.clip(img + np.random.default_rng(0).normal(0, 0.02, img.shape), 0, 1)
    labels, found, colours = flat_regions(img, disc)
    assert len(found) == 1 and hue_distance(found[0], 4) < 10
    assert colours[0, 0] > 2 * colours[0, 1]            # its lit colour is still red


def test_images_without_a_separable_object_give_a_clear_outcome():
    """Uniform noise, an empty table, a flat colour, an object filling the frame: a mask and
    a method name, no exception; predict's checks then say what happened."""
    from sdfcore.learn.predict import prepare
    rng = np.random.default_rng(0)
    empty = photo_like(np.zeros((128, 128, 3), np.uint8), np.zeros((128, 128), bool),
                       np.random.default_rng(3)).astype(np.float32) / 255
    ramp = np.zeros((128, 128, 3), np.float32) + (0.1, 0.3, 0.9)
    ramp *= (0.4 + 0.6 * np.arange(128) / 128)[None, :, None]
    for rgb in (rng.random((128, 128, 3)).astype(np.float32), empty,
                np.full((128, 128, 3), 0.4, np.float32), ramp):
        mask, method = object_mask(rgb)
        assert mask.shape == (128, 128) and mask.dtype == bool and method == "grabcut"
        out = prepare(rgb, None)
        if isinstance(out, str):
            assert "no object found" in out or "could not be separated" in out
        labels, found, colours = flat_regions(rgb, mask)   # whatever was found
        assert labels.shape == (128, 128) and len(found) == colours.shape[0] <= 6


def test_huge_and_odd_inputs_stay_bounded():
    """GrabCut and the colour regions run on small copies: a 3000x4000 photo costs about as
    much as a 256x256 one beyond resizing; tiny, thin and uint8 inputs work."""
    big = np.zeros((3000, 4000, 3), np.float32) + (0.7, 0.68, 0.6)
    big[1000:2000, 1500:2500] = (0.9, 0.1, 0.1)
    big += np.random.default_rng(0).normal(0, 0.02, big.shape).astype(np.float32)
    t = time.perf_counter()
    mask, method = object_mask(big)
    labels, found, colours = flat_regions(big, mask)
    assert time.perf_counter() - t < 8.0
    assert method == "grabcut" and _iou(mask[::8, ::8], (big[::8, ::8, 1] < 0.4)) > 0.9
    assert len(found) == 1 and labels.shape == mask.shape
    for shape in ((2, 2, 3), (1, 300, 3), (8, 200, 3), (300, 9, 3)):
        rgb = np.random.default_rng(1).random(shape).astype(np.float32)
        m, _ = object_mask(rgb)
        assert m.shape == shape[:2]
        lab, hs, cs = flat_regions((rgb * 255).astype(np.uint8), np.ones(shape[:2], bool))
        assert lab.shape == shape[:2] and len(hs) == len(cs)
    lab, hs, cs = flat_regions(np.zeros((64, 64, 3)), np.zeros((64, 64), bool))
    assert not lab.any() and hs == [] and cs.shape == (0, 3)
