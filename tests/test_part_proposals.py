"""The per-part proposal network: its crops, its training labels, its priors, and how the
search uses them."""
import numpy as np
import pytest

from sdfcore import primitives as prims
from sdfcore.learn.explain import part_data as D
from sdfcore.learn.explain import pipeline as P
from sdfcore.learn.explain.decompose import decompose_image
from sdfcore.learn.predict import merge_priors
from sdfcore.learn.segment import object_mask
from sdfcore.scene import Light, Scene, Shape

LIGHT = Light(direction=(0.5, -0.707, 0.5))


def _render(renderer, shapes, size=128):
    sc = Scene(shapes=shapes, light=LIGHT)
    sc.settings.hit_epsilon = 0.25 * 2 * np.tan(np.radians(30)) / size
    sc.settings.original_look = True
    sc.settings.shadows = sc.settings.ambient_occlusion = False
    return sc, renderer.render(sc, size, size)


def _dec(rgb_uint8):
    rgb = rgb_uint8.astype(np.float32) / 255
    mask, method = object_mask(rgb, None)
    return decompose_image(rgb, mask, method)


def test_a_sphere_fills_its_crop_as_a_disc(renderer):
    _, res = _render(renderer, [Shape.of(2, slots={"a": 1.5}, hsv=(0.6, 1, 1))])
    dec = _dec(res.colour)
    labels, crops = D.crops_of(dec)
    assert labels == [1] and crops.shape == (1, D.CHANNELS, D.CROP, D.CROP)
    area = (crops[0, 0] > 0).mean()
    # a disc in a square of (1 + 2 MARGIN) times its diameter
    assert area == pytest.approx(np.pi / 4 / (1 + 2 * D.MARGIN) ** 2, abs=0.04)
    lit = crops[0, 1][crops[0, 0] > 0]
    assert lit.max() > 200 and lit.min() < 60           # Lambert: bright to unlit across it
    assert (crops[0, 2] == 0).all()                      # nothing else in the object


def test_training_labels_are_the_owning_shapes_types(renderer):
    shapes = [Shape.of(2, position=(-1.6, 0, 0), slots={"a": 1.0}, hsv=(0.0, 1, 1)),
              Shape.of(13, position=(1.6, 0, 0), slots={"a": 1.0}, hsv=(0.6, 1, 1))]
    from sdfcore.dataset.batch_render import render_batch
    sc, _ = _render(renderer, shapes)
    img, ids = render_batch([sc], (128, 128), masks=True)
    crops, types = D.labelled_crops(img[0], ids[0], sc)
    assert sorted(types.tolist()) == [2, 13]
    # each crop shows its own shape as the region and the other one as the rest of the object
    for c in crops:
        assert (c[0] > 0).mean() > 0.2 and (c[2] > 0).any()


def test_likely_types_keep_the_mass_of_a_full_distribution_and_all_types_otherwise():
    types = prims.DATASET_SHAPES
    full = {t: 0.001 for t in types}
    full[types[0]], full[types[1]] = 0.9, 0.07
    kept = P.likely_types(types, full)
    assert kept[:2] == (types[0], types[1]) and len(kept) == P.MIN_TYPES
    flat = {t: 1 / len(types) for t in types}
    assert len(P.likely_types(types, flat)) == len(types)       # 97% of a flat one: all 17
    assert P.likely_types(types, {types[0]: 0.8}) == tuple(types)   # a CNN's top 3: no cut


def test_merged_priors_mix_in_the_cnn_and_stay_a_distribution():
    types = prims.DATASET_SHAPES
    from sdfcore.learn import predict as PR
    flat = {t: 1 / len(types) for t in types}
    cnn = {1: {types[3]: 0.6, types[4]: 0.2}, 2: {types[5]: 0.9}}
    out = merge_priors({1: flat, 3: flat}, cnn)           # several regions
    w = PR.CNN_PRIOR_WEIGHT
    assert sum(out[1].values()) == pytest.approx(1.0)
    assert out[1][types[3]] == pytest.approx((1 - w) / len(types) + w * 0.75)
    assert out[2] == cnn[2]                              # a region the parts did not see
    assert out[3] == pytest.approx(flat)                 # ... and one the CNN did not
    one = merge_priors({1: flat}, cnn)                   # one region: the CNN weighs more
    w = PR.CNN_PRIOR_WEIGHT_ONE
    assert one[1][types[3]] == pytest.approx((1 - w) / len(types) + w * 0.75)


EASY = [(2, {"a": 1.6}, (0, 0, 0)), (13, {"a": 1.4}, (25, 40, 10)),
        (3, {"a": 1.6, "b": 0.5}, (60, 20, 0)), (0, {"a": 1.0, "b": 1.6}, (20, 10, 30))]


@pytest.mark.parametrize("index,slots,rotation", EASY)
def test_the_shipped_network_ranks_easy_single_shapes_in_its_top_three(renderer, index, slots,
                                                                     rotation):
    from sdfcore.learn.explain.part_model import region_priors
    _, res = _render(renderer, [Shape.of(index, rotation=rotation, slots=slots,
                                         hsv=(0.3, 1, 1))])
    prior = region_priors(_dec(res.colour))[1]
    assert sum(prior.values()) == pytest.approx(1.0, abs=1e-4)
    top3 = sorted(prior, key=lambda t: -prior[t])[:3]
    assert index in top3 and prior[index] > 0.15


def test_type_accuracy_over_shown_shapes_ignores_the_hidden_ones():
    from sdfcore.learn.metrics import shown_type_accuracy, type_accuracy
    gt = Scene(shapes=[Shape.of(2, position=(0, 0, 0), hsv=(0.0, 1, 1)),
                       Shape.of(13, position=(0, 0, 0), slots={"a": 0.3}, hsv=(0.5, 1, 1)),
                       Shape.of(0, position=(3, 0, 0), hsv=(0.3, 1, 1))])
    pred = Scene(shapes=[Shape.of(2, position=(0, 0, 0), hsv=(0.0, 1, 1)),
                         Shape.of(0, position=(3, 0, 0), hsv=(0.3, 1, 1))])
    assert type_accuracy(pred, gt) == pytest.approx(2 / 3)
    assert shown_type_accuracy(pred, gt, [True, False, True]) == pytest.approx(1.0)
    assert shown_type_accuracy(pred, gt, [True, True, True]) == pytest.approx(2 / 3)
