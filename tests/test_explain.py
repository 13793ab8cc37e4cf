"""Image to model by explanation: decomposition, exact scoring, ranking, MDL, budgets, stop.

Searches run on a render budget (``renders=``), not on seconds, so every result here is the
same on any machine and load.
"""
import threading

import numpy as np
import pytest

from sdfcore.learn.explain.decompose import DARK, decompose_image
from sdfcore.learn.explain import pipeline as P
from sdfcore.learn.explain.hypothesis import from_shape, scene_of
from sdfcore.learn.explain.search import Candidate, Clock, Evaluator, starts
from sdfcore.learn.explain.score import make_target
from sdfcore.learn.segment import object_mask
from sdfcore import primitives as prims
from sdfcore.scene import Camera, Light, Op, Scene, Shape

LIGHT = Light(direction=(0.5, -0.707, 0.5))


def _scene(shapes, original=True, size=128):
    sc = Scene(shapes=shapes, light=LIGHT)
    # the generator's hit test (a quarter of a pixel), which the search uses too
    sc.settings.hit_epsilon = 0.25 * 2 * np.tan(np.radians(30)) / size
    sc.settings.original_look = original
    sc.settings.shadows = sc.settings.ambient_occlusion = not original
    return sc


def _decompose(renderer, scene, size=128):
    rgb = renderer.render(scene, size, size).colour.astype(np.float32) / 255
    mask, method = object_mask(rgb, None)
    return decompose_image(rgb, mask, method)


def _evaluator(dec, res=48, original=True):
    target = make_target(dec, 60.0, res)
    pixel = 2 * np.tan(np.radians(30)) / dec.mask.shape[0]
    base = Scene(camera=Camera(), light=LIGHT,
                 settings=P.search_settings(original, pixel, 12.25))
    hsv = {r.label: r.hsv for r in dec.regions}
    return Evaluator(target, base, lambda k: hsv.get(k, (0, 0, 1)), Clock(1e9),
                     types=prims.DATASET_SHAPES, slots=4), target


def _hsv(h):
    return (h, 1.0, 1.0)


@pytest.mark.parametrize("hues", [(0.0, 0.33), (0.0, 0.33, 0.66), (0.1, 0.5, 0.8)])
def test_decomposition_finds_one_region_per_hue(renderer, hues):
    shapes = [Shape.of(2, position=(2.2 * i - 2.2 * (len(hues) - 1) / 2, 0, 0), slots={"a": 1.0},
                       hsv=_hsv(h)) for i, h in enumerate(hues)]
    dec = _decompose(renderer, _scene(shapes))
    assert len(dec.regions) == len(hues)
    got = sorted(r.hsv[0] for r in dec.regions)
    assert np.allclose(got, sorted(hues), atol=6 / 360)
    # every lit object pixel has a region; black (unlit) ones are DARK, not another region's
    assert ((dec.labels > 0) == dec.mask).all()
    assert (dec.labels == DARK).sum() > 0.05 * dec.mask.sum()


def test_the_true_scene_reproduces_the_image_exactly(renderer):
    sc = _scene([Shape.of(3, rotation=(60, 20, 0), slots={"a": 1.8, "b": 0.5}, hsv=_hsv(0.6))])
    dec = _decompose(renderer, sc)
    ev, target = _evaluator(dec)
    truth = Candidate([from_shape(sc.shapes[0], sc.camera, 1)])
    moved = Candidate([from_shape(sc.shapes[0].copy(position=(0.15, 0, 0)), sc.camera, 1)])
    ev([truth, moved])
    assert truth.err < 3.0                      # tile pixels (of ~1000 object pixels)
    assert moved.err > 40 * max(truth.err, 0.1)


def test_packed_batches_render_what_the_scene_path_renders(renderer):
    from sdfcore.learn.explain.hyprender import render_hypotheses
    from sdfcore.learn.explain.score import errors
    sc = _scene([Shape.of(13, rotation=(20, 30, 0), hsv=_hsv(0.3))])
    dec = _decompose(renderer, sc)
    ev, target = _evaluator(dec, res=40)
    rng = np.random.default_rng(1)
    pop = starts(1, prims.DATASET_SHAPES, 2.0, 0.0, 0.0, 12.25, rng, per_type=2)
    pop += [Candidate([a.shapes[0], b.shapes[0].copy(op=Op(k % 3), tx=0.04)])
            for k, (a, b) in enumerate(zip(pop[:10], pop[-10:]))]
    ev(pop)
    scenes = [scene_of(c.shapes, ev.base, ev.hsv_of) for c in pop]
    colour, ids = render_hypotheses(scenes, target.window, target.res, ev.key)
    region_of = np.zeros((len(pop), 3), np.int64)
    for j, c in enumerate(pop):
        region_of[j, 1:len(c.shapes) + 1] = [h.region for h in c.shapes]
    ref = errors(target, colour, ids, region_of)
    fast = np.array([c.err for c in pop])
    diff = np.abs(fast - ref)                  # Euler angles rounded to 0.001 degree
    assert diff.max() <= 1.0 and diff.mean() < 0.05
    assert ref.std() > 50                      # and the candidates really differ
    # the batch's bounds and step scales are codegen's, candidate by candidate
    from sdfcore import codegen
    from sdfcore.learn.explain.hyprender import window_renderer
    from sdfcore.learn.explain.packed import pack_batch
    batch = pack_batch(pop, ev.base, {1: (1.0, 0.0, 0.0)}, window_renderer(target.window),
                       ev.key, target.res)
    for proxy, scene in zip(batch.scenes, scenes):
        assert np.allclose(proxy.bound, codegen.scene_bound(scene), rtol=0, atol=1e-4)
        assert proxy.step_scale == codegen.step_scale(scene)


EASY = [(2, {"a": 2.5}, (0, 0, 0)), (13, {"a": 1.8}, (25, 40, 10)),
        (0, {"a": 1.5, "b": 2.5}, (70, 10, 30)), (3, {"a": 2.5, "b": 0.7}, (60, 20, 0))]


@pytest.mark.parametrize("index,slots,rotation", EASY)
def test_scoring_ranks_the_true_type_first(renderer, index, slots, rotation):
    """Every dataset type at the true pose, sized like the truth, scores worse than it."""
    from sdfcore.learn.explain.hypothesis import sized_dims
    sc = _scene([Shape.of(index, rotation=rotation, slots=slots, hsv=_hsv(0.55))])
    dec = _decompose(renderer, sc)
    ev, _ = _evaluator(dec)
    truth = from_shape(sc.shapes[0], sc.camera, 1)
    radius = float(np.linalg.norm(sc.shapes[0].world_bounds()[1]))
    others = [Candidate([truth.copy(index=t, dims=sized_dims(t, radius))])
              for t in prims.DATASET_SHAPES if t != index]
    best = Candidate([truth])
    ev([best] + others)
    assert best.err < 3.0 and min(c.err for c in others) > 10 * max(best.err, 1.0)


@pytest.mark.parametrize("index,slots,rotation", EASY)
def test_predict_explains_easy_single_shapes(renderer, index, slots, rotation):
    from sdfcore.learn.predict import predict_image
    sc = _scene([Shape.of(index, rotation=rotation, slots=slots, hsv=_hsv(0.55))])
    img = renderer.render(sc, 128, 128).colour
    scene, info = predict_image(img, refine_seconds=2.0, renders=2500)
    assert [s.index for s in scene.shapes] == [index]
    assert info["silhouette_iou"] > 0.93
    assert abs(scene.shapes[0].hsv[0] - 0.55) < 0.02


def test_mdl_drops_a_shape_that_changes_no_pixel_and_keeps_one_that_does(renderer):
    big = Shape.of(2, slots={"a": 2.0}, hsv=_hsv(0.0))
    hidden = Shape.of(13, slots={"a": 0.8}, hsv=_hsv(0.0))           # inside the sphere
    side = Shape.of(13, position=(2.4, 0, 0), slots={"a": 1.0}, hsv=_hsv(0.0))
    sc = _scene([big, side])
    dec = _decompose(renderer, sc)
    ev, _ = _evaluator(dec)
    rep = P.Report()
    hyp = lambda s: from_shape(s, sc.camera, 1)               # noqa: E731
    kept = P.prune(Candidate([hyp(big), hyp(hidden), hyp(side)]), ev, rep)
    assert [h.index for h in kept.shapes] == [2, 13] and rep.pruned == 1
    assert abs(kept.shapes[1].tx - hyp(side).tx) < 1e-9      # the visible box stayed


def test_two_shapes_of_one_colour_are_split_when_one_cannot_explain_them(renderer, monkeypatch):
    # a T: a wide flat disc and a thin post standing on it; no single primitive is both
    body = Shape.of(0, slots={"a": 2.6, "b": 0.35}, hsv=_hsv(0.33))
    head = Shape.of(0, position=(0, 2.0, 0), slots={"a": 0.45, "b": 1.6}, hsv=_hsv(0.33))
    dec = _decompose(renderer, _scene([body, head]))
    assert len(dec.regions) == 1
    scene, rep = P.explain(dec, Camera(), LIGHT, 2.0, renders=3000,
                           rng=np.random.default_rng(0))
    monkeypatch.setattr(P, "MAX_SPLITS", 0)
    one, rep1 = P.explain(dec, Camera(), LIGHT, 2.0, renders=3000,
                          rng=np.random.default_rng(0))
    assert len(scene.shapes) == 2 and rep.splits == 1 and len(one.shapes) == 1
    assert rep.err < 0.75 * rep1.err         # measured 68 vs 120 tile pixels of 324


def test_the_look_is_read_from_the_image(renderer):
    shapes = [Shape.of(13, rotation=(20, 30, 0), hsv=_hsv(0.3))]
    assert P.choose_look(_decompose(renderer, _scene(shapes, original=True))) == "original"
    assert P.choose_look(_decompose(renderer, _scene(shapes, original=False))) == "full"


def test_until_stopped_finishes_with_the_best_so_far_when_stop_is_set(renderer):
    import math
    from sdfcore.learn.predict import predict_image
    sc = _scene([Shape.of(13, rotation=(20, 30, 0), hsv=_hsv(0.3))])
    img = renderer.render(sc, 128, 128).colour
    stop, seen = threading.Event(), []

    def update(scene):
        seen.append(scene)
        if len(seen) >= 3:
            stop.set()
    scene, info = predict_image(img, refine_seconds=math.inf, stop=stop, on_update=update)
    assert stop.is_set() and len(seen) >= 3
    assert scene.shapes and info["silhouette_iou"] > 0.5     # stopped early: any fair fit
    assert [s.index for s in scene.shapes] == [s.index for s in seen[-1].shapes]


def test_no_weights_still_explains_by_rendering(renderer, tmp_path):
    from sdfcore.learn.predict import predict_image
    sc = _scene([Shape.of(13, rotation=(25, 40, 10), slots={"a": 1.8}, hsv=_hsv(0.1))])
    img = renderer.render(sc, 128, 128).colour
    scene, info = predict_image(img, refine_seconds=2.0, renders=2500,
                                weights=tmp_path / "missing.safetensors")
    assert info["timings"].get("cnn") is not None          # tried, found nothing, went on
    assert len(scene.shapes) == 1 and info["silhouette_iou"] > 0.9


def test_batched_quaternions_are_the_generators_bit_for_bit():
    """packed.quaternion_matrices is the batch form of sampling.quaternion_matrix (kept as its
    own per-quaternion formula: the generator calls it per shape, 7x faster than a batch of one)."""
    from sdfcore.dataset.sampling import quaternion_matrix
    from sdfcore.learn.explain.packed import quaternion_matrices
    q = np.random.default_rng(3).normal(size=(2000, 4))
    assert (quaternion_matrices(q) == np.array([quaternion_matrix(x) for x in q])).all()


def test_a_grey_occluder_is_left_open_not_explained_by_extra_shapes(renderer):
    from sdfcore.learn.explain.decompose import HIDDEN
    from sdfcore.learn.predict import predict_image
    sc = _scene([Shape.of(13, rotation=(25, 40, 10), slots={"a": 1.6}, hsv=_hsv(0.1))])
    img = renderer.render(sc, 128, 128).colour.copy()
    ys, xs = np.nonzero(img.astype(int).sum(-1) != img[0, 0].astype(int).sum())
    y0, x0 = ys.min(), xs.min()
    img[y0:y0 + 30, x0:x0 + 30] = 110                   # the occlusion stratum's grey patch
    dec = _decompose_rgb(img)
    assert len(dec.regions) == 1 and dec.flat
    hidden = dec.labels == HIDDEN
    assert 700 <= hidden.sum() <= 900                     # the patch, 30 x 30, less its corners
    scene, info = predict_image(img, refine_seconds=2.0, renders=2500)
    assert [s.index for s in scene.shapes] == [13]
    assert info["silhouette_iou"] > 0.9                  # measured outside the patch


def _decompose_rgb(img):
    rgb = img.astype(np.float32) / 255
    mask, method = object_mask(rgb, None)
    return decompose_image(rgb, mask, method)
