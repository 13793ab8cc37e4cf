"""Refinement: fit a scene's continuous parameters to the image, try alternatives, prune.

The fit compares the soft silhouette and Lambert colour (``softrender``) with the framed
target in the object window. Discrete choices get no gradient, so for shapes whose type or
operation the CNN was unsure of its top-k alternatives are each fitted briefly and the one that
explains the image best is kept (``choices``); then each shape whose removal costs less than
``prune_threshold`` (smaller for shapes the CNN is sure exist) is dropped and the rest fitted
again. The best scene seen (by ``score``, no gradient) is returned, so the result is never
worse than the start by that score.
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
from .softrender import render_soft, window_angle, window_rays

RES = 40
STEPS = 24
PRUNE_EPS = 0.01
# "linear" (PRUNE_EPS x min(1, 2 (1 - existence))) ships: against "flat" (PRUNE_EPS) and "map"
# (removal must improve the score for a shape more likely there than not) on 40 + 40 held-out
# scenes it had the best vol IoU; "map" kept more shapes (shown count 0.58 vs 0.43) but fitted
# worse (see docs/model_card.md)
PRUNE_MODE = "linear"
COLOUR_WEIGHT = 0.5
# The soft silhouette's edge width (logistic scale) in pixels of the ray's footprint. Tried
# side by side and not shipped (no clear gain on 24 + 24 held-out scenes at 0.5 s and 2 s, see
# docs/model_card.md): 0.25 narrowing from 1.0 over a fit, colour compared only where the mask
# is > 0.95, a 56x56 window, a hinge on the distances of wrong pixels, a 24x24 first 30% of
# each fit, a cosine learning-rate decay to 0.1x.
SOFT_WIDTH = 0.5
# One view cannot tell size from distance: a silhouette fit alone may drift along the view ray
# (the bench saw volumetric IoU fall from 0.5 s to 2 s of fitting while the silhouette got
# better). A pull towards the start's positions (weight per squared unit) was tried at 0.2 and
# 1.0 on 10 + 10 held-out scenes without a clear gain (within noise), so it is off by default.
POSITION_PRIOR = 0.0
# What the fit does instead: scaling the whole scene about the camera centre leaves its image
# unchanged (perspective, directional light), so the fit has no say along that direction and
# drifts. After every step the scene is scaled back so the mean camera distance of its shapes'
# centroids stays the CNN's (a learned prior; the image says nothing about it). On 40 + 40
# held-out scenes at 2 s: vol IoU 0.500 -> 0.520 (1 shape), 0.431 -> 0.445 (2-4 with ops).
PIN_DEPTH = True


class Target:
    """The framed image and mask at the refinement resolution, with the window's rays."""

    def __init__(self, crop, cmask, window, frame_hw, camera, light_dir, res: int | None = None):
        from . import framing
        res = res or RES
        s = crop.shape[0]
        self.rgb = torch.tensor(framing.crop(crop, (0, 0, s), res).reshape(-1, 3))
        self.mask = torch.tensor(framing.crop(cmask[..., None], (0, 0, s), res).reshape(-1))
        self.inside = self.mask > 0.5
        self.origins, self.dirs = window_rays(camera, frame_hw, window, res)
        self.span = window_angle(camera, frame_hw, window)
        self.light = light_dir
        self.res = res
        self.steps_taken = 0        # optimiser steps taken on this target (``optimise``)

    def _render(self, st: SceneTensors):
        return render_soft(st, self.origins, self.dirs, self.light, self.span, steps=STEPS,
                           shade=self.inside)

    def loss(self, st: SceneTensors) -> tuple[torch.Tensor, float]:
        """(differentiable loss, score of the same render)."""
        r = self._render(st)
        # distances in pixels: one softness and one weight for near and far, small and big
        x = r.m / (r.t.detach() * (self.span / self.res)).clamp(min=1e-4)
        loss = F.binary_cross_entropy_with_logits(-x / SOFT_WIDTH, self.mask)
        w = self.inside & r.hit
        if w.any():
            loss = loss + COLOUR_WEIGHT * (r.colour[w] - self.rgb[w]).abs().mean()
        return loss, self._score(r)

    def _score(self, r) -> float:
        pred, tgt = r.silhouette(), self.inside
        union = (pred | tgt).sum().item()
        iou = (pred & tgt).sum().item() / union if union else 1.0
        w = tgt & r.hit
        cerr = (r.colour[w].detach() - self.rgb[w]).abs().mean().item() if w.any() else 1.0
        return (1.0 - iou) + COLOUR_WEIGHT * cerr

    def score(self, st: SceneTensors) -> float:
        """1 - silhouette IoU + COLOUR_WEIGHT x colour error (lower is better)."""
        if not st.index:
            return 1.0 + COLOUR_WEIGHT
        with torch.no_grad():
            return self._score(self._render(st))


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


def centroid_depth(st: SceneTensors, camera_pos) -> float:
    """Mean distance of the shapes' centroids from the camera."""
    from .encoding import mean_centroid_distance
    pos, rot, dims = (t.detach().numpy().astype(float) for t in (st.position, st.rotation, st.dims))
    return mean_centroid_distance(st.index, pos, rot, dims, camera_pos)


def _length_mask(st: SceneTensors) -> torch.Tensor:
    """1 for the dims that are lengths (scale with the scene), 0 for slopes, angles and the
    like (``primitives.Slot.length``) and unused slots."""
    m = torch.zeros_like(st.dims)
    for i, index in enumerate(st.index):
        for sl in prims.get(index).slots:
            if sl.length:
                m[i, sl.index] = 1.0
    return m


def _pin_depth(st: SceneTensors, camera_pos, depth: float, lengths: torch.Tensor) -> None:
    """Scale the scene about the camera so its centroid depth is `depth` (image unchanged)."""
    now = centroid_depth(st, camera_pos)
    if not (now > 1e-6 and math.isfinite(now)):
        return
    s = depth / now
    cam = torch.as_tensor(np.asarray(camera_pos, float), dtype=st.position.dtype)
    with torch.no_grad():
        st.position.copy_(cam + (st.position - cam) * s)
        st.dims.mul_(1 + (s - 1) * lengths)


def optimise(scene: Scene, target: Target, seconds: float, cancel=None, lr: float = 0.03,
             pin_depth: bool | None = None, steps: int | None = None):
    """Adam on position, rotation, dims, colour for `seconds`; (best scene, its score).
    With `pin_depth` (default PIN_DEPTH) the scene's centroid depth stays the start's.
    `steps`: run exactly that many optimiser steps instead, whatever the time (`seconds` is
    then ignored; the best of the start and the parameters after each step is returned): the
    same fit on any machine and load, for tests and side-by-side comparisons."""
    from ..jobs import check
    if not scene.shapes:
        return scene, target.score(_tensors(scene))
    st = _tensors(scene)
    cam = scene.camera.position
    pin = PIN_DEPTH if pin_depth is None else pin_depth
    lengths = _length_mask(st) if pin else None
    depth = centroid_depth(st, cam) if pin else None
    opt = torch.optim.Adam([{"params": [st.position, st.dims, st.rgb], "lr": lr},
                            {"params": [st.rotation], "lr": lr * 60}])
    best, best_score = scene, math.inf
    end = time.perf_counter() + seconds
    step_cost = 0.0
    start_pos = st.position.detach().clone()
    taken = 0
    while True:
        check(cancel)
        t = time.perf_counter()
        opt.zero_grad()
        loss, score = target.loss(st)          # the score of the parameters before this step
        if score < best_score:
            best, best_score = _scene_of(st, scene), score
        # stop when the next step would overrun the budget (steps cost ~ a forward + backward)
        if steps is not None:
            if taken >= steps:
                break
        elif time.perf_counter() + 2 * step_cost >= end:
            break
        if not torch.isfinite(loss):
            break
        loss = loss + POSITION_PRIOR * ((st.position - start_pos) ** 2).sum(-1).mean()
        loss.backward()
        for p in st.parameters():
            if p.grad is not None:
                p.grad.nan_to_num_(0.0)
        opt.step()
        taken += 1
        if pin:
            _pin_depth(st, cam, depth, lengths)
        _clamp_dims(st)
        dt = time.perf_counter() - t
        step_cost = dt if step_cost == 0 else 0.7 * step_cost + 0.3 * dt
    if step_cost > 0:          # the latest running estimate: one spike of load must not stick
        target.step_cost = step_cost
    target.steps_taken += taken
    return best, best_score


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


FIT_SHARE = 0.35        # of the budget: the first fit of the CNN's scene
CHOICE_SHARE = 0.4      # of the budget: fitting the alternatives of unsure types / operations
PRIOR_WEIGHT = 0.01     # score units per nat of CNN probability (see the choice loop)
MIN_FIT_STEPS = 4       # a candidate fitted for fewer steps than this is not worth comparing


def refine_scene(scene: Scene, crop, cmask, window, frame_hw, seconds: float, shape_info=None,
                 types=None, progress=None, cancel=None, min_shapes: int = 1,
                 steps: int | None = None) -> tuple[Scene, dict]:
    """Fit, try alternatives, prune, fit again within `seconds`; never returns a worse score
    than the start. Pruning keeps at least `min_shapes` (the image's hue count: a lower bound
    on the shapes it shows). `steps`: the budget is that many optimiser steps in all instead
    of seconds (`seconds` is then ignored), shared between the phases as the seconds are:
    the same result on any machine and load, for tests and side-by-side comparisons; the
    report's "steps" counts the steps taken either way.

    Alternatives (``choices.discrete_choices``: the CNN's top-k types or operations of every
    shape it was unsure of, least sure first): the current shape and each alternative are fitted
    for the same short time from the fitted scene, and the best score wins, the CNN's
    probability breaking near-ties (``PRIOR_WEIGHT``). The choices share ``CHOICE_SHARE`` of the budget; the least sure get theirs first."""
    from ..jobs import no_progress
    from .choices import discrete_choices
    progress = progress or no_progress
    torch.set_num_threads(min(2, torch.get_num_threads()))
    # the first optimiser of a process imports torch._dynamo (~2 s): not part of the budget
    torch.optim.Adam([torch.zeros(1, requires_grad=True)])
    t0 = time.perf_counter()
    target = Target(crop, cmask, window, frame_hw, scene.camera, scene.light.direction)
    start_score = target.score(_tensors(scene))
    # the budget in its unit: seconds, or optimiser steps with `steps` (a step then costs 1)
    if steps is not None:
        seconds = float(steps)
        used = lambda: target.steps_taken     # noqa: E731
        cost = lambda: 1.0     # noqa: E731
    else:
        used = lambda: time.perf_counter() - t0     # noqa: E731
        cost = lambda: getattr(target, "step_cost", 0.0) or 0.05     # noqa: E731
    left = lambda: seconds - used()     # noqa: E731
    fit = lambda sc, amount: optimise(sc, target, amount, cancel,     # noqa: E731
                                      steps=None if steps is None else int(amount))
    progress(0.0, "fitting")
    best, best_score = _pick(scene, start_score, *fit(scene, FIT_SHARE * seconds))
    choices = discrete_choices(scene, shape_info, types or ())
    tried, changed = [], []
    choice_end = seconds * (FIT_SHARE + CHOICE_SHARE)
    for k, ch in enumerate(choices):
        # an even share of what is left for the choices, per candidate (incumbent included)
        n_cand = sum(len(c.options) + 1 for c in choices[k:])
        per = (choice_end - used()) / n_cand
        if per < MIN_FIT_STEPS * cost():
            # too little time for all: fit only as many candidates of this choice as fit
            room = int((choice_end - used()) // (MIN_FIT_STEPS * cost()))
            if room < 2:
                break
            ch.options, ch.option_probs = ch.options[:room - 1], ch.option_probs[:room - 1]
            per = MIN_FIT_STEPS * cost()
        progress(1 - left() / seconds, f"trying {ch.kind} alternatives")
        inc, inc_score = fit(best, per)
        inc, inc_score = _pick(best, best_score, inc, inc_score)
        # the CNN's belief breaks near-ties (look-alikes fit about equally well): compare
        # score - PRIOR_WEIGHT x log(probability)
        win, win_score, won = inc, inc_score, None
        win_eff = inc_score - PRIOR_WEIGHT * math.log(max(ch.prob, 1e-3))
        for cand, p in zip(ch.candidates(best.shapes[ch.shape]), ch.option_probs):
            sc, sco = fit(_replace(best, ch.shape, cand), per)
            eff = sco - PRIOR_WEIGHT * math.log(max(p, 1e-3))
            if eff < win_eff:
                win, win_score, win_eff, won = sc, sco, eff, cand
        tried.append({"shape": ch.shape, "kind": ch.kind, "prob": ch.prob,
                      "candidates": len(ch.options) + 1})
        if won is not None:
            changed.append({"shape": ch.shape, "kind": ch.kind,
                            "to": prims.get(won.index).name if ch.kind == "type" else won.op.name})
        best, best_score = win, win_score
    pruned = 0
    j = len(best.shapes) - 1
    exist = [i.get("exist", 0.5) for i in shape_info] if shape_info and \
        len(shape_info) == len(best.shapes) else [0.5] * len(best.shapes)
    while j >= 0 and len(best.shapes) > max(1, min_shapes) and left() > max(0.05 * seconds, cost()):
        progress(1 - left() / seconds, "pruning")
        cand = _without(best, j)
        s = target.score(_tensors(cand))
        if s < best_score + prune_threshold(exist[j]):
            best, best_score = cand, s
            pruned += 1
        j -= 1
    # spend what is left on the (pruned) scene (with `steps`: all of it, the count is exact)
    if left() > (0 if steps is not None else 2 * cost()):
        best, best_score = _pick(best, best_score, *fit(best, left()))
    progress(1.0, "refined")
    if best_score > start_score:        # pruned within epsilon but not recovered: keep the start
        best, best_score = scene, start_score
    return best, {"start_score": start_score, "score": best_score, "alternatives": len(tried),
                  "choices": tried, "changed": changed, "pruned": pruned,
                  "improved": best_score < start_score, "seconds": time.perf_counter() - t0,
                  "steps": target.steps_taken}


def prune_threshold(exist: float) -> float:
    """How much worse a scene without a shape may score and still be preferred: PRUNE_EPS
    for a shape the CNN was unsure exists (0.5), less for a surer one (PRUNE_MODE)."""
    e = min(max(float(exist), 1e-3), 1 - 1e-3)
    if PRUNE_MODE == "flat":
        return PRUNE_EPS
    if PRUNE_MODE == "linear":
        return PRUNE_EPS * min(1.0, 2 * (1 - e))
    return PRIOR_WEIGHT * math.log((1 - e) / e)       # "map": the same prior as the choices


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
