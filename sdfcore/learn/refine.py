"""Refinement: fit a scene's continuous parameters to the image, try alternatives, prune.

The fit compares the soft silhouette and Lambert colour (``softrender``) with the framed
target in the object window. Discrete choices get no gradient, so shapes whose type or
operation the CNN was unsure of are re-tried with the runner-up; then each shape whose removal
costs less than ``PRUNE_EPS`` is dropped. The best scene seen (by ``score``, no gradient) is
returned, so the result is never worse than the start by that score.
"""
from __future__ import annotations

import math
import time

import numpy as np
import torch
import torch.nn.functional as F

from .. import primitives as prims
from ..evaluate import SceneTensors
from ..scene import Op, Scene
from .softrender import render_soft, window_rays

RES = 40
STEPS = 24
PRUNE_EPS = 0.01
COLOUR_WEIGHT = 0.5
# One view cannot tell size from distance: a silhouette fit alone may drift along the view ray
# (the bench saw volumetric IoU fall from 0.5 s to 2 s of fitting while the silhouette got
# better). A pull towards the start's positions (weight per squared unit) was tried at 0.2 and
# 1.0 on 10 + 10 held-out scenes without a clear gain (within noise), so it is off by default.
POSITION_PRIOR = 0.0
LOW_PROB = 0.6


class Target:
    """The framed image and mask at the refinement resolution, with the window's rays."""

    def __init__(self, crop, cmask, window, frame_hw, camera, light_dir, res: int = RES):
        from . import framing
        s = crop.shape[0]
        self.rgb = torch.tensor(framing.crop(crop, (0, 0, s), res).reshape(-1, 3))
        self.mask = torch.tensor(framing.crop(cmask[..., None], (0, 0, s), res).reshape(-1))
        self.origins, self.dirs = window_rays(camera, frame_hw, window, res)
        self.light = light_dir
        self.res = res

    def loss(self, st: SceneTensors) -> tuple[torch.Tensor, float]:
        """(differentiable loss, score of the same render)."""
        sil, col, hit = render_soft(st, self.origins, self.dirs, self.light, steps=STEPS)
        l_sil = F.binary_cross_entropy(sil.clamp(1e-4, 1 - 1e-4), self.mask)
        w = (self.mask > 0.5) & hit
        l_col = (col[w] - self.rgb[w]).abs().mean() if w.any() else sil.sum() * 0
        return l_sil + COLOUR_WEIGHT * l_col, self._score(sil.detach(), col.detach(), hit)

    def _score(self, sil, col, hit) -> float:
        pred, tgt = sil > 0.5, self.mask > 0.5
        union = (pred | tgt).sum().item()
        iou = (pred & tgt).sum().item() / union if union else 1.0
        w = tgt & hit
        cerr = (col[w] - self.rgb[w]).abs().mean().item() if w.any() else 1.0
        return (1.0 - iou) + COLOUR_WEIGHT * cerr

    def score(self, st: SceneTensors) -> float:
        """1 - silhouette IoU + COLOUR_WEIGHT x colour error (lower is better)."""
        if not st.index:
            return 1.0 + COLOUR_WEIGHT
        with torch.no_grad():
            sil, col, hit = render_soft(st, self.origins, self.dirs, self.light, steps=STEPS)
        return self._score(sil, col, hit)


def _tensors(scene: Scene) -> SceneTensors:
    return SceneTensors.from_scene(scene, requires_grad=True)


def _scene_of(st: SceneTensors, like: Scene) -> Scene:
    shapes = st.to_shapes()
    for s in shapes:
        p = prims.get(s.index)
        dims = list(s.dims)
        for sl in p.slots:
            dims[sl.index] = min(max(dims[sl.index], sl.lo), sl.hi)
        s.dims = tuple(dims)
        s.name = p.name.lower()
    out = Scene(shapes=shapes, camera=like.camera, light=like.light, settings=like.settings,
                name=like.name)
    return out


def _clamp_dims(st: SceneTensors) -> None:
    with torch.no_grad():
        for i, index in enumerate(st.index):
            for sl in prims.get(index).slots:
                lo = max(sl.lo, 0.02) if sl.lo >= 0 else sl.lo
                st.dims[i, sl.index].clamp_(lo, sl.hi)
        st.rgb.clamp_(0, 1)
        st.blend.clamp_(0, 1)


def optimise(scene: Scene, target: Target, seconds: float, cancel=None, lr: float = 0.03):
    """Adam on position, rotation, dims, colour for `seconds`; (best scene, its score)."""
    from ..jobs import check
    if not scene.shapes:
        return scene, target.score(_tensors(scene))
    st = _tensors(scene)
    opt = torch.optim.Adam([{"params": [st.position, st.dims, st.rgb], "lr": lr},
                            {"params": [st.rotation], "lr": lr * 60}])
    best, best_score = scene, math.inf
    end = time.perf_counter() + seconds
    step_cost = 0.0
    start_pos = st.position.detach().clone()
    while True:
        check(cancel)
        t = time.perf_counter()
        opt.zero_grad()
        loss, score = target.loss(st)          # the score of the parameters before this step
        if score < best_score:
            best, best_score = _scene_of(st, scene), score
        # stop when the next step would overrun the budget (steps cost ~ a forward + backward)
        if time.perf_counter() + 2 * step_cost >= end or not torch.isfinite(loss):
            break
        loss = loss + POSITION_PRIOR * ((st.position - start_pos) ** 2).sum(-1).mean()
        loss.backward()
        for p in st.parameters():
            if p.grad is not None:
                p.grad.nan_to_num_(0.0)
        opt.step()
        _clamp_dims(st)
        step_cost = time.perf_counter() - t if step_cost == 0 else 0.7 * step_cost + 0.3 * (time.perf_counter() - t)
    target.step_cost = max(step_cost, getattr(target, "step_cost", 0.0))
    return best, best_score


def _alternatives(scene: Scene, shape_info, types) -> list[Scene]:
    from .encoding import OPS, denormalise_dims, normalise_dims
    out = []
    for j, (shape, info) in enumerate(zip(scene.shapes, shape_info or [])):
        if info["type_prob"] < LOW_PROB and len(info["type_probs"]) > 1:
            ranked = np.argsort(info["type_probs"])[::-1]
            alt = types[int(ranked[1])] if types[int(ranked[0])] == shape.index else types[int(ranked[0])]
            n, _ = normalise_dims(shape.index, shape.dims)
            lo_hi = np.where(n > 0, n, 0.5)
            new = shape.copy(index=alt, dims=denormalise_dims(alt, lo_hi), name=prims.get(alt).name.lower())
            out.append(_replace(scene, j, new))
        if j > 0 and info["op_prob"] < LOW_PROB:
            ranked = np.argsort(info["op_probs"])[::-1]
            cur = OPS.index(shape.op) if shape.op in OPS else 0
            alt = int(ranked[1]) if int(ranked[0]) == cur else int(ranked[0])
            out.append(_replace(scene, j, shape.copy(op=OPS[alt])))
    return out


def _replace(scene: Scene, j: int, shape) -> Scene:
    shapes = list(scene.shapes)
    shapes[j] = shape
    return Scene(shapes=shapes, camera=scene.camera, light=scene.light, settings=scene.settings,
                 name=scene.name)


def _without(scene: Scene, j: int) -> Scene:
    shapes = [s for i, s in enumerate(scene.shapes) if i != j]
    if shapes and shapes[0].op != Op.UNION:
        shapes[0] = shapes[0].copy(op=Op.UNION)
    return Scene(shapes=shapes, camera=scene.camera, light=scene.light, settings=scene.settings,
                 name=scene.name)


def refine_scene(scene: Scene, crop, cmask, window, frame_hw, seconds: float, shape_info=None,
                 types=None, progress=None, cancel=None) -> tuple[Scene, dict]:
    """Fit, try alternatives, prune within `seconds`; never returns a worse score than the start."""
    from ..jobs import no_progress
    progress = progress or no_progress
    torch.set_num_threads(min(2, torch.get_num_threads()))
    t0 = time.perf_counter()
    target = Target(crop, cmask, window, frame_hw, scene.camera, scene.light.direction)
    start_score = target.score(_tensors(scene))
    best, best_score = scene, start_score
    left = lambda: seconds - (time.perf_counter() - t0)     # noqa: E731
    progress(0.0, "fitting")
    best, best_score = _pick(best, best_score, *optimise(scene, target, 0.5 * seconds, cancel))
    tried = 0
    cost = lambda: getattr(target, "step_cost", 0.0) or 0.1     # noqa: E731
    for alt in _alternatives(best, shape_info, types or ()):
        if left() < max(0.3 * seconds, 4 * cost()):
            break
        tried += 1
        progress(1 - left() / seconds, "trying alternatives")
        best, best_score = _pick(best, best_score,
                                 *optimise(alt, target, max(0.1 * seconds, 3 * cost()), cancel))
    pruned = 0
    j = len(best.shapes) - 1
    while j >= 0 and len(best.shapes) > 1 and left() > max(0.05 * seconds, cost()):
        progress(1 - left() / seconds, "pruning")
        cand = _without(best, j)
        s = target.score(_tensors(cand))
        if s < best_score + PRUNE_EPS:
            best, best_score = cand, s
            pruned += 1
        j -= 1
    if left() > 2 * cost():              # spend what is left on the (pruned) scene
        best, best_score = _pick(best, best_score, *optimise(best, target, left(), cancel))
    progress(1.0, "refined")
    if best_score > start_score:        # pruned within epsilon but not recovered: keep the start
        best, best_score = scene, start_score
    return best, {"start_score": start_score, "score": best_score, "alternatives": tried,
                  "pruned": pruned, "improved": best_score < start_score,
                  "seconds": time.perf_counter() - t0}


def _pick(a, sa, b, sb):
    return (b, sb) if sb < sa else (a, sa)


def heuristic_start(target: Target, window, frame_hw, camera, index: int, rng) -> Scene:
    """A single shape of primitive `index` at the window's centre ray, sized to the window."""
    from .decode import dataset_look
    from .encoding import denormalise_dims
    from ..scene import Shape, rgb_to_hsv
    h, w = frame_hw
    x0, y0, side = window
    o, d = window_rays(camera, frame_hw, (x0 + side / 2 - 0.5, y0 + side / 2 - 0.5, 1.0), 1)
    dist = float(np.linalg.norm(camera.position))
    pos = (o[0] + d[0] * dist).numpy()
    m = target.mask > 0.5
    col = target.rgb[m].mean(0).numpy() if m.any() else np.array([0.5, 0.5, 0.5])
    col = np.clip(col / max(col.max(), 1e-3), 0, 1)
    rot = tuple(float(v) for v in rng.uniform(-90, 90, 3))
    n = np.clip(rng.normal(0.5, 0.15, 12), 0.05, 0.95)
    shape = Shape(index=index, position=tuple(float(v) for v in pos), rotation=rot,
                  dims=denormalise_dims(index, n), hsv=rgb_to_hsv(tuple(col)),
                  name=prims.get(index).name.lower())
    return dataset_look(Scene(shapes=[shape], camera=camera))


def optimise_from_scratch(crop, cmask, window, frame_hw, camera, light_dir, seconds: float,
                          restarts: int = 4, seed: int = 0, cancel=None) -> tuple[Scene, float]:
    """Baseline: best of `restarts` heuristic single-shape starts, each optimised seconds/R."""
    rng = np.random.default_rng(seed)
    target = Target(crop, cmask, window, frame_hw, camera, light_dir)
    best, best_score = None, math.inf
    for _ in range(restarts):
        index = int(rng.choice(prims.DATASET_SHAPES))
        start = heuristic_start(target, window, frame_hw, camera, index, rng)
        sc, s = optimise(start, target, seconds / restarts, cancel)
        if s < best_score:
            best, best_score = sc, s
    return best, best_score
