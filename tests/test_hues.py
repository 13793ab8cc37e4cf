"""Hue clusters count the flat-coloured shapes an image shows, and top up the CNN's count."""
import numpy as np
import pytest

from sdfcore.learn import hues as H
from sdfcore.scene import Scene, Shape


def _three_shapes():
    from sdfcore.learn.decode import dataset_look
    from sdfcore.scene import hsv_to_rgb
    shapes = [Shape.of(13, slots={"a": 1.5}, position=(-2.2, 0.0, 0.0), rotation=(10, 30, 0),
                       rgb=hsv_to_rgb((0.0, 1.0, 1.0))),
              Shape.of(2, slots={"a": 1.6}, position=(0.8, 1.2, -0.5), rgb=hsv_to_rgb((1 / 3, 1.0, 1.0))),
              Shape.of(0, slots={"a": 1.0, "b": 1.4}, position=(1.5, -1.5, 1.0),
                       rotation=(50, 0, 20), rgb=hsv_to_rgb((2 / 3, 1.0, 1.0)))]
    return dataset_look(Scene(shapes=shapes))


def test_a_render_of_three_hues_has_three_clusters(renderer):
    res = renderer.render(_three_shapes(), 128, 128)
    clusters = H.hue_clusters(res.colour, res.mask)
    assert len(clusters) == 3
    got = sorted(c.hue for c in clusters)
    for g, want in zip(got, (0.0, 120.0, 240.0)):
        assert H.hue_distance(g, want) < 6.0
    # the rest of the object faces away from the light (no ambient term): too dark for a hue
    assert 0.4 < sum(c.fraction for c in clusters) <= 1.0
    assert min(c.fraction for c in clusters) > 0.05
    # a grey object (a photo's, say) has no usable hues: the CNN alone decides
    grey = np.repeat(res.colour.mean(-1, keepdims=True), 3, -1).astype(np.uint8)
    assert H.hue_clusters(grey, res.mask) == []
    assert H.hue_clusters(res.colour, np.zeros_like(res.mask)) == []


def test_tops_up_to_the_cluster_count_preferring_matching_colours():
    clusters = [H.HueCluster(0.0, 0.5), H.HueCluster(240.0, 0.3)]
    slot_hues = np.array([2.0, 120.0, 238.0, 60.0])
    # slot 0 explains red; blue is unexplained: slot 2 (blue) is added although slot 1 is likelier
    assert H.colour_consistent([0], [0, 1, 2, 3], slot_hues, clusters) == [0, 2]
    # no colour matches: the likeliest remaining slot
    assert H.colour_consistent([0], [0, 1, 3], slot_hues, clusters) == [0, 1]
    # never more than the cluster count, never fewer than kept
    assert H.colour_consistent([0, 1, 3], [0, 1, 2, 3], slot_hues, clusters) == [0, 1, 3]
    assert H.colour_consistent([0], [0], slot_hues, clusters) == [0]
    # every cluster explained but two hues on one kept slot's colour: still topped up
    assert H.colour_consistent([0], [0, 3], np.array([120.0, 0.0]),
                               [H.HueCluster(118.0, 0.6), H.HueCluster(124.0, 0.3)]) == [0, 3]
    assert H.hue_distance(350.0, 10.0) == pytest.approx(20.0)


def test_predict_reports_the_clusters_and_keeps_at_least_that_many(renderer):
    from sdfcore.learn.predict import predict_image
    res = renderer.render(_three_shapes(), 128, 128)
    scene, info = predict_image(res.colour)
    assert info["hue_clusters"] == 3
    assert len(scene.shapes) >= 3
    off, info_off = predict_image(res.colour, method="cnn", hue_count=False)
    assert info_off["hue_clusters"] == 0
    assert len(off.shapes) >= 1
