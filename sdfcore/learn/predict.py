"""One image -> a scene. The default method explains the image (``explain``): decompose it into
the object and its colour regions, propose shapes, render and compare with the real GLSL, keep
the simplest scene that explains it. ``method="cnn"`` is the multi-slot CNN with soft-render
refinement (``predict_cnn``), kept as the bench's baseline.

``predict_image`` never raises for a bad image or missing weights: it returns an empty scene and
an info dict whose 'message' says what went wrong (only cancellation raises, as every job).
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..scene import Camera, Light
from .predict_cnn import LOW_CONFIDENCE, _fail, predict_cnn, prepare  # noqa: F401 (re-exported)

METHODS = ("explain", "cnn")
MIN_PHOTO_OBJECT = 0.003      # of a photo's frame: smaller segments are specks of clutter
FINAL_CHECK_S = 0.02           # the silhouette check at the end, at most 256 pixels a side


def predict_image(image_path_or_array, *, refine_seconds: float = 0.5, method: str = "explain",
                  max_shapes=None, progress=None, cancel=None, stop=None, on_update=None,
                  weights=None, cnn_seeds: bool = True, seed: int = 0, renders=None,
                  part_priors: bool = True, **cnn_options):
    """(Scene, info). `refine_seconds`: the search budget after the proposals (0: proposals
    only; math.inf: until `stop` is set). `stop` (anything with is_set()): finish now with
    the best scene so far; `cancel`: abandon (raises ``jobs.Cancelled``). `on_update(scene)`
    is called from this thread with each better scene. info: confidence 0..1, low_confidence,
    message, advice (what the user can do in the editor), mask (the object mask used),
    silhouette (the prediction's mask, same frame), timings (seconds per stage, 'total'),
    segmentation, regions, method. `renders` (explain only): count the budget in hypothesis
    renders instead of seconds (refine_seconds / renders each): the same result on any
    machine and load, for tests and side-by-side comparisons."""
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; one of {', '.join(METHODS)}")
    if method == "cnn":
        budget = refine_seconds if math.isfinite(refine_seconds) else 5.0
        scene, info = predict_cnn(image_path_or_array, refine_seconds=budget,
                                  max_shapes=max_shapes, progress=progress, cancel=cancel,
                                  weights=weights, **cnn_options)
        if on_update is not None and scene.shapes:
            on_update(scene)
        return scene, info
    return predict_explain(image_path_or_array, refine_seconds=refine_seconds,
                           max_shapes=max_shapes, progress=progress, cancel=cancel, stop=stop,
                           on_update=on_update, weights=weights, cnn_seeds=cnn_seeds, seed=seed,
                           renders=renders, part_priors=part_priors)


def _read(image_path_or_array):
    from .image_input import ImageInputError, load_image
    try:
        return load_image(image_path_or_array)
    except ImageInputError as e:
        return str(e)
    except Exception as e:  # noqa: BLE001 - any decoder failure is a bad image to the user
        return f"the image could not be read: {type(e).__name__}: {e}"


def cnn_seed_shapes(rgb, mask, method, dec, weights=None, top: int = 3) -> tuple[dict, dict]:
    """The multi-slot CNN's reading as starts: ({region: [ShapeHyp]}, {region: {type: prob}}).
    Each CNN shape goes to the region of nearest hue; its pose also seeds its `top` likeliest
    types (sized to the region later), and those types' probabilities weigh the search's starts."""
    from .explain.hypothesis import from_shape
    from .hues import HueCluster, hue_distance
    from .predict_cnn import cnn_proposals, framed
    crop, _cmask, _window, desc = framed(rgb, mask, method)
    clusters = [HueCluster(r.hsv[0] * 360.0, r.pixels / max(1, mask.sum()))
                for r in dec.regions] if dec.flat else []
    scene, info, model = cnn_proposals(crop, desc, clusters, weights)
    seeds: dict = {}
    priors: dict = {}
    if not scene.shapes or not dec.regions:
        return seeds, priors
    for s, si in zip(scene.shapes, info):
        h = s.hsv[0] * 360.0
        r = min(dec.regions, key=lambda r: hue_distance(r.hsv[0] * 360.0, h))
        hyp = from_shape(s, scene.camera, r.label)
        seeds.setdefault(r.label, []).append(hyp)
        probs = np.asarray(si["type_probs"], float)
        prior = priors.setdefault(r.label, {})
        for j in np.argsort(-probs)[:top]:
            t = int(model.cfg.types[j])
            prior[t] = max(prior.get(t, 0.0), float(probs[j]))
            if t != hyp.index:
                seeds[r.label].append(hyp.copy(index=t, dims=np.zeros(0)))   # sized later
    return seeds, priors


# of the multi-slot CNN's top types, mixed into a part's prior: the CNN was trained on whole
# scenes and reads one shape best (a single region), the part network reads a region among others
CNN_PRIOR_WEIGHT = 0.2
CNN_PRIOR_WEIGHT_ONE = 0.7


def _part_priors(dec) -> dict:
    from .explain.part_model import region_priors
    try:
        return region_priors(dec)
    except (FileNotFoundError, ValueError):
        return {}      # no part weights: the CNN's priors (or none) alone


def merge_priors(parts: dict, cnn: dict) -> dict:
    """Per region, the part network's distribution with CNN_PRIOR_WEIGHT (one region:
    CNN_PRIOR_WEIGHT_ONE) of the CNN's top types mixed in, renormalised over those."""
    out = {k: dict(v) for k, v in cnn.items()}
    weight = CNN_PRIOR_WEIGHT_ONE if len(parts) == 1 else CNN_PRIOR_WEIGHT
    for k, dist in parts.items():
        extra = cnn.get(k, {})
        total = sum(extra.values())
        w = weight if total > 0 else 0.0
        out[k] = {t: (1 - w) * p + w * extra.get(t, 0.0) / max(total, 1e-9)
                  for t, p in dist.items()}
    return out


def predict_explain(image_path_or_array, *, refine_seconds=2.0, max_shapes=None, progress=None,
                    cancel=None, stop=None, on_update=None, weights=None, cnn_seeds=True,
                    seed=0, camera=None, light=None, renders=None, part_priors=True):
    from ..dataset.sampling import ORIGINAL_LIGHT
    from ..jobs import check, no_progress
    from .explain.decompose import decompose_image
    from .explain.pipeline import explain
    progress = progress or no_progress
    t0 = time.perf_counter()
    timings = {}
    progress(0.0, "reading image")
    read = _read(image_path_or_array)
    if isinstance(read, str):
        return _explain_fail(read)
    rgb, alpha = read
    check(cancel)
    progress(0.05, "separating the object")
    from .segment import object_mask
    mask, method = object_mask(rgb, alpha)
    photo = method not in ("alpha", "render background")
    if mask.sum() < 12 or (photo and mask.mean() < MIN_PHOTO_OBJECT):
        return _explain_fail(f"no object found ({method}): the image looks like plain "
                             "background" + (", or the object fills the frame or touches every "
                                             "edge" if photo else ""), mask=mask)
    if mask.mean() > 0.97:
        return _explain_fail(f"the object could not be separated from the background ({method}):"
                             " it covers the whole image", mask=mask)
    dec = decompose_image(rgb, mask, method)
    timings["decompose"] = time.perf_counter() - t0
    camera = camera or Camera()
    light = light or Light(direction=ORIGINAL_LIGHT)
    seeds, priors = {}, {}
    if cnn_seeds:
        progress(0.1, "proposing shapes")
        t1 = time.perf_counter()
        try:
            seeds, priors = cnn_seed_shapes(rgb, mask, method, dec, weights)
        except (FileNotFoundError, ValueError):
            seeds, priors = {}, {}   # no weights: the render-and-compare starts alone work
        timings["cnn"] = time.perf_counter() - t1
    if part_priors:
        t1 = time.perf_counter()
        priors = merge_priors(_part_priors(dec), priors)
        timings["parts"] = time.perf_counter() - t1
    check(cancel)
    progress(0.15, "explaining the image")
    t2 = time.perf_counter()
    # the budget counts from the image's arrival: the search gets what reading, separating and
    # proposing left of it, less the final check's time
    budget = refine_seconds
    if math.isfinite(budget) and budget > 0 and not renders:
        budget = max(0.0, budget - (time.perf_counter() - t0) - FINAL_CHECK_S)
    scene, rep = explain(dec, camera, light, budget, seeds=seeds, priors=priors, renders=renders,
                         rng=np.random.default_rng(seed), cancel=cancel, stop=stop,
                         on_update=on_update,
                         progress=lambda f, m: progress(0.15 + 0.75 * f, m))
    timings["search"] = time.perf_counter() - t2
    if max_shapes is not None and len(scene.shapes) > max_shapes:
        scene.shapes = scene.shapes[:max(1, int(max_shapes))]
    progress(0.92, "checking the silhouette")
    from .decode import iou, silhouette_like
    from .explain.decompose import HIDDEN
    sil = silhouette_like(scene, mask)
    seen = dec.labels != HIDDEN                 # an occluder's pixels say nothing either way
    sil_iou = iou(sil & seen, mask & seen)
    explained = 1.0 - min(1.0, rep.err / max(1, rep.object_pixels)) if scene.shapes else 0.0
    confidence = float(np.clip(min(sil_iou, explained), 0, 1))
    low = confidence < LOW_CONFIDENCE
    names = ", ".join(s.primitive.name for s in scene.shapes)
    advice = _advice(low, sil_iou, dec, refine_seconds, method)
    message = (f"Explained by {len(scene.shapes)} shape(s): {names} (silhouette overlap "
               f"{sil_iou:.2f}, {len(dec.regions)} colour region(s)).")
    if low:
        message = f"Low confidence ({confidence:.2f}). " + message + " " + advice
    timings["total"] = time.perf_counter() - t0
    progress(1.0, "done")
    return scene, {"confidence": confidence, "mask": mask, "low_confidence": low,
                   "message": message, "advice": advice, "shapes": [], "silhouette": sil,
                   "silhouette_iou": sil_iou, "timings": timings, "segmentation": method,
                   "regions": len(dec.regions), "hue_clusters": len(dec.regions),
                   "refined": refine_seconds > 0, "method": "explain", "look": rep.look,
                   "renders": rep.renders, "pruned": rep.pruned}


def _advice(low: bool, sil_iou: float, dec, budget: float, method: str) -> str:
    if not low:
        return ""
    tips = []
    if budget < 2:
        tips.append("run Load image again with a longer refinement (2 s or 'until I stop it')")
    if not dec.flat:
        tips.append("the object was separated by colour statistics (" + method + "): a picture "
                    "on a plain background, or one with transparency, separates exactly")
    if sil_iou < 0.8:
        tips.append("select the shape in the outliner and adjust its size and rotation in the "
                    "inspector, or add the missing part with Add shape")
    return "Try: " + "; ".join(tips) + "." if tips else ""


def _explain_fail(message, mask=None):
    scene, info = _fail(message, mask=mask)
    info["method"] = "explain"
    info["advice"] = ("Use a picture of one object on a plain or transparent background, "
                      "or open a rendered view (File > Render image).")
    return scene, info
