"""The torch evaluator: same fold as the GLSL, differentiable, float32 and float64."""
import math

import numpy as np
import pytest
import torch

from sdfcore.evaluate import SceneTensors, euler_matrix as euler_t, evaluate, evaluate_tensors
from sdfcore.scene import Op, Scene, Shape, euler_matrix


def test_euler_matrices_agree_with_the_scene_model():
    rng = np.random.default_rng(0)
    for _ in range(20):
        deg = rng.uniform(-180, 180, 3)
        np.testing.assert_allclose(euler_t(torch.tensor(deg[None]))[0].numpy(), euler_matrix(deg), atol=1e-12)


def test_unity_order_z_then_x_then_y():
    # rotate x by 90 about z -> y; then 90 about x: y -> z; then 90 about y: z -> x
    np.testing.assert_allclose(euler_matrix((90, 90, 90)) @ [1, 0, 0], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(euler_matrix((0, 0, 90)) @ [1, 0, 0], [0, 1, 0], atol=1e-12)


def test_sphere_distance_is_exact_in_both_precisions():
    scene = Scene([Shape.of(2, slots={"a": 1.5}, position=(1, 2, 3))])
    pts = np.random.default_rng(1).normal(size=(1000, 3)) * 3
    truth = np.linalg.norm(pts - (1, 2, 3), axis=1) - 1.5
    for dtype, tol in ((torch.float64, 1e-12), (torch.float32, 1e-5)):
        d, _ = evaluate(scene, pts, dtype=dtype)
        np.testing.assert_allclose(d, truth, atol=tol)


def test_matches_the_glsl_fold(renderer):
    scene = Scene([Shape.of(13, rotation=(10, 20, 30), rgb=(0.1, 0.2, 0.9)),
                   Shape.of(2, position=(1, 1, 0), op=Op.SUBTRACT, blend=0.4, rgb=(0.9, 0.1, 0.1)),
                   Shape.of(0, position=(0, -1, 0), op=Op.UNION, blend=0.93),
                   Shape.of(1, op=Op.INTERSECT, blend=0.2, position=(0, 0.5, 0))])
    pts = np.random.default_rng(2).uniform(-4, 4, (20000, 3))
    d_gl, c_gl = renderer.evaluate(scene, pts)
    d_t, c_t = evaluate(scene, pts)
    assert np.abs(d_gl - d_t).max() < 1e-4 * 8
    assert np.abs(c_gl - c_t).max() < 1e-4


def test_gradients_reach_every_continuous_parameter():
    scene = Scene([Shape.of(13, rotation=(10, 20, 30), rgb=(0.1, 0.2, 0.9)),
                   Shape.of(2, position=(0.8, 0.8, 0), blend=0.5, rgb=(0.9, 0.1, 0.1))])
    st = SceneTensors.from_scene(scene, dtype=torch.float64, requires_grad=True)
    pts = torch.tensor(np.random.default_rng(3).uniform(-3, 3, (4000, 3)))
    d, c = evaluate_tensors(st, pts)
    (d.abs().mean() + c.mean()).backward()
    for name in ("position", "rotation", "dims", "rgb", "blend"):
        g = getattr(st, name).grad
        assert g is not None and torch.isfinite(g).all(), name
        assert g.abs().sum() > 0, name
    # the slots the box and sphere read got gradient, the unused ones none
    assert st.dims.grad[:, 0].abs().min() > 0 and st.dims.grad[:, 1:].abs().max() == 0


def test_gradient_matches_finite_differences():
    scene = Scene([Shape.of(0, slots={"a": 1.2, "b": 0.9}, rotation=(15, 25, 35), position=(0.2, 0, 0)),
                   Shape.of(2, position=(0.5, 0.9, 0), blend=0.4)])
    pts = torch.tensor(np.random.default_rng(4).uniform(-2, 2, (500, 3)))

    def loss(rot):
        st = SceneTensors.from_scene(scene, dtype=torch.float64)
        st.rotation = rot
        return evaluate_tensors(st, pts, with_colour=False)[0].sum()

    rot = SceneTensors.from_scene(scene, dtype=torch.float64).rotation.clone().requires_grad_(True)
    assert torch.autograd.gradcheck(loss, (rot,), eps=1e-6, atol=1e-4)


def test_round_trip_through_tensors_keeps_the_scene():
    scene = Scene([Shape.of(1, rgb=(0.2, 0.4, 0.6), position=(1, 2, 3), rotation=(4, 5, 6))])
    back = SceneTensors.from_scene(scene, dtype=torch.float64).to_shapes()[0]
    s = scene.shapes[0]
    assert back.index == s.index and back.dims == pytest.approx(s.dims)
    assert back.position == pytest.approx(s.position) and back.rotation == pytest.approx(s.rotation)
    assert back.rgb == pytest.approx(s.rgb)


def test_empty_scene_is_far_everywhere():
    d, c = evaluate(Scene([]), np.zeros((5, 3)))
    assert (d >= 999).all() and np.allclose(c, 1)
    assert math.isfinite(d.sum())


def test_hard_operation_shortcut_gives_the_general_paths_values():
    # k = 0 not being optimised skips the smooth branch; values must be those of the full path
    import torch
    from sdfcore import ops_torch
    gen = torch.Generator().manual_seed(3)
    acc, d = torch.randn(4096, generator=gen), torch.randn(4096, generator=gen)
    for name in ("opUnion", "opIntersect", "opSubtract", "opSubtractReversed"):
        fn = getattr(ops_torch, name)
        general = fn(acc, d, torch.zeros((), requires_grad=True))
        for k in (0.0, torch.tensor(0.0)):
            fast = fn(acc, d, k)
            assert torch.equal(fast[0], general[0].detach()), name
            assert torch.equal(fast[1], general[1].detach()), name
        assert int((general[1] > 0.5).sum()) not in (0, 4096)     # both sides taken


def test_a_plain_zero_blend_skips_the_smooth_branch(monkeypatch):
    """The shortcut is taken exactly when the blend is a plain 0 (a Python number, or a one-value
    tensor <= 0 not being optimised), never for a blend > 0, a batch of blends or one that
    requires grad: the smooth branch's helper is not called in the first case, is in the others."""
    import torch
    from sdfcore import ops_torch
    calls = []
    real = ops_torch._safe_k
    monkeypatch.setattr(ops_torch, "_safe_k", lambda k: calls.append(1) or real(k))
    acc, d = torch.linspace(-1, 1, 64), torch.linspace(1, -1, 64)
    for name in ("opUnion", "opIntersect", "opSubtract", "opSubtractReversed"):
        fn = getattr(ops_torch, name)
        for k in (0.0, 0, torch.tensor(0.0), torch.tensor(-0.5)):
            calls.clear()
            fn(acc, d, k)
            assert not calls, (name, k)
        hard = fn(acc, d, 0.0)[0]
        for k in (torch.tensor(0.5), torch.zeros(64), torch.tensor(0.0, requires_grad=True)):
            calls.clear()
            out = fn(acc, d, k)[0]
            assert calls, (name, k)
            if float(k.detach().max()) > 0:
                assert not torch.equal(out, hard), (name, k)     # the blend blends


def test_exact_ties_keep_the_accumulated_colour(renderer):
    """Hard operations switch to the new shape only when it is strictly nearer (union), farther
    (intersect) or its inside is (subtract), as shaders/ops.glsl's strict comparisons do: at an
    exact tie the weight is 0. Two coincident spheres tie everywhere, in GLSL and in torch."""
    import torch
    from sdfcore import ops_torch
    x = torch.linspace(-2, 2, 33)
    cases = {"opUnion": (x, x), "opIntersect": (x, x), "opSubtract": (x, -x), "opSubtractReversed": (-x, x)}
    for name, (acc, d) in cases.items():
        for k in (0.0, torch.tensor(0.0, requires_grad=True)):
            assert not getattr(ops_torch, name)(acc, d, k)[1].any(), name
    pts = np.random.default_rng(4).uniform(-3, 3, (2000, 3))
    for op in (Op.UNION, Op.INTERSECT):
        scene = Scene([Shape.of(2, rgb=(0.9, 0.1, 0.1)), Shape.of(2, op=op, rgb=(0.1, 0.1, 0.9))])
        for colours in (evaluate(scene, pts)[1], renderer.evaluate(scene, pts)[1]):
            np.testing.assert_allclose(colours, np.tile([0.9, 0.1, 0.1], (len(pts), 1)), atol=1e-6)
