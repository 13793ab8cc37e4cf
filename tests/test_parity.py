"""GLSL (the real GL path) and torch agree on every primitive and every operation, and the torch
distances are what the table says they are: exact, a bound, or unsigned.

The table is iterated, so a primitive is tested the moment it is listed in sdfcore/primitives.py.
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest
import torch

from sdfcore import primitives as prims
from sdfcore import sdf_torch
from sdfcore.evaluate import evaluate
from sdfcore.scene import Op, Scene, Shape

N_POINTS = 10_000
RANDOM_SETS = 3
REL_TOL = 1e-4          # of the scene's extent
UNBOUNDED_HALF = 4.0    # half-size of the sampling box around an unbounded primitive

IDS = [f"{p.index}-{p.name}" for p in prims.PRIMITIVES]


@pytest.fixture(scope="module", autouse=True)
def _one_torch_thread():
    """Small batches on a shared 2-core machine run 10-40x faster on one thread than on two."""
    from sdfcore.mesh.field import torch_threads
    with torch_threads(1):
        yield


@pytest.fixture(scope="module")
def gl_eval(renderer, gl_ctx):
    """renderer.evaluate, then a live framebuffer bound again.

    Renderer.evaluate releases its framebuffer while it is still bound, so the next framebuffer
    creation re-binds a deleted name (GL_INVALID_OPERATION); binding one of ours afterwards
    keeps the session clean until render.py rebinds a live framebuffer itself.
    """
    keep = gl_ctx.simple_framebuffer((1, 1))
    keep.use()
    gl_ctx.error  # reading clears a flag a previous release may have left; later errors count

    def run(scene, pts):
        out = renderer.evaluate(scene, pts)
        keep.use()
        return out
    return run


def random_dims(p: prims.Primitive, rng: np.random.Generator, use_gen: bool) -> list[float]:
    """A valid random dimension set near the defaults (or in the generator's ranges)."""
    dims = p.defaults()
    for s in p.slots:
        if use_gen and s.gen is not None:
            v = rng.uniform(*s.gen)
        elif s.lo <= -prims.BIG / 2:           # a coordinate: shift it
            v = s.default + rng.uniform(-0.5, 0.5)
        else:                                  # a size or angle: scale it
            v = s.default * rng.uniform(0.7, 1.3)
        dims[s.index] = float(np.clip(v, s.lo, s.hi))
    return dims


def local_box(p: prims.Primitive, dims) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = (np.asarray(v, float) for v in p.bounds(dims))
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        return np.full(3, -UNBOUNDED_HALF), np.full(3, UNBOUNDED_HALF)
    return lo, hi


def sample_box(lo, hi, n, rng, margin=0.5):
    """Uniform points in the box grown by margin times its size (at least 0.5 units)."""
    size = np.maximum(hi - lo, 1.0)
    return rng.uniform(lo - margin * size, hi + margin * size, (n, 3))


def shape_cases(p: prims.Primitive):
    """(shape, local box) for the defaults at the origin and a few random placed sets."""
    rng = np.random.default_rng(1000 + p.index)
    cases = [Shape.of(p.index)]
    for k in range(RANDOM_SETS):
        dims = random_dims(p, rng, use_gen=(k == 0))
        cases.append(Shape(index=p.index, dims=tuple(dims),
                           position=tuple(rng.uniform(-1.5, 1.5, 3)),
                           rotation=tuple(rng.uniform(-180, 180, 3)), hsv=(rng.uniform(), 1.0, 1.0)))
    return cases


def special_points(dims) -> np.ndarray:
    """The origin and points on the axes and diagonals: where folds, abs and sqrt meet 0."""
    unit = np.array(list(itertools.product([-1.0, 0.0, 1.0], repeat=3)))
    scales = [0.0, 0.5, 1.0, 1.5, 2.0] + [abs(v) for v in dims if v]
    return np.concatenate([unit * s for s in scales])


def world_points(shape: Shape, rng) -> tuple[np.ndarray, float]:
    """Points in a box around the shape (world frame) and the scene extent they span."""
    lo, hi = local_box(shape.primitive, shape.dims)
    local = np.concatenate([sample_box(lo, hi, N_POINTS, rng), special_points(shape.dims)])
    world = local @ shape.rotation_matrix().T + np.asarray(shape.position)
    extent = float(np.max(local.max(0) - local.min(0)))
    return world, extent


@pytest.mark.parametrize("p", prims.PRIMITIVES, ids=IDS)
def test_primitive_glsl_matches_torch(gl_eval, p):
    rng = np.random.default_rng(p.index)
    for shape in shape_cases(p):
        pts, extent = world_points(shape, rng)
        scene = Scene(shapes=[shape])
        d_gl, c_gl = gl_eval(scene, pts)
        d_t, c_t = evaluate(scene, pts)
        assert np.all(np.isfinite(d_gl)) and np.all(np.isfinite(d_t)), (p.name, shape.dims)
        err = np.abs(d_gl - d_t)
        worst = int(np.argmax(err))
        assert err[worst] <= REL_TOL * extent, (
            f"{p.name} dims={shape.dims} at {pts[worst]}: GLSL {d_gl[worst]} torch {d_t[worst]}")
        np.testing.assert_allclose(c_gl, c_t, atol=1e-5)


# --- the torch distances are what the table says --------------------------------------------

def _torch_fn(p: prims.Primitive, dims):
    fn = getattr(sdf_torch, p.fn)
    args = [torch.tensor(dims[s.index], dtype=torch.float64) for s in p.slots]
    return lambda q: fn(q, *args)


def _value_and_grad(f, pts):
    q = torch.tensor(pts, dtype=torch.float64, requires_grad=True)
    d = f(q)
    (g,) = torch.autograd.grad(d.sum(), q)
    return d.detach().numpy(), g.numpy()


def surface_points(f, lo, hi, rng, n=2000, steps=30):
    """Points on the surface: random points walked down the gradient (Newton on d = 0)."""
    x = sample_box(lo, hi, n, rng, margin=0.25)
    for _ in range(steps):
        d, g = _value_and_grad(f, x)
        g2 = np.maximum((g * g).sum(-1, keepdims=True), 1e-12)
        x = x - d[:, None] * g / g2
    d, _ = _value_and_grad(f, x)
    return x[np.abs(d) < 1e-6 * max(1.0, float(np.max(hi - lo)))]


@pytest.mark.parametrize("p", prims.PRIMITIVES, ids=IDS)
@pytest.mark.parametrize("which", ["defaults", "random"])
def test_primitive_distance_kind_and_bounds(p, which):
    rng = np.random.default_rng(50 + p.index)
    dims = list(p.defaults() if which == "defaults" else shape_cases(p)[2].dims)
    f = _torch_fn(p, dims)
    lo, hi = local_box(p, dims)
    extent = float(np.max(hi - lo))
    tol = 1e-3 * extent

    surf = surface_points(f, lo, hi, rng)
    assert len(surf) > 200, f"{p.name}: only {len(surf)} surface points found"

    q = sample_box(lo, hi, 2000, rng)
    d, g = _value_and_grad(f, q)
    assert np.all(np.isfinite(d)) and np.all(np.isfinite(g)), f"{p.name}: non-finite value or gradient"
    outside = d > tol
    assert outside.sum() > 500
    gn = np.linalg.norm(g, axis=-1)
    if p.kind == "unsigned":
        assert d.min() >= 0.0
    # a true distance is never more than the distance to any surface point found (brute force)
    few = rng.choice(np.flatnonzero(outside), 200, replace=False)
    brute = np.min(np.linalg.norm(q[few, None, :] - surf[None, :, :], axis=-1), axis=1)
    assert np.all(d[few] <= brute + tol), f"{p.name}: the distance overshoots the surface"
    # one step of d along the descent direction never crosses the surface
    step = q[outside] - (d[outside] / np.maximum(gn[outside], 1e-12))[:, None] * g[outside]
    d_step, _ = _value_and_grad(f, step)
    assert d_step.min() >= -tol, f"{p.name}: a step of length d crosses the surface"
    if p.kind in ("exact", "unsigned"):
        # |grad| = 1 almost everywhere, and one step of d lands on the surface
        assert np.mean(np.abs(gn[outside] - 1.0) < 1e-3) > 0.98, f"{p.name}: |grad d| != 1"
        assert np.mean(np.abs(d_step) < tol) > 0.98, f"{p.name}: a step of d misses the surface"

    if p.bounded:
        slack = 1e-3 * max(1.0, extent)
        assert np.all(surf >= lo - slack) and np.all(surf <= hi + slack), (
            f"{p.name}: surface outside bounds {lo}..{hi}: {surf.min(0)}..{surf.max(0)}")
        grid = np.stack(np.meshgrid(*[np.linspace(a - 0.3 * extent, b + 0.3 * extent, 36)
                                      for a, b in zip(lo, hi)], indexing="ij"), -1).reshape(-1, 3)
        dg, _ = _value_and_grad(f, grid)
        near = grid[np.abs(dg) < 0.5 * extent / 36]
        assert np.all(near >= lo - extent / 36) and np.all(near <= hi + extent / 36), (
            f"{p.name}: grid points near the surface outside bounds")


def test_torch_float32_matches_float64():
    rng = np.random.default_rng(7)
    for p in prims.PRIMITIVES:
        dims = p.defaults()
        lo, hi = local_box(p, dims)
        pts = sample_box(lo, hi, 500, rng)
        fn = getattr(sdf_torch, p.fn)
        out = {}
        for dt in (torch.float32, torch.float64):
            args = [torch.tensor(dims[s.index], dtype=dt) for s in p.slots]
            d = fn(torch.tensor(pts, dtype=dt), *args)
            assert d.dtype == dt, p.name
            out[dt] = d.double().numpy()
        assert np.max(np.abs(out[torch.float32] - out[torch.float64])) < 1e-4 * max(1, np.max(hi - lo)), p.name


# --- operations ------------------------------------------------------------------------------

OPS = [Op.UNION, Op.INTERSECT, Op.SUBTRACT, Op.SUBTRACT_REVERSED]


@pytest.mark.parametrize("blend", [0.0, 0.36, 0.93])
@pytest.mark.parametrize("op", OPS, ids=[o.name.lower() for o in OPS])
def test_operation_glsl_matches_torch(gl_eval, op, blend):
    rng = np.random.default_rng(int(op) * 10 + int(blend * 100))
    first = Shape.of(2, slots={"a": 1.6}, rgb=(0.9, 0.2, 0.1))
    second = Shape.of(31, position=(0.8, 0.5, -0.3), rotation=(20.0, 35.0, -10.0),
                      op=op, blend=blend, rgb=(0.1, 0.3, 0.9))
    scene = Scene(shapes=[first, second])
    pts = rng.uniform(-4, 4, (N_POINTS, 3))
    d_gl, c_gl = gl_eval(scene, pts)
    d_t, c_t = evaluate(scene, pts)
    assert np.max(np.abs(d_gl - d_t)) <= REL_TOL * 8.0
    # a hard operation switches colour where the two distances tie: float32 may pick the other side
    d1, _ = evaluate(Scene(shapes=[first]), pts)
    d2, _ = evaluate(Scene(shapes=[second.copy(op=Op.UNION, blend=0.0)]), pts)
    tie = np.minimum.reduce([np.abs(d1 - d2), np.abs(d1 + d2)]) < 1e-4
    ok = ~tie if blend == 0.0 else np.ones(len(pts), bool)
    assert np.max(np.abs(c_gl[ok] - c_t[ok])) < 1e-4
    assert tie.mean() < 0.01
    # the operation does something: colours of both shapes occur
    assert np.any(c_t[:, 2] > 0.8) or op in (Op.INTERSECT,)


def test_mixed_chain_glsl_matches_torch(gl_eval):
    """Several shapes and operations folded in order, smooth and hard, rotated."""
    rng = np.random.default_rng(3)
    shapes = [Shape.of(0, rgb=(0.8, 0.8, 0.2)),
              Shape.of(3, op=Op.UNION, blend=0.59, position=(0, 1.5, 0), rgb=(0.2, 0.8, 0.3)),
              Shape.of(13, op=Op.SUBTRACT, blend=0.36, position=(1, 0, -1), rotation=(30, 10, 0),
                       rgb=(0.9, 0.1, 0.5)),
              Shape.of(2, op=Op.INTERSECT, blend=0.93, slots={"a": 3.0}, rgb=(0.1, 0.1, 0.9)),
              Shape.of(29, op=Op.UNION, position=(0, -2, 0), rgb=(0.5, 0.5, 0.5))]
    scene = Scene(shapes=shapes)
    pts = rng.uniform(-4, 4, (N_POINTS, 3))
    d_gl, c_gl = gl_eval(scene, pts)
    d_t, c_t = evaluate(scene, pts)
    assert np.max(np.abs(d_gl - d_t)) <= REL_TOL * 8.0
    assert np.mean(np.max(np.abs(c_gl - c_t), axis=1) < 1e-4) > 0.99


# --- gradients: every parameter the refinement moves reaches the distance, correctly -------

FD_EPS = 1e-6        # central differences in float64: truncation and rounding both ~1e-10
FD_TOL = 1e-6        # |autograd - difference| <= FD_TOL * (1 + |autograd|)


def _slot_args(p: prims.Primitive, dims, n: int, key: str):
    """Each slot as an (n,) float64 tensor (one copy per point, so the gradient is per point)."""
    args = [torch.full((n,), float(dims[s.index]), dtype=torch.float64) for s in p.slots]
    k = [s.key for s in p.slots].index(key)
    return args, k


@pytest.mark.parametrize("p", prims.PRIMITIVES, ids=IDS)
def test_every_slot_has_a_gradient_that_matches_finite_differences(p):
    """Per point: d(distance)/d(slot) by autograd equals the central difference, and it is not
    zero everywhere (the probe set reaches what the slot moves). A slot whose gradient were
    detached, or dropped by a clamp the value does not have, fails here. Slots the formula floors
    to a whole number (Slot.whole: iteration counts) have no gradient by design and are skipped."""
    dims = list(shape_cases(p)[1].dims)
    lo, hi = local_box(p, dims)
    pts = torch.tensor(sample_box(lo, hi, 2000, np.random.default_rng(300 + p.index), margin=0.25))
    fn = getattr(sdf_torch, p.fn)
    for s in p.slots:
        if s.whole:
            continue
        args, k = _slot_args(p, dims, len(pts), s.key)
        args[k].requires_grad_(True)
        out = fn(pts, *args).sum()
        # a slot the graph lost entirely (detached everywhere) has gradient 0
        g = torch.autograd.grad(out, args[k])[0] if out.requires_grad else torch.zeros_like(args[k])
        eps = FD_EPS * max(1.0, abs(dims[s.index]))
        with torch.no_grad():
            up = [a.detach().clone() for a in args]
            down = [a.detach().clone() for a in args]
            up[k] += eps
            down[k] -= eps
            fd = (fn(pts, *up) - fn(pts, *down)) / (2 * eps)
        agree = (torch.abs(fd - g) <= FD_TOL * (1 + torch.abs(g))).double().mean().item()
        reached = (torch.abs(g) > 1e-6).double().mean().item()
        assert agree >= 0.995, f"{p.name} slot {s.key} ({s.label}): autograd != difference at {1 - agree:.1%}"
        assert reached >= 0.01, f"{p.name} slot {s.key} ({s.label}): gradient 0 at {1 - reached:.1%} of points"


def _rotation_invariant(p: prims.Primitive, dims, pts: np.ndarray) -> bool:
    """The primitive's distance is unchanged under a generic rotation about its origin."""
    r = Shape(index=p.index, rotation=(37.0, -71.0, 113.0)).rotation_matrix()
    f = _torch_fn(p, dims)
    with torch.no_grad():
        a, b = f(torch.tensor(pts)), f(torch.tensor(pts @ r.T))
    return bool(torch.allclose(a, b, atol=1e-9))


@pytest.mark.parametrize("p", prims.PRIMITIVES, ids=IDS)
def test_gradients_reach_every_parameter_and_are_finite(p):
    """The image-to-model refinement differentiates distances and colours by every parameter of
    SceneTensors. Through evaluate_tensors, with the shape smoothly blended into a sphere placed
    at its box's corner: every used dimension slot (bar whole-number ones), every position and
    rotation component, the blend and the colour get a finite gradient equal to the central
    difference of the summed distance (colour: summed colour); each used slot, the position,
    the blend and the colour a non-zero one, the rotation too unless the primitive is
    rotation-invariant (the sphere)."""
    from sdfcore.evaluate import SceneTensors, evaluate_tensors
    shape = shape_cases(p)[1].copy(blend=0.3)
    lo, hi = local_box(p, shape.dims)
    rot = shape.rotation_matrix()
    corner = hi @ rot.T + shape.position
    scene = Scene(shapes=[Shape.of(2, slots={"a": 0.5}, position=tuple(corner)), shape])
    local = sample_box(lo, hi, 500, np.random.default_rng(p.index))
    pts = torch.tensor(local @ rot.T + shape.position)
    special = torch.tensor(special_points(shape.dims) @ rot.T + shape.position)

    st = SceneTensors.from_scene(scene, dtype=torch.float64, requires_grad=True)
    d, rgb = evaluate_tensors(st, torch.cat([pts, special]))
    (d.sum() + rgb.sum()).backward()
    for t in st.parameters():
        assert t.grad is not None and torch.all(torch.isfinite(t.grad)), p.name

    def summed(which: str, field: str, index, delta: float) -> float:
        """Summed distance (or colour) over the random points with one parameter moved."""
        moved = SceneTensors.from_scene(scene, dtype=torch.float64)
        with torch.no_grad():
            getattr(moved, field)[index] += delta
            dd, cc = evaluate_tensors(moved, pts)
        return float(cc.sum() if which == "colour" else dd.sum())

    def grad_of(which: str, field: str, index) -> float:
        st = SceneTensors.from_scene(scene, dtype=torch.float64, requires_grad=True)
        dd, cc = evaluate_tensors(st, pts)
        (cc.sum() if which == "colour" else dd.sum()).backward()
        return float(getattr(st, field).grad[index])

    def check(which, field, index, eps, what):
        ad = grad_of(which, field, index)
        fd = (summed(which, field, index, eps) - summed(which, field, index, -eps)) / (2 * eps)
        assert abs(ad - fd) <= 1e-5 * (1 + abs(ad)), f"{p.name} {what}: autograd {ad} difference {fd}"
        return ad

    for s in p.slots:
        if not s.whole:
            g = check("distance", "dims", (1, s.index), FD_EPS * max(1.0, abs(shape.dims[s.index])),
                      f"slot {s.key} ({s.label})")
            assert g != 0.0, f"{p.name}: no gradient reaches slot {s.key} ({s.label})"
    g_pos = [check("distance", "position", (1, j), FD_EPS, f"position {j}") for j in range(3)]
    assert any(g_pos), f"{p.name}: no gradient reaches the position"
    g_rot = [check("distance", "rotation", (1, j), 1e-5, f"rotation {j}") for j in range(3)]
    assert any(g_rot) or _rotation_invariant(p, shape.dims, local), f"{p.name}: no gradient reaches the rotation"
    assert check("distance", "blend", 1, FD_EPS, "blend") != 0.0, f"{p.name}: no gradient reaches the blend"
    g_rgb = [check("colour", "rgb", (1, j), FD_EPS, f"colour {j}") for j in range(3)]
    assert all(g_rgb), f"{p.name}: no gradient reaches the colour"
