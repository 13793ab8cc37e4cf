"""Search by rendering: multi-start, self-adaptive evolution over batches of GL renders.

Type, operation, order and rotation basins have no useful gradient, and a render of a
hypothesis costs well under a millisecond in a batch (``hyprender``), so the search is an
evolution strategy over whole batches: every type starts from several random rotations sized to
the region; each round keeps, per type, the best few (a type is compared only with itself until
late, so a slow-to-fit type is not dropped for a quick rough one); each parent spawns children
by a Gaussian step in position, rotation and size whose scale is inherited and perturbed
(self-adaptation, so each candidate finds its own step); the number of types still searched
halves as the budget runs down.
"""
from __future__ import annotations

import colorsys
import math
import time
from dataclasses import dataclass

import numpy as np

from ...dataset.batch_render import SlotProgramKey
from ...scene import Op
from .hypothesis import ShapeHyp, free_slots, random_quaternion, quat_multiply, sized_dims, \
    small_rotation
from .hyprender import render_packed, window_renderer
from .score import errors

EXACT_TYPES = 1          # candidates of this many types or fewer: a program of just those
# (pairs would be 136 programs, each compiled mid-search at its first draw: budget overruns)
BATCH = 96               # renders per GL batch (~60 ms at 48x48 here)
STARTS_PER_TYPE = 6      # random rotations per type at the start
JUMP = 0.1               # of rotation steps: a quarter or half turn instead
# (parents, children each) per signature by its rank this round: the leaders get most of a
# round's renders, the rest enough to overtake if their basin is better (all signatures at
# 3 x 4 spent 200 renders a round on 17 types, most of them hopeless)
RANK_PLAN = ((3, 6), (3, 4), (2, 4), (1, 4), (1, 4), (1, 4), (1, 2))


class Clock:
    """The search's budget: wall seconds, or (for reproducible runs and tests) renders, each
    render counting seconds / renders. `stop` (is_set()) ends it early; math.inf seconds
    runs until stopped."""

    def __init__(self, seconds: float, renders: int | None = None, stop=None):
        self.seconds, self.renders, self.stop = seconds, renders, stop
        self.t0 = time.perf_counter()
        self.done = 0                   # renders so far, by every evaluator on this clock
        self.render_seconds = 0.0       # wall time spent rendering and scoring them

    def now(self) -> float:
        if self.renders:
            return self.done * self.seconds / self.renders
        return time.perf_counter() - self.t0

    def left(self) -> float:
        if self.stop is not None and self.stop.is_set():
            return -1.0
        return self.seconds - self.now()


@dataclass(eq=False)
class Candidate:
    shapes: list            # list[ShapeHyp]
    step: float = 1.0       # mutation scale, self-adapted
    err: float = math.inf

    @property
    def signature(self) -> tuple:
        return tuple((h.index, int(h.op)) for h in self.shapes)


class Evaluator:
    """Renders candidates in batches and scores them against the target; counts its work."""

    def __init__(self, target, base_scene, hsv_of, clock: Clock, cancel=None, types=(),
                 slots: int = 4):
        self.target, self.base, self.hsv_of = target, base_scene, hsv_of
        # one program family for the whole search (a key per batch would compile per batch);
        # its types in blocks, so a scene's program holds only the blocks of its types, and
        # one of EXACT_TYPES types or fewer a program of its own types
        self.key = SlotProgramKey(tuple(sorted(types)), (0, 1, 2), max(1, slots), blocks=4,
                                  exact_up_to=EXACT_TYPES)
        self.clock, self.cancel = clock, cancel
        self.on_batch = None            # called after every batch (progress)

    def left(self) -> float:
        return self.clock.left()

    def __call__(self, cands: list[Candidate], focus: int | None = None) -> None:
        from ...jobs import check
        from .packed import pack_batch
        if not cands:
            return
        check(self.cancel)
        t0 = time.perf_counter()
        parts = [cands[i:i + BATCH] for i in range(0, len(cands), BATCH)]
        rgb = {k: colorsys.hsv_to_rgb(*self.hsv_of(k))
               for k in {h.region for c in cands for h in c.shapes}}
        renderer = window_renderer(self.target.window)
        batches = (pack_batch(p, self.base, rgb, renderer, self.key, self.target.res)
                   for p in parts)
        for part, (colour, ids) in zip(parts, render_packed(batches, self.target.window)):
            smax = max(len(c.shapes) for c in part)
            region_of = np.zeros((len(part), smax + 1), np.int64)
            for j, c in enumerate(part):
                region_of[j, 1:len(c.shapes) + 1] = [h.region for h in c.shapes]
            err = errors(self.target, colour, ids, region_of, focus)
            for c, e in zip(part, err):
                c.err = float(e)
            self.clock.done += len(part)
            if self.on_batch is not None:
                self.on_batch()
        self.clock.render_seconds += time.perf_counter() - t0


    def label_map(self, cand: Candidate) -> np.ndarray:
        """The region label each tile pixel of `cand`'s render shows (0: nothing)."""
        from .packed import pack_batch
        from .score import rendered_labels
        rgb = {h.region: colorsys.hsv_to_rgb(*self.hsv_of(h.region)) for h in cand.shapes}
        renderer = window_renderer(self.target.window)
        batch = pack_batch([cand], self.base, rgb, renderer, self.key, self.target.res)
        _, ids = next(render_packed(iter([batch]), self.target.window))
        region_of = np.array([[0] + [h.region for h in cand.shapes]], np.int64)
        self.clock.done += 1
        return rendered_labels(ids, region_of)[0]


def mutate_shape(h: ShapeHyp, step: float, rng, extent: float, z_range) -> ShapeHyp:
    """A Gaussian step of scale `step`: position (tangent units, `extent` = the window's half
    side), rotation, the free slots (lengths multiplicatively); sometimes one group only."""
    out = h.copy()
    group = rng.integers(0, 4)          # 0: all, 1: position, 2: rotation, 3: size
    if group in (0, 1):
        out.tx += rng.normal(0, 0.08 * step * extent)
        out.ty += rng.normal(0, 0.08 * step * extent)
        if rng.random() < 0.3:
            out.z = float(np.clip(out.z + rng.normal(0, 0.4 * step), *z_range))
    if group in (0, 2):
        if rng.random() < JUMP:
            # a quarter or half turn about a local axis: the next rotation basin (a frustum
            # seen end-on or side-on, a prism on another face), which small steps never reach
            axis = np.zeros(3)
            axis[rng.integers(0, 3)] = 1.0
            a = math.pi / 2 * rng.integers(1, 4)
            jump = np.concatenate([[math.cos(a / 2)], math.sin(a / 2) * axis])
            out.q = quat_multiply(out.q, jump)
        else:
            out.q = quat_multiply(out.q, small_rotation(rng, 0.35 * step))
        out.q /= np.linalg.norm(out.q)
    if group in (0, 3):
        for k, s in enumerate(free_slots(h.index)):
            if s.length and out.dims[k] > 0:
                out.dims[k] *= math.exp(rng.normal(0, 0.12 * step))
            else:
                out.dims[k] += rng.normal(0, 0.08 * step * (s.gen[1] - s.gen[0]))
            out.dims[k] = float(np.clip(out.dims[k], s.lo, s.hi))
        if group == 3 and rng.random() < 0.5:       # a uniform scale: keeps the proportions
            f = math.exp(rng.normal(0, 0.1 * step))
            out.dims = np.array([v * f if s.length else v
                                 for v, s in zip(out.dims, free_slots(h.index))])
    return out


def child(c: Candidate, rng, extent, z_range, ops=None, only_last: bool = False) -> Candidate:
    step = float(np.clip(c.step * math.exp(rng.normal(0, 0.35)), 0.03, 3.0))
    shapes = [h.copy() for h in c.shapes]
    k = len(shapes) - 1 if only_last else int(rng.integers(0, len(shapes)))
    if ops and k > 0 and rng.random() < 0.1:
        shapes[k].op = Op(int(rng.choice(ops)))
    else:
        shapes[k] = mutate_shape(shapes[k], step, rng, extent, z_range)
    return Candidate(shapes, step)


def ranked_groups(pool: list[Candidate], signatures: int, per_signature: int = 3) -> list:
    """Per signature (type, op lists) its best `per_signature`, best signature first, the
    best `signatures` of them."""
    groups: dict = {}
    for c in sorted(pool, key=lambda c: c.err):
        g = groups.setdefault(c.signature, [])
        if len(g) < per_signature:
            g.append(c)
    return sorted(groups.values(), key=lambda g: g[0].err)[:max(1, signatures)]


def select(pool: list[Candidate], per_signature: int, signatures: int) -> list[Candidate]:
    """The best `per_signature` of each of the best `signatures` signatures."""
    return [c for g in ranked_groups(pool, signatures, per_signature) for c in g]


def evolve(pop: list[Candidate], ev: Evaluator, seconds: float, rng, extent, z_range,
           focus=None, ops=None, rounds: int | None = None, on_best=None,
           protect=(), only_last: bool = False) -> list[Candidate]:
    """Rounds of select-and-mutate until `seconds` (or `rounds`) pass; the last pool, best
    first. Signatures kept shrink from all to 2 as the time runs out; those in `protect`
    (a proposer's likely ones) are kept to the end."""
    clock = ev.clock
    t0 = clock.now()
    ev([c for c in pop if not math.isfinite(c.err)], focus)
    n_sig = len({c.signature for c in pop})
    best = min(pop, key=lambda c: c.err)
    k = 0
    while True:
        used = clock.now() - t0
        if (rounds is not None and k >= rounds) or (rounds is None and used >= seconds) \
                or ev.left() <= 0:
            break
        frac = used / seconds if seconds > 0 else 1.0
        keep_sig = max(2, int(round(n_sig * (1 - frac) ** 2)))
        parents, fathers = [], []
        groups = ranked_groups(pop, len(pop))
        kept = groups[:keep_sig] + [g for g in groups[keep_sig:] if g[0].signature in protect]
        for rank, group in enumerate(kept):
            n_par, n_kid = RANK_PLAN[min(rank, len(RANK_PLAN) - 1)]
            for p in group[:n_par]:
                parents.append(p)
                fathers += [p] * n_kid
        kids = [child(p, rng, extent, z_range, ops, only_last) for p in fathers]
        ev(kids, focus)
        better = {}
        for kid, p in zip(kids, fathers):
            better[id(p)] = better.get(id(p), False) or kid.err < p.err
        for p in parents:
            # the one-fifth rule's spirit: a parent none of whose children improved on it is
            # near its basin's floor at this scale (shrink), one that was beaten steps bolder
            if id(p) in better:
                p.step = min(3.0, p.step * 1.2) if better[id(p)] else max(0.02, p.step * 0.85)
        pop = parents + kids
        top = min(pop, key=lambda c: c.err)
        if top.err < best.err:
            best = top
            if on_best is not None:
                on_best(best)
        k += 1
    return sorted(pop, key=lambda c: c.err)


def starts(region: int, types, radius: float, tx: float, ty: float, z: float, rng,
           per_type=STARTS_PER_TYPE) -> list[Candidate]:
    """Every type at the region's centre and size, in random rotations: `per_type` of them
    (an int, or {type: count})."""
    out = []
    for t in types:
        dims = sized_dims(t, radius)
        count = per_type.get(t, 1) if isinstance(per_type, dict) else per_type
        for _ in range(count):
            out.append(Candidate([ShapeHyp(t, tx, ty, z, random_quaternion(rng), dims.copy(),
                                           region)]))
    return out
