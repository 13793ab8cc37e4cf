"""The scene as a distance field for meshing: every number comes from ``sdfcore.evaluate``.

Two speed-ups, neither a second copy of any distance function:

* points are evaluated in cache-sized chunks (float32 by default), and
* per-box culling: for points inside an axis-aligned box, shapes whose world bounding box is
  far from it are left out of the fold, and the reduced ``SceneTensors`` is evaluated instead.

Why culling is exact where it matters. Write ``c(x) = clip(x, -T, T)``. Hard min and max are
monotone, so they commute with ``c``. A union or subtract shape whose distance is > T over the
whole box changes the accumulator only where it is already beyond +-T, so ``c`` of the result is
unchanged; an intersect (or legacy reversed subtract) with such a shape makes everything > T,
which is what restarting from the empty accumulator gives. Hence every value with |d| < T is
bit-for-bit the full fold's value and every other value keeps its sign and stays beyond T. Smooth
operations shift values by at most k/4 per union and blend only within k, so the cull distance
gets ``2 max k + sum(k) / 4`` added. T is chosen by the caller (the band test's radius plus two
voxels), so the narrow band and marching cubes see exact distances near the surface.
A primitive's distance is never below the distance to its bounding box for exact primitives;
for bound primitives it may be smaller, but it is still positive outside the box, so signs hold.

Shapes with exact distances are also tested at the box's centre, alone: farther than T + the
box's half-diagonal outside is "far" as above; as far inside (hard shapes only), an intersect
with it changes nothing (max(c(acc), -T) = c(acc)) and is left out, a subtract of it makes
everything > T (start again empty), and a union with it makes the accumulator < -T everywhere
("full"), after which a union changes nothing and an intersect with shape j leaves c(d_j), i.e.
shape j alone as a union. Folds that would need the complement of a shape are not reduced.
(The README scene: boxes inside the sphere drop it; 3.3 -> 3.0 shapes per sample.)
"""
from __future__ import annotations

import os
from contextlib import contextmanager

import numpy as np
from numba import njit

from ..scene import BLEND_SCALE, EMPTY, Op, Scene, SceneError

CHUNK = 1 << 16        # points per evaluator call: small enough for the CPU caches


def _chunks(st, a: int, b: int) -> list:
    """Evaluator tasks (st, start, end) covering rows a:b, at most CHUNK rows each."""
    return [(st, start, min(start + CHUNK, b)) for start in range(a, b, CHUNK)]


@contextmanager
def torch_threads(n: int | None):
    """Run torch with n intra-op threads, restoring the caller's setting afterwards.

    The mesher's chunks are small, and on a loaded 2-core machine torch's second thread spends
    its time waiting for a core: one thread measured 20-60 ns a point, two 300-2600 ns.
    """
    import torch
    old = torch.get_num_threads()
    if n:
        torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(old)


class SceneField:
    """Distances, colours and gradients of one scene, with per-box shape culling."""

    def __init__(self, scene: Scene, dtype: str = "float32", workers: int | None = None):
        import torch
        from ..evaluate import SceneTensors
        self.torch = torch
        self.scene = scene
        self.shapes = scene.visible_shapes()
        if not self.shapes:
            raise SceneError("the scene is empty: it has no visible shapes to mesh")
        self.dtype = getattr(torch, dtype)
        self.st = SceneTensors.from_scene(scene, dtype=self.dtype)
        self.st64 = SceneTensors.from_scene(scene, dtype=torch.float64)
        boxes = [s.world_bounds() for s in self.shapes]
        self.lo = np.array([b[0] for b in boxes], float)
        self.hi = np.array([b[1] for b in boxes], float)
        self.ops = [Op(int(s.op)) for s in self.shapes]
        k = np.array([s.blend * BLEND_SCALE for s in self.shapes], float)
        self.k = k
        self.slack = 2 * float(k.max(initial=0.0)) + float(k.sum()) / 4
        self.samples = 0                      # how many point evaluations this field has done
        self.shape_evals = 0                  # shapes evaluated, summed over culled evaluations
        self._subsets = {}
        self.full_fold = tuple((i, int(op)) for i, op in enumerate(self.ops))
        # shapes whose own distance is exact (culling by their value at a box's centre)
        self._exact = [i for i, s in enumerate(self.shapes) if s.primitive.kind == "exact"]
        self.workers = int(workers) if workers else min(2, os.cpu_count() or 1)
        self._executor = None

    # --- plain evaluation -------------------------------------------------------------------

    def distance(self, points: np.ndarray, precise: bool = False) -> np.ndarray:
        """Distances (N,) of the whole scene at world points (N, 3)."""
        return self._run(self.st64 if precise else self.st, points, precise)

    def _run(self, st, points: np.ndarray, precise: bool = False) -> np.ndarray:
        dtype = self.torch.float64 if precise else self.dtype
        pts = self.torch.as_tensor(np.ascontiguousarray(points), dtype=dtype).reshape(-1, 3)
        out = np.empty(len(pts), np.float64 if precise else np.float32)
        self.samples += len(pts)
        self._evaluate(pts, out, _chunks(st, 0, len(pts)))
        return out

    def distance_runs(self, points: np.ndarray, starts, folds) -> np.ndarray:
        """float32 distances at points (N, 3) sorted by fold: rows starts[g]:starts[g + 1]
        through folds[g] (see ``plan``). All folds' chunks go to the workers at once."""
        pts = self.torch.as_tensor(np.ascontiguousarray(points, np.float32)).reshape(-1, 3)
        out = np.empty(len(pts), np.float32)
        self.samples += len(pts)
        tasks = []
        for g, fold in enumerate(folds):
            a, b = int(starts[g]), int(starts[g + 1])
            if b <= a:
                continue
            self.shape_evals += len(fold) * (b - a)
            if not fold:
                out[a:b] = EMPTY
                continue
            st = self.subset(fold)
            tasks += _chunks(st, a, b)
        self._evaluate(pts, out, tasks)
        return out

    def _evaluate(self, pts, out: np.ndarray, tasks) -> None:
        """out[a:b] = distances of pts[a:b] through st, for each task (st, a, b)."""
        from ..evaluate import evaluate_tensors
        torch = self.torch

        def one(task):
            st, a, b = task
            with torch.no_grad():
                d, _ = evaluate_tensors(st, pts[a:b], with_colour=False)
            out[a:b] = d.numpy()

        self._map(one, tasks)

    def _map(self, one, tasks) -> None:
        """one(task) for each task, on the workers when there are several."""
        if self.workers > 1 and len(tasks) > 1:
            # torch drops the GIL inside each op, so chunks run on separate cores without the
            # intra-op thread pool (whose spinning stalls on a loaded machine, see torch_threads)
            list(self._pool().map(one, tasks))
        else:
            for task in tasks:
                one(task)

    def _pool(self):
        if self._executor is None:
            from concurrent.futures import ThreadPoolExecutor
            self._executor = ThreadPoolExecutor(self.workers, thread_name_prefix="sdf-eval")
        return self._executor

    def close(self) -> None:
        if self._executor is not None:
            self._executor.shutdown()
            self._executor = None

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    def attributes(self, points: np.ndarray, precise: bool = True, colour: bool = True):
        """(distance (N,), colour (N, 3) in [0, 1] or None, gradient (N, 3)) by autograd."""
        torch = self.torch
        st = self.st64 if precise else self.st
        dtype = torch.float64 if precise else self.dtype
        pts = torch.as_tensor(np.ascontiguousarray(points), dtype=dtype).reshape(-1, 3)
        n = len(pts)
        d, c, g = np.empty(n), np.empty((n, 3)) if colour else None, np.empty((n, 3))
        self._attributes(pts, d, c, g, _chunks(st, 0, n))
        return d, c, g

    def attributes_planned(self, points: np.ndarray, plan: "Plan", origin, block: float, blocks):
        """(colour (N, 3) in [0, 1], unit normal (N, 3)) at points near the surface, each
        through the fold of the grid block it lies in (``plan.group_of_box`` dense over the
        blocks, as ``Band.plan``), float32, both from one autograd pass.

        Exact for hard folds (see the module doc: a culled shape never wins at a point whose
        distance is below the reach, so neither its distance nor its colour matters there).
        """
        order, starts, sorted_points = _group_by_block_fold(
            np.ascontiguousarray(points, np.float64), np.asarray(origin, np.float64),
            float(block), np.asarray(blocks, np.int64), plan.group_of_box, len(plan.folds))
        pts = self.torch.as_tensor(sorted_points)
        n = len(pts)
        colour, normal = np.empty((n, 3), np.float32), np.empty((n, 3), np.float32)
        tasks = []
        for g, kept in enumerate(plan.folds):
            st = self.subset(kept or self.full_fold)    # empty: cannot be next to a surface
            tasks += _chunks(st, starts[g], starts[g + 1])
        self._attributes(pts, None, colour, normal, tasks, unit=True)
        return _ungroup(colour, order), _ungroup(normal, order)

    def _attributes(self, pts, d_out, c_out, g_out, tasks, unit: bool = False) -> None:
        """For each task (st, a, b): distance, colour (clipped to [0, 1]) and gradient (or unit
        normal) of pts[a:b] through st into the given arrays (None: not wanted)."""
        from ..evaluate import evaluate_tensors
        torch = self.torch
        self.samples += len(pts)

        def one(task):
            st, a, b = task
            p = pts[a:b].clone().requires_grad_(True)
            d, c = evaluate_tensors(st, p, with_colour=c_out is not None)
            (g,) = torch.autograd.grad(d.sum(), p)
            if unit:
                g = g / torch.linalg.vector_norm(g, dim=1, keepdim=True).clamp_min(1e-12)
            g_out[a:b] = g.numpy()
            if d_out is not None:
                d_out[a:b] = d.detach().numpy()
            if c_out is not None:
                c_out[a:b] = c.detach().clamp(0.0, 1.0).numpy()

        self._map(one, tasks)

    # --- culled evaluation ------------------------------------------------------------------

    def near_shapes(self, box_lo: np.ndarray, box_hi: np.ndarray, reach) -> np.ndarray:
        """(M, S) bool: shape s may be within `reach` (+ smooth slack) of box m."""
        gap = np.maximum(0.0, np.maximum(self.lo[None] - box_hi[:, None],
                                         box_lo[:, None] - self.hi[None]))
        gap = np.nan_to_num(gap, nan=0.0, posinf=np.inf)
        dist = np.sqrt((gap * gap).sum(-1))
        reach = np.broadcast_to(np.asarray(reach, float), (len(box_lo),))
        return dist <= (reach[:, None] + self.slack + self.k[None])

    def reduced_fold(self, state: np.ndarray):
        """The fold, as (shape, op) pairs, equal to the full one near the surface in a box where
        shape i is near (state 0), farther than the reach outside (1) or inside (-1); None when
        no such fold exists (then the box is evaluated in full). See the module doc.
        """
        kept: list[tuple[int, int]] = []
        full = False                      # the accumulator is below -reach everywhere
        for i, where in enumerate(state):
            op = self.ops[i]
            if where == 0:
                if not full:
                    kept.append((i, int(op)))
                elif op == Op.INTERSECT:  # max(full, d) = d: the shape alone, as a union
                    kept, full = [(i, int(Op.UNION))], False
                elif op == Op.SUBTRACT_REVERSED:
                    kept, full = [], False
                elif op == Op.SUBTRACT:
                    return None           # the complement of one shape: not a fold we can write
            elif where > 0:
                if op in (Op.INTERSECT, Op.SUBTRACT_REVERSED):
                    kept, full = [], False    # everything here is outside: start again empty
            else:
                if op == Op.UNION:
                    kept, full = [], True
                elif op == Op.SUBTRACT:
                    kept, full = [], False
                elif op == Op.SUBTRACT_REVERSED:
                    return None
        return None if full else tuple(kept)

    def subset(self, fold):
        """SceneTensors of a reduced fold ((shape, op) pairs), cached."""
        if fold == self.full_fold:
            return self.st
        if fold not in self._subsets:
            self._subsets[fold] = self._subset(fold)
        return self._subsets[fold]

    def _subset(self, fold):
        from ..evaluate import SceneTensors
        st = self.st
        kept = [i for i, _ in fold]
        idx = self.torch.as_tensor(kept, dtype=self.torch.long)
        return SceneTensors(index=[st.index[i] for i in kept], op=[op for _, op in fold],
                            position=st.position[idx], rotation=st.rotation[idx],
                            dims=st.dims[idx], rgb=st.rgb[idx], blend=st.blend[idx])

    def shape_sides(self, centres: np.ndarray, radius: np.ndarray) -> np.ndarray:
        """(M, S) int8: +1 / -1 where shape s alone is farther than radius[m] outside / inside
        from every point of the ball around centres[m], else 0. Only exact distances are used
        (a bound may change by more than the distance it moved), and only hard shapes count
        as inside (a smooth one blends beyond its own surface)."""
        out = np.zeros((len(centres), len(self.shapes)), np.int8)
        for i in self._exact:
            d = self._run(self.subset(((i, int(Op.UNION)),)), centres.astype(np.float32))
            out[:, i] = np.where(d > radius + self.k[i], 1, 0)
            if self.k[i] == 0:
                out[:, i] = np.where(d < -radius, -1, out[:, i])
        return out

    def plan(self, box_lo: np.ndarray, box_hi: np.ndarray, reach, cull: bool = True) -> "Plan":
        """Which shapes each box (M, 3) needs, as groups of boxes sharing one reduced fold."""
        if not cull or len(self.shapes) == 1 or not len(box_lo):
            return Plan(np.zeros(len(box_lo), np.int64), [self.full_fold])
        reach = np.broadcast_to(np.asarray(reach, float), (len(box_lo),))
        state = np.where(self.near_shapes(box_lo, box_hi, reach), 0, 1).astype(np.int8)
        half = np.linalg.norm(box_hi - box_lo, axis=1) / 2
        # centre tests pay only where the smooth slack leaves them a chance (not for blend32)
        if self._exact and self.slack < float(np.max(half + reach)):
            sides = self.shape_sides((box_lo + box_hi) / 2, half + reach + self.slack)
            state = np.where(state == 0, sides, state)
        keys, group_of_box = np.unique(state, axis=0, return_inverse=True)
        folds = [self.reduced_fold(k) for k in keys]
        folds = [self.full_fold if f is None else f for f in folds]
        return Plan(group_of_box.reshape(-1), folds)


@njit(cache=True)
def _group_by_block_fold(points, origin, block, nb, fold_of_block, n_folds):
    """Points sorted by the fold of the block each lies in (counting sort, stable): (order,
    the first row of each fold (n_folds + 1,), the sorted points as float32)."""
    fold = np.empty(len(points), np.int64)
    start = np.zeros(n_folds + 1, np.int64)
    for i in range(len(points)):
        linear = 0
        for a in range(3):
            c = int(np.floor((points[i, a] - origin[a]) / block))
            linear = linear * nb[a] + min(max(c, 0), nb[a] - 1)
        fold[i] = fold_of_block[linear]
        start[fold[i] + 1] += 1
    for g in range(n_folds):
        start[g + 1] += start[g]
    nxt = start[:-1].copy()
    order = np.empty(len(points), np.int64)
    out = np.empty((len(points), 3), np.float32)
    for i in range(len(points)):
        k = nxt[fold[i]]
        nxt[fold[i]] += 1
        order[k] = i
        for a in range(3):
            out[k, a] = points[i, a]
    return order, start, out


@njit(cache=True)
def _ungroup(values, order):
    out = np.empty_like(values)
    for k in range(len(order)):
        for a in range(values.shape[1]):
            out[order[k], a] = values[k, a]
    return out


class Plan:
    """Boxes grouped by the reduced fold that is exact inside them."""

    def __init__(self, group_of_box: np.ndarray, folds: list[tuple[tuple[int, int], ...]]):
        self.group_of_box, self.folds = group_of_box, folds
