"""Explain an image: decompose, propose, render and compare, keep the simplest scene that explains it.

1. ``decompose``: the object mask and its colour regions (one per shape the image shows).
2. Propose: every primitive type at each region's place and size in several rotations, plus
   the multi-slot CNN's shapes matched to regions by colour (``cnn_seeds``).
3. Render and compare (``search``): batches of hypotheses drawn by the real GLSL, scored on
   silhouette, region and shading (``score``). One region: one search. Several: each region is
   first fitted alone (other regions may hide it), then the scene is assembled largest region
   first, each next shape trying union, subtract and intersect, and the whole is evolved.
4. Keep the simplest (``mdl``): a shape whose removal costs fewer pixels than its parameters
   are worth is dropped; one that changes no pixel always is.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ... import primitives as prims
from ...scene import Light, Op, RenderSettings, Scene
from .decompose import Decomposition
from .hypothesis import sized_dims
from .search import Candidate, Clock, Evaluator, evolve, starts
from .score import make_target

RES = 32                     # scoring tile side while searching, pixels
POLISH_RES = 48              # ... while polishing the best candidates
POLISH_SHARE = 0.3           # of the budget, for the polish
MDL_PIXELS_PER_PARAM = 0.5   # tile pixels a parameter must explain to be worth keeping
FOCUS_SHARE = 0.7            # of the budget, for fitting each region alone (several regions)
MIN_SEARCH = 0.05            # seconds: below this a budget only ranks the starts
SCHEDULE_CAP = 5.0           # "until stopped": the type schedule runs as for this budget
STARTS = 6                   # random rotations per type, for a type the proposer finds likely
FEW_STARTS = 2               # ... for the others
PRIOR_PIXELS = 3.0           # tile pixels per nat of a type's improbability (proposer's)
PRIOR_FLOOR = 0.01
POLISH_SIGNATURES = 2        # type/operation lists polished side by side
JOINT_SHARE = 0.6            # of the search time left after the regions, before splits
SPLIT_RESERVE = 0.25         # of the search, one region: kept for a split
MAX_SPLITS = 2               # extra shapes for regions one shape leaves unexplained
SPLIT_MIN = 0.04             # of the object: a smaller unexplained piece is left as error
SPLIT_MIN_PIXELS = 12        # tile pixels
SPLIT_SHARE = 0.5            # of the time left, per split: half fits the piece, half joins
SPLIT_LABEL = 254            # the piece's temporary region label
CONTEXT_FIT = True           # each next region fitted with the ones before it in the render
PRIOR_MASS = 0.97            # of a proposer's distribution, the types a region starts from
MIN_TYPES = 3
PROTECT_PRIOR = 0.1          # a type the proposer gives this much is searched to the end
OPS = (int(Op.UNION), int(Op.SUBTRACT), int(Op.INTERSECT))


@dataclass
class Report:
    renders: int = 0
    render_seconds: float = 0.0
    stages: dict = field(default_factory=dict)
    look: str = "original"
    err: float = math.inf
    object_pixels: int = 0
    pruned: int = 0
    splits: int = 0


def search_settings(original_look: bool, pixel: float, z0: float) -> RenderSettings:
    """Settings of hypothesis renders; `pixel`: the input image's pixel footprint (tangent
    units). The hit test is the generator's (a quarter of a pixel), so a silhouette's edge
    lands where the dataset's renderer put it; `sdfnet render`'s default (1e-4 relative)
    draws edges up to a quarter pixel thinner, about 0.1 of the edge pixels."""
    st = RenderSettings(original_look=original_look, shadows=not original_look,
                        ambient_occlusion=not original_look)
    st.max_steps = 96
    st.hit_epsilon = 0.25 * pixel
    st.max_distance = float(z0 + 20.0)
    return st


def region_start(dec: Decomposition, label: int, camera, z: float):
    """(tx, ty, radius): the region's centroid ray and the world radius its area implies at z."""
    h, w = dec.mask.shape
    ys, xs = np.nonzero(dec.extent(label))
    tan = math.tan(math.radians(camera.fov_y) / 2)
    px = 2 * tan / h
    tx = (xs.mean() + 0.5 - w / 2) * px
    ty = (h / 2 - ys.mean() - 0.5) * px
    radius = math.sqrt(len(xs) / math.pi) * px * z
    return float(tx), float(ty), float(radius)


def explain(dec: Decomposition, camera, light: Light, seconds: float, *, types=None, seeds=None,
            priors=None, renders: int | None = None,
            rng=None, cancel=None, stop=None, on_update=None, progress=None) -> tuple[Scene, Report]:
    """The scene that best explains `dec` within `seconds` (math.inf: until `stop` is set).
    `seeds` {region: [ShapeHyp]}: extra starts (a hypothesis with no dims is sized to the
    region); `priors` {region: {type: p}}: types a proposer found likely get more starts."""
    from ...jobs import no_progress
    progress = progress or no_progress
    rng = rng or np.random.default_rng(0)
    types = tuple(types or prims.DATASET_SHAPES)
    t0 = time.perf_counter()
    rep = Report()
    regions = dec.regions
    if not regions:
        return Scene(camera=camera, light=light), rep
    z0 = float(np.linalg.norm(np.asarray(camera.position) - np.asarray(camera.target)))
    z_range = (max(0.5, z0 - 3.0), z0 + 3.0)
    target = make_target(dec, camera.fov_y, RES)
    pixel = 2 * math.tan(math.radians(camera.fov_y) / 2) / dec.mask.shape[0]
    hsv = {r.label: r.hsv for r in regions}
    rep.look = choose_look(dec)
    base = Scene(camera=camera, light=light,
                 settings=search_settings(rep.look == "original", pixel, z0))
    finite = math.isfinite(seconds)
    clock = Clock(seconds if finite else 1e12, renders if finite else None, stop)
    hsv_of = lambda k: hsv.get(k, (0, 0, 1))       # noqa: E731
    slots = max(4, len(regions))

    def tick():
        if finite and seconds > 0:
            progress(min(1.0, clock.now() / seconds), "explaining the image")
        else:
            progress(0.5, f"explaining the image: {clock.done} renders (until stopped)")

    def evaluator(tgt, scene):
        ev = Evaluator(tgt, scene, hsv_of, clock, cancel, types=types, slots=slots)
        ev.on_batch = tick
        return ev
    ev = evaluator(target, base)
    sched = seconds if finite else SCHEDULE_CAP
    searching = seconds >= MIN_SEARCH
    search_sched = sched * (1 - POLISH_SHARE) if searching else sched
    extent = target.window.h
    last_update = [0.0]

    def publish(c: Candidate, force=False):
        now = time.perf_counter()
        if on_update is not None and (force or now - last_update[0] > 0.2):
            last_update[0] = now
            on_update(_final_scene(c.shapes, camera, light, hsv))

    seeds = seeds or {}
    by_size = sorted(regions, key=lambda r: -r.pixels)
    # --- each region alone (or the only one) ----------------------------------------------
    fitted: dict[int, list[Candidate]] = {}
    protected: dict[int, set] = {}
    total_px = sum(r.pixels for r in regions)
    single = len(regions) == 1
    # one region: most of the search, the rest for a second shape of its colour (or polish)
    focus_budget = search_sched * ((1.0 - SPLIT_RESERVE) if single else FOCUS_SHARE)
    context: list = []              # the shapes of the regions fitted so far (CONTEXT_FIT)
    done: list = []                 # ... and their labels
    for r in by_size:
        tx, ty, radius = region_start(dec, r.label, camera, z0)
        prior = (priors or {}).get(r.label, {})
        pop = starts(r.label, likely_types(types, prior), radius, tx, ty, z0, rng,
                     per_type=_starts_per_type(types, prior, searching))
        for h in seeds.get(r.label, []):
            if len(h.dims) == 0:
                h = h.copy(dims=sized_dims(h.index, radius))
            pop.append(Candidate([h]))
        share = focus_budget * (max(r.pixels / total_px, 0.5 / len(regions)))
        focus = None if single else r.label
        prefix: tuple = ()
        if context:
            # seen in front of or behind what is fitted already: an occluded region's shape
            # is judged by what the render shows, not by how much it hides behind the others
            pop = [Candidate([h.copy() for h in context] + [c.shapes[0]]) for c in pop]
            focus = tuple(done + [r.label])
            prefix = tuple((h.index, int(h.op)) for h in context)
        progress(0.05, f"fitting region {r.label} of {len(regions)}")
        if not searching:
            ev(pop, focus)
            fitted[r.label] = sorted(pop, key=lambda c: c.err)
        else:
            protect = {prefix + ((t, 0),) for t, p in prior.items() if p >= PROTECT_PRIOR}
            fitted[r.label] = evolve(pop, ev, share, rng, extent, z_range, focus=focus,
                                     on_best=publish if single else None, protect=protect,
                                     ops=OPS if context else None, only_last=bool(context))
            protected[r.label] = protect
        if CONTEXT_FIT and not single:
            context = [h.copy() for h in fitted[r.label][0].shapes]
            done.append(r.label)
    rep.stages["regions"] = time.perf_counter() - t0
    if single:
        pool = fitted[regions[0].label]
    else:
        if CONTEXT_FIT:
            pool = [Candidate(context)]
            ev(pool)
        else:
            pool = [_assemble(by_size, fitted, ev, rep)]
        rep.stages["assemble"] = time.perf_counter() - t0
        publish(pool[0], force=True)
        left = search_sched - clock.now()
        if searching and left > 0:
            pool += [Candidate([h.copy() for h in pool[0].shapes], 0.5) for _ in range(3)]
            pool = evolve(pool, ev, left * JOINT_SHARE, rng, extent, z_range, ops=OPS,
                          on_best=publish)
        rep.stages["joint"] = time.perf_counter() - t0
    if searching:
        # a region two shapes of one colour explain (a bottle's body and shoulder): fit a
        # shape to what is left unexplained, keep it if it pays for its parameters
        pool = split_residuals(pool, ev, target, types, rng, z0, z_range, search_sched, rep,
                               priors, publish)
        rep.stages["split"] = time.perf_counter() - t0
        # polish the two best signatures' best two at the finer resolution; the simpler wins
        # a near tie (a sphere and a capsule of no length draw the same pixels)
        target = make_target(dec, camera.fov_y, POLISH_RES)
        ev = evaluator(target, base)
        keep = protected.get(regions[0].label, set()) if single else set()
        pop = [Candidate([h.copy() for h in c.shapes], c.step) for c in polish_pool(pool, keep)]
        left = sched - clock.now() if finite else 1e12
        pop = evolve(pop, ev, max(left, 0.0), rng, target.window.h, z_range,
                     ops=None if single else OPS, on_best=publish,
                     protect={c.signature for c in pop})     # every polished one to the end
        best = min(pop, key=lambda c: description_length(c, priors))
        rep.stages["polish"] = time.perf_counter() - t0
    else:
        best = pool[0]
    rep.object_pixels = target.object_pixels
    best = prune(best, ev, rep)
    rep.stages["prune"] = time.perf_counter() - t0
    rep.renders, rep.render_seconds, rep.err = clock.done, clock.render_seconds, best.err
    publish(best, force=True)
    return _final_scene(best.shapes, camera, light, hsv), rep


def split_residuals(pool, ev, target, types, rng, z0, z_range, until, rep, priors, publish):
    """Up to MAX_SPLITS times: the largest connected piece of a region that the best scene
    leaves unexplained (>= SPLIT_MIN of the object) gets a shape of its own, fitted to that
    piece alone (the rest of the image may hide it), joined by union and evolved with the
    rest; kept when the description length drops."""
    from scipy import ndimage
    from .score import Target
    from .decompose import DARK, HIDDEN
    best = min(pool, key=lambda c: description_length(c, priors))
    for _ in range(MAX_SPLITS):
        left = until - ev.clock.now()
        if left <= 0 or len(best.shapes) >= ev.key.slots:
            break
        shown = ev.label_map(best)
        t = target.labels
        piece, label, size = None, 0, 0
        for r in {int(v) for v in np.unique(t)} - {0, DARK, HIDDEN}:
            lab, n = ndimage.label((t == r) & (shown != r))
            if n:
                sizes = np.bincount(lab.ravel())[1:]
                k = int(np.argmax(sizes))
                if sizes[k] > size:
                    piece, label, size = lab == k + 1, r, int(sizes[k])
        if piece is None or size < max(SPLIT_MIN_PIXELS, SPLIT_MIN * target.object_pixels):
            break
        new = np.where(piece, SPLIT_LABEL, t).astype(np.int16)
        sub = Evaluator(Target(new, target.value, target.window, target.res), ev.base,
                        ev.hsv_of, ev.clock, ev.cancel, types=ev.key.types, slots=ev.key.slots)
        rays = target.window.pixel_rays(target.res)
        ys, xs = np.nonzero(piece)
        tx, ty = rays[ys, xs].mean(0)
        radius = math.sqrt(size / math.pi) * (2 * target.window.h / target.res) * z0
        pop = starts(SPLIT_LABEL, types, radius, float(tx), float(ty), z0, rng, per_type=FEW_STARTS)
        pop = evolve(pop, sub, left * SPLIT_SHARE, rng, target.window.h, z_range,
                     focus=SPLIT_LABEL)
        extra = pop[0].shapes[0].copy(region=label, op=Op.UNION)
        trial = [Candidate(best.shapes + [extra], 0.5) for _ in range(2)]
        trial = evolve(trial, ev, left * SPLIT_SHARE, rng, target.window.h, z_range, ops=OPS,
                       on_best=publish)
        if description_length(trial[0], priors) < description_length(best, priors):
            best = trial[0]
            rep.splits += 1
        else:
            break
    rest = [c for c in pool if c is not best and c.signature != best.signature]
    return [best] + rest


def likely_types(types, prior: dict) -> tuple:
    """The types a region's search starts from: all of them without a full proposer's
    distribution, else its likeliest ones holding PRIOR_MASS of it (at least MIN_TYPES): a
    17-way start spends most renders on types the region's crop already rules out."""
    if len(prior) < len(types):          # no distribution over every type (the CNN's top 3)
        return tuple(types)
    ranked = sorted(types, key=lambda t: -prior.get(t, 0.0))
    mass = np.cumsum([prior.get(t, 0.0) for t in ranked])
    n = int(np.searchsorted(mass, PRIOR_MASS * mass[-1])) + 1
    return tuple(ranked[:min(len(ranked), max(MIN_TYPES, n))])


def _starts_per_type(types, prior: dict, searching: bool) -> dict:
    """Random-rotation starts per type: a proposer's likely types (p >= 0.05) get the most."""
    if not searching:
        return {t: 1 for t in types}
    if not prior:
        return {t: STARTS for t in types}
    return {t: (STARTS if prior.get(t, 0.0) >= 0.05 else FEW_STARTS) for t in types}


def choose_look(dec) -> str:
    """Original (Lambert only) or the full look (ambient, shadows, occlusion). Lambert alone
    leaves the faces turned from the light black, and the default camera nearly always sees
    some (20-28% of the examples' object pixels are exactly 0; 0.35% or more on each of 60
    held-out single shapes); the full look's ambient leaves none (none of the examples'
    pixels is 0, though shadows and occlusion put 0.1-3% below 0.03)."""
    if (dec.value[dec.mask] <= 2.0 / 255).mean() > 0.0025:
        return "original"
    return "full"


def _assemble(by_size, fitted, ev, rep) -> Candidate:
    """Largest region's best shape first; each next region's best two types joined by each
    operation, the best whole-scene explanation kept."""
    scene = [fitted[by_size[0].label][0].shapes[0]]
    for r in by_size[1:]:
        options = []
        seen = set()
        for c in fitted[r.label]:
            if c.shapes[0].index in seen:
                continue
            seen.add(c.shapes[0].index)
            options.append(c.shapes[0])
            if len(options) == 2:
                break
        cands = [Candidate(scene + [h.copy(op=Op(op))]) for h in options for op in OPS]
        ev(cands)
        scene = min(cands, key=lambda c: c.err).shapes
    cand = Candidate(scene)
    ev([cand])
    return cand


def polish_pool(pool: list[Candidate], protect=()) -> list[Candidate]:
    """The best two of the best POLISH_SIGNATURES signatures, and of the simplest signature
    among the next few if it is simpler than those: a sphere is also a capsule, round cone
    or ellipsoid, a cylinder a frustum, and the simpler one may trail by a pixel or two
    while the search is coarse."""
    from .search import ranked_groups
    groups = ranked_groups(pool, len(pool), 2)
    chosen = groups[:POLISH_SIGNATURES]
    chosen += [g for g in groups[POLISH_SIGNATURES:] if g[0].signature in protect]
    rest = [g for g in groups[POLISH_SIGNATURES:POLISH_SIGNATURES + 3] if g not in chosen]
    if rest:
        params = lambda g: sum(h.n_params for h in g[0].shapes)      # noqa: E731
        simplest = min(rest, key=params)
        if params(simplest) < min(params(g) for g in chosen):
            chosen.append(simplest)
    return [c for g in chosen for c in g]


def description_length(c: Candidate, priors=None) -> float:
    """Image error in tile pixels, plus what the scene's parameters cost, plus (with a
    proposer's type probabilities per region) PRIOR_PIXELS per nat of each type's surprise:
    families that contain each other (a sphere is a round cone of equal radii, a cylinder a
    frustum) fit alike, and then the pixels cannot choose but the proposer can."""
    dl = c.err + MDL_PIXELS_PER_PARAM * sum(h.n_params for h in c.shapes)
    for h in c.shapes:
        p = (priors or {}).get(h.region)
        if p:
            dl -= PRIOR_PIXELS * math.log(max(p.get(h.index, 0.0), PRIOR_FLOOR))
    return dl


def prune(best: Candidate, ev, rep: Report) -> Candidate:
    """Drop shapes whose pixels are not worth their parameters (MDL), one at a time."""
    lam = MDL_PIXELS_PER_PARAM
    if not math.isfinite(best.err):
        ev([best])
    while len(best.shapes) > 1:
        cost = best.err + lam * sum(h.n_params for h in best.shapes)
        trials = []
        for i in range(len(best.shapes)):
            rest = [h.copy() for j, h in enumerate(best.shapes) if j != i]
            rest[0].op = Op.UNION
            trials.append(Candidate(rest, best.step))
        ev(trials)                      # pruning always finishes (it checks no clock)
        top = min(trials, key=lambda c: c.err + lam * sum(h.n_params for h in c.shapes))
        if top.err + lam * sum(h.n_params for h in top.shapes) <= cost:
            best = top
            rep.pruned += 1
        else:
            break
    return best


def _final_scene(shapes, camera, light, hsv) -> Scene:
    from .hypothesis import scene_of
    base = Scene(camera=camera, light=light)
    return scene_of(shapes, base, lambda k: hsv.get(k, (0, 0, 1)))
