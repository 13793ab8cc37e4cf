"""How much of the 3D error one image cannot resolve: size against distance.

Scaling a scene about the camera centre by s leaves its image unchanged (perspective
projection; the original look's directional light and flat colours do not change with it), so
no method that sees one image can tell s from 1 except through priors. ``scaled_iou(gt, s)`` is
the volumetric IoU of the ground truth with itself scaled by s: the best a perfect image fit
gets when its depth is off by that factor. ``depth_ratio`` measures a prediction's factor (mean
camera distance of the shapes' centroids, prediction over ground truth); the bench reports the
ground truth at the CNN's own factor per scene as the single-view ceiling of its depth guess.
"""
from __future__ import annotations

import numpy as np

from .metrics import GRID, _bounds


def centroid_distance(scene) -> float:
    from .encoding import mean_centroid_distance
    shapes = scene.visible_shapes()
    if not shapes:
        return float("nan")
    return mean_centroid_distance([s.index for s in shapes], [s.position for s in shapes],
                                  [s.rotation for s in shapes], [s.dims for s in shapes],
                                  scene.camera.position)


def depth_ratio(pred, gt) -> float:
    return centroid_distance(pred) / centroid_distance(gt)


def scaled_iou(gt, s: float, n: int = GRID) -> float:
    """Volumetric IoU of `gt` with `gt` scaled by `s` about its camera (same grid as the bench)."""
    from ..evaluate import evaluate
    if not np.isfinite(s) or s <= 0:
        return float("nan")
    c = np.asarray(gt.camera.position, float)
    lo, hi = _bounds(gt)
    lo2, hi2 = c + s * (lo - c), c + s * (hi - c)
    lo, hi = np.minimum(lo, np.minimum(lo2, hi2)), np.maximum(hi, np.maximum(lo2, hi2))
    axes = [np.linspace(lo[i], hi[i], n) for i in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    a = evaluate(gt, pts, with_colour=False)[0] < 0
    b = evaluate(gt, c + (pts - c) / s, with_colour=False)[0] < 0
    union = (a | b).sum()
    return float((a & b).sum() / union) if union else float("nan")
