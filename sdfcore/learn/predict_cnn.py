"""The baseline image-to-scene method: separate the object, frame it, multi-slot CNN, optional
soft-render refinement (kept for the side-by-side in the bench; ``predict`` dispatches).

``predict_image`` never raises for a bad image or missing weights: it returns an empty scene
and an info dict whose 'message' says what went wrong (only cancellation raises, as every job).
"""
from __future__ import annotations

import time

import numpy as np

from ..scene import Scene

LOW_CONFIDENCE = 0.5


def _fail(message: str, mask=None, **extra) -> tuple[Scene, dict]:
    info = {"confidence": 0.0, "mask": mask, "low_confidence": True, "message": message,
            "advice": "", "shapes": [], "silhouette": None, "timings": {}, "refined": False,
            "method": "cnn"}
    info.update(extra)
    return Scene(), info


def prepare(rgb: np.ndarray, alpha):
    """(framed crop, framed mask, window, descriptor, full mask, method) or a failure message."""
    from .segment import object_mask
    mask, method = object_mask(rgb, alpha)
    frac = mask.mean()
    if mask.sum() < 12:
        return f"no object found ({method}): the image looks like plain background"
    if frac > 0.97:
        return (f"the object could not be separated from the background ({method}): "
                "it covers the whole image")
    return (*framed(rgb, mask, method), mask, method)


def cnn_proposals(crop, desc, clusters=(), weights=None, max_shapes=None):
    """(scene, per-shape probabilities, model): the multi-slot CNN on a framed crop
    (``framing.frame``); raises FileNotFoundError / ValueError for missing or bad weights."""
    import torch
    from .decode import decode_fields
    from .model_io import load_model
    model, _meta = load_model(weights)
    with torch.no_grad():
        x = torch.from_numpy(np.ascontiguousarray(crop)).permute(2, 0, 1)[None].float()
        fields = model.split(model(x, torch.from_numpy(desc)[None]))
    scene, shape_info = decode_fields(fields, model.cfg.types, 0, max_shapes,
                                      centroid=model.cfg.pos_target == "centroid",
                                      hues=list(clusters))
    return scene, shape_info, model


def framed(rgb, mask, method):
    """The framed crop and descriptor the CNN reads: the object on the renderer's sky."""
    from . import framing
    if method != "render background":     # put the object on the renderer's sky, like training
        rgb = np.where(mask[..., None], rgb, framing.sky(*mask.shape))
    crop, cmask, window, desc = framing.frame(rgb, mask)
    return crop, cmask, window, desc


def predict_cnn(image_path_or_array, *, refine_seconds: float = 0, max_shapes=None,
                  progress=None, cancel=None, weights=None,
                  hue_count: bool = True, prune_to_hues: bool = True) -> tuple[Scene, dict]:
    """(Scene, info) with info: confidence 0..1, mask (the object mask used, HxW bool of the
    possibly downsampled image), low_confidence, message, shapes (per-shape probabilities),
    silhouette (the prediction's mask in the same frame), timings, segmentation, refined,
    hue_clusters. `hue_count`: the image's hue clusters (``hues``) are a lower bound on the
    shapes a flat-coloured object shows; fewer confident slots are topped up to it, and with
    `prune_to_hues` refinement does not prune below it."""
    from ..jobs import check, no_progress
    from .image_input import ImageInputError, load_image
    progress = progress or no_progress
    t0 = time.perf_counter()
    timings = {}
    progress(0.0, "reading image")
    try:
        rgb, alpha = load_image(image_path_or_array)
    except ImageInputError as e:
        return _fail(str(e))
    except Exception as e:  # noqa: BLE001 - any decoder failure is a bad image to the user
        return _fail(f"the image could not be read: {type(e).__name__}: {e}")
    check(cancel)
    progress(0.1, "separating the object")
    prep = prepare(rgb, alpha)
    if isinstance(prep, str):
        return _fail(prep, mask=np.zeros(rgb.shape[:2], bool))
    crop, cmask, window, desc, mask, method = prep
    clusters = []
    if hue_count:
        from .hues import hue_clusters
        clusters = hue_clusters(rgb, mask)
    timings["prepare"] = time.perf_counter() - t0
    check(cancel)
    progress(0.2, "running the CNN")
    t1 = time.perf_counter()
    try:
        scene, shape_info, model = cnn_proposals(crop, desc, clusters, weights, max_shapes)
    except (FileNotFoundError, ValueError) as e:
        return _fail(str(e), mask=mask)
    timings["cnn"] = time.perf_counter() - t1
    check(cancel)
    refined = False
    min_prune = len(clusters) if prune_to_hues else 1
    if refine_seconds and refine_seconds > 0:
        from .refine import refine_scene
        progress(0.3, "refining")
        t2 = time.perf_counter()
        scene, rep = refine_scene(scene, crop, cmask, window, mask.shape, refine_seconds,
                                  shape_info=shape_info, types=model.cfg.types,
                                  progress=lambda f, m: progress(0.3 + 0.6 * f, m), cancel=cancel,
                                  min_shapes=min_prune)
        timings["refine"] = time.perf_counter() - t2
        refined = rep.get("improved", False)
    progress(0.9, "checking the silhouette")
    from .decode import iou, silhouette_like
    sil = silhouette_like(scene, mask)
    sil_iou = iou(sil, mask)
    type_conf = float(np.mean([s["type_prob"] for s in shape_info])) if shape_info else 0.0
    confidence = float(np.clip(sil_iou * np.sqrt(type_conf), 0, 1))
    low = confidence < LOW_CONFIDENCE
    names = ", ".join(s.primitive.name for s in scene.shapes)
    if low:
        message = (f"Low confidence ({confidence:.2f}; silhouette overlap {sil_iou:.2f}): the "
                   f"scene ({names}) may be wrong. Try refinement, a plain background or a "
                   "rendered view.")
    else:
        message = f"Predicted {len(scene.shapes)} shape(s): {names}."
    timings["total"] = time.perf_counter() - t0
    progress(1.0, "done")
    return scene, {"confidence": confidence, "mask": mask, "low_confidence": low,
                   "message": message, "shapes": shape_info, "silhouette": sil,
                   "silhouette_iou": sil_iou, "timings": timings, "segmentation": method,
                   "window": tuple(float(v) for v in window), "refined": refined,
                   "hue_clusters": len(clusters), "method": "cnn", "advice": ""}
