"""The single-view ambiguity: scaling about the camera keeps the image, and the prior's
depth guess (the bench's single-view ceiling) only depends on what the image shows."""
import numpy as np
import pytest

from sdfcore.learn import ambiguity as D
from sdfcore.learn.ambiguity import centroid_distance
from sdfcore.scene import Scene, Shape


def _scene():
    from sdfcore.learn.decode import dataset_look
    shapes = [Shape.of(13, slots={"a": 1.6}, position=(0.3, -0.2, 0.4), rotation=(20, 35, 10),
                       rgb=(0.9, 0.3, 0.2)),
              Shape.of(2, slots={"a": 2.4}, position=(-0.6, 0.5, -0.3), rgb=(0.2, 0.5, 0.9)),
              Shape.of(0, slots={"a": 1.2, "b": 2.0}, position=(0.1, 0.9, 0.2),
                       rotation=(60, 0, 15), rgb=(0.3, 0.9, 0.4))]
    return dataset_look(Scene(shapes=shapes))


def test_scaling_about_the_camera_keeps_the_image(renderer):
    sc = _scene()
    big = D.scale_about_camera(sc, 1.12)
    a, b = renderer.render(sc, 96, 96), renderer.render(big, 96, 96)
    assert a.mask.sum() > 1000
    # the same silhouette up to a few edge pixels, the same colours
    assert (a.mask != b.mask).sum() <= 6
    both = a.mask & b.mask
    diff = np.abs(a.colour[both].astype(int) - b.colour[both].astype(int))
    assert np.percentile(diff, 99) <= 3
    # ... while the scene is 12% farther and larger
    assert centroid_distance(big) / centroid_distance(sc) == pytest.approx(1.12, rel=1e-6)
    assert big.shapes[0].dims[0] == pytest.approx(1.6 * 1.12)
    assert big.shapes[2].dims[1] == pytest.approx(2.0 * 1.12)


def test_the_guess_depends_only_on_the_image():
    """Scenes that render the same image get the same placement: scaling the input by k
    divides the prior's factor by k (up to the grid's step)."""
    sc = _scene()
    s0 = D.prior_scale(sc)
    for k in (0.93, 1.05, 1.1):
        sk = D.prior_scale(D.scale_about_camera(sc, k))
        assert k * sk == pytest.approx(s0, abs=2e-3)
    assert 0.8 < s0 < 1.2


def test_generated_scenes_land_near_their_true_distance():
    """The ground truth's own image-fixed parameters, moved by the prior: the median depth
    error is what the model card reports as the best a single view allows (2.3% on 80)."""
    from sdfcore.dataset import DatasetOptions
    from sdfcore.learn import data
    scenes = data.sample(DatasetOptions(seed=7001, max_shapes=1), 120, 0)
    err = []
    for sc in scenes:
        if not D.scalable(sc):
            continue
        err.append(abs(D.prior_scale(sc) - 1))
    assert len(err) > 100
    assert 0.01 < np.median(err) < 0.035
    assert np.percentile(err, 90) < 0.09


def test_a_guess_far_off_is_pulled_back():
    """A generated scene drawn 25% too far (its lengths 25% too long: outside every range the
    generator uses for most shapes) is brought back most of the way."""
    from sdfcore.dataset import DatasetOptions
    from sdfcore.learn import data
    scenes = [s for s in data.sample(DatasetOptions(seed=7003, max_shapes=3), 40, 0) if D.scalable(s)]
    back = [D.prior_scale(D.scale_about_camera(s, 1.25)) * 1.25 for s in scenes]
    assert np.median(np.abs(np.asarray(back) - 1)) < 0.05


def test_shapes_of_built_in_size_and_empty_scenes_stay():
    from sdfcore.learn.decode import dataset_look
    assert D.prior_scale(Scene()) == 1.0
    pyramid = dataset_look(Scene(shapes=[Shape.of(26, slots={"a": 5.0}, position=(0, 0, 0))]))
    assert D.prior_scale(pyramid) == 1.0
    from sdfcore import primitives as prims
    cone = {s.label: s.length for s in prims.get(6).slots}
    assert cone == {"slope (radius part)": False, "slope (height part)": False, "height": True}
    # whole words: a triangle's size is a length, a half-angle is not
    assert prims.get(10).slots[0].length and not prims.get(4).slots[2].length


def test_a_triangular_prism_scales_with_its_scene(renderer):
    from sdfcore.learn.decode import dataset_look
    sc = dataset_look(Scene(shapes=[Shape.of(10, slots={"a": 3.0, "b": 1.5}, rotation=(30, 40, 0),
                                             rgb=(0.9, 0.6, 0.1))]))
    big = D.scale_about_camera(sc, 1.1)
    assert big.shapes[0].dims[0] == pytest.approx(3.3)
    a, b = renderer.render(sc, 96, 96), renderer.render(big, 96, 96)
    assert a.mask.sum() > 500 and (a.mask != b.mask).sum() <= 6


def test_true_depth_iou_takes_only_the_depth_out():
    from sdfcore.learn.metrics import volume_metrics
    sc = _scene()
    far = D.scale_about_camera(sc, 1.1)
    assert volume_metrics(far, sc)["vol_iou"] < 0.75
    assert D.true_depth_iou(far, sc) > 0.97
    # a wrong shape stays wrong at the right depth
    wrong = D.scale_about_camera(sc, 1.1)
    wrong.shapes[1] = wrong.shapes[1].copy(dims=(1.2,) + tuple(wrong.shapes[1].dims[1:]))
    assert D.true_depth_iou(wrong, sc) < 0.85
    from sdfcore.scene import Scene as _S
    assert D.true_depth_iou(_S(), sc) == 0.0


def test_a_prediction_moves_into_the_input_cameras_frame(renderer):
    """Seen from another camera, the moved scene gives the same image and the same shape."""
    from sdfcore.learn.metrics import in_camera_frame, volume_metrics
    from sdfcore.scene import Camera
    sc = _scene()
    other = Camera(position=(-8.0, 3.0, 9.0))
    moved = in_camera_frame(sc, other)
    a, b = renderer.render(sc, 96, 96), renderer.render(moved, 96, 96)
    assert (a.mask != b.mask).sum() <= 6
    both = a.mask & b.mask
    assert np.percentile(np.abs(a.colour[both].astype(int) - b.colour[both].astype(int)), 99) <= 3
    assert moved.camera == other
    # rigid: distances from the camera kept, and the moved scene still is the same solid
    assert centroid_distance(moved) == pytest.approx(centroid_distance(sc), rel=1e-6)
    back = in_camera_frame(moved, sc.camera)
    assert volume_metrics(back, sc)["vol_iou"] > 0.97
    assert volume_metrics(moved, sc)["vol_iou"] < 0.8      # in the world it has turned
