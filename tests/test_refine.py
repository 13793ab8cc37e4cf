"""Refinement's fit: the soft renderer's silhouette is the image's, its loss does not pull the
ground truth away, a right-type shape started off target reaches the image, cancel works."""
import numpy as np
import pytest
import torch

from sdfcore import primitives as prims


def _scene(name, position, rotation=(0.0, 0.0, 0.0), slots=None):
    from sdfcore.learn.decode import dataset_look
    from sdfcore.scene import Scene, Shape
    shape = Shape.of(prims.BY_NAME[name].index, slots=slots or {}, position=position,
                     rotation=rotation, rgb=(0.2, 0.5, 0.9))
    return dataset_look(Scene(shapes=[shape]))


def _image(scene):
    """(crop, crop mask, window) of the scene's 128x128 render, framed like an input image."""
    from sdfcore.learn.data import frame_batch, render_scenes
    colour, mask = render_scenes([scene], 128)
    crops, cmasks, wins, _ = frame_batch(colour, mask)
    return crops[0].astype(np.float32) / 255, cmasks[0].astype(np.float32) / 255, wins[0]


def _target(scene, res=None):
    from sdfcore.learn.refine import RES, Target
    crop, cmask, win = _image(scene)
    return Target(crop, cmask, win, (128, 128), scene.camera, scene.light.direction, res=res or RES)


def _iou(target, scene):
    from sdfcore.learn.refine import _tensors
    with torch.no_grad():
        pred = target._render(_tensors(scene)).silhouette()
    return float((pred & target.inside).sum() / (pred | target.inside).sum())


def _with(scene, shape):
    from sdfcore.scene import Scene
    return Scene(shapes=[shape], camera=scene.camera, light=scene.light, settings=scene.settings)


CASES = [("sphere", (0.3, 0.2, 0.0), (0.0, 0.0, 0.0), {"a": 1.5}),
         ("box", (0.0, 0.3, 0.2), (20.0, 30.0, 10.0), {"a": 1.2, "b": 0.8, "c": 1.0}),
         ("torus", (0.2, 0.0, 0.0), (60.0, 10.0, 0.0), None)]


@pytest.mark.parametrize("name,position,rotation,slots", CASES, ids=[c[0] for c in CASES])
def test_hard_silhouette_is_the_images(gl_ctx, name, position, rotation, slots):
    # the ground truth traced by the soft renderer covers the rendered mask's pixels (up to
    # the resampled mask's edge pixels: a torus tube is ~6 pixels wide at 40)
    gt = _scene(name, position, rotation, slots)
    assert _iou(_target(gt, 40), gt) > 0.93
    assert _iou(_target(gt, 64), gt) > 0.96


@pytest.mark.parametrize("name,position,rotation,slots", [CASES[0], CASES[2]], ids=["sphere", "torus"])
def test_silhouette_loss_prefers_the_true_size(gl_ctx, name, position, rotation, slots):
    """The loss of the image's own shape is lower than of the shape 6% smaller or larger (the
    old soft edge, sigmoid((2 tau - d) / tau), preferred the sphere 5% smaller)."""
    from sdfcore.learn.refine import _tensors
    gt = _scene(name, position, rotation, slots)
    target = _target(gt)
    s = gt.shapes[0]
    loss = {f: target.loss(_tensors(_with(gt, s.copy(dims=tuple(v * f for v in s.dims)))))[0].item()
            for f in (0.94, 1.0, 1.06)}
    assert loss[1.0] < loss[0.94] and loss[1.0] < loss[1.06]


def test_fit_from_the_ground_truth_stays_on_it(gl_ctx, one_thread):
    """Thirty Adam steps from the ground truth (no best-so-far: the last parameters) keep the
    silhouette: the loss's optimum is the image's."""
    from sdfcore.learn import refine
    from sdfcore.learn.refine import _scene_of, _tensors
    gt = _scene("box", *CASES[1][1:])
    target = _target(gt)
    st = _tensors(gt)
    opt = torch.optim.Adam([{"params": [st.position, st.dims, st.rgb], "lr": 0.03},
                            {"params": [st.rotation], "lr": 1.8}])
    for _ in range(30):
        opt.zero_grad()
        target.loss(st)[0].backward()
        opt.step()
        refine._clamp_dims(st)
    assert _iou(target, _scene_of(st, gt)) > 0.9


def test_right_type_started_off_target_reaches_the_image(gl_ctx, one_thread):
    """A box 25% too large, shifted by about a third of its size and turned 15 degrees fits the
    image's silhouette to IoU > 0.9 within 40 optimiser steps (a step budget: the same fit on
    any machine and load; measured 0.958, 20 steps reach 0.93), and never scores worse."""
    from sdfcore.learn.refine import refine_scene, _tensors
    gt = _scene("box", *CASES[1][1:])
    s = gt.shapes[0]
    start = _with(gt, s.copy(position=tuple(np.add(s.position, (0.4, -0.3, 0.1))),
                             rotation=tuple(np.add(s.rotation, (15.0, -10.0, 5.0))),
                             dims=tuple(v * 1.25 for v in s.dims)))
    crop, cmask, win = _image(gt)
    target = _target(gt)
    assert _iou(target, start) < 0.7
    out, rep = refine_scene(start, crop, cmask, win, (128, 128), 0.0, steps=40)
    assert rep["steps"] == 40
    assert _iou(target, out) > 0.9
    assert target.score(_tensors(out)) <= rep["start_score"] + 1e-6


def test_a_step_budget_runs_exactly_that_many_steps_whatever_the_time(gl_ctx, one_thread):
    """`optimise(..., steps=n)` takes n Adam steps with no time at all (seconds=0) or with
    plenty (seconds=1e6), scoring the start and each step's result; without `steps` the
    seconds count (none: the start only)."""
    from sdfcore.learn.refine import _tensors, optimise
    gt = _scene("sphere", *CASES[0][1:])
    s = gt.shapes[0]
    start = _with(gt, s.copy(position=tuple(np.add(s.position, (0.3, 0.0, 0.0)))))
    target = _target(gt)
    calls = []
    loss = target.loss
    target.loss = lambda st: calls.append(1) or loss(st)
    for seconds in (0.0, 1e6):
        calls.clear()
        target.steps_taken = 0
        _, score = optimise(start, target, seconds, steps=5)
        assert target.steps_taken == 5 and len(calls) == 6, seconds
    assert score < target.score(_tensors(start)) - 0.05       # and the steps fitted
    calls.clear()
    target.steps_taken = 0
    optimise(start, target, 0.0)
    assert target.steps_taken == 0 and len(calls) == 1


def test_cancel_stops_the_fit(gl_ctx):
    from sdfcore.jobs import CancelToken, Cancelled
    from sdfcore.learn.refine import refine_scene
    gt = _scene("sphere", *CASES[0][1:])
    crop, cmask, win = _image(gt)
    token = CancelToken()
    calls = []

    def progress(f, message):
        calls.append(message)
        token.cancel()          # cancelled from the first report on

    with pytest.raises(Cancelled):
        refine_scene(gt, crop, cmask, win, (128, 128), 30.0, progress=progress, cancel=token)
    assert calls == ["fitting"]
