"""How much of the 3D error one image cannot resolve: size against distance.

Scaling a scene about the camera centre by s leaves its image unchanged (perspective
projection; the original look's directional light and flat colours do not change with it), so
no method that sees one image can tell s from 1 except through priors. ``scaled_iou(gt, s)`` is
the volumetric IoU of the ground truth with itself scaled by s: the best a perfect image fit
gets when its depth is off by that factor. ``depth_ratio`` measures a prediction's factor (mean
camera distance of the shapes' centroids, prediction over ground truth); the bench reports the
ground truth at the CNN's own factor per scene as the single-view ceiling of its depth guess.

What can still tell s is the distribution the scenes come from. The generator draws each
shape's centroid uniformly in the cube [-1, 1]^3 and each length uniformly in its type's range,
independently, so for the n numbers that scale with s (3 per centroid plus the length dims) the
posterior of s given the image is

    p(s | image) ~ s^(n-1) * prod_constraints 1[lo <= s * v <= hi]

(s^(n-1): the Jacobian of writing those n numbers as s times their image-fixed direction).
``prior_scale`` is its median, the factor minimising the expected |s - s_true|. Given the
ground truth's own image-fixed parameters it is the best depth any single-view method can
guess for this distribution, so ``scaled_iou(gt, prior_scale(gt))`` is the vol IoU ceiling of
a perfect image fit (the bench's "single-view ceiling"). Applied to fitted scenes it did not
help (their lengths are too far off; docs/model_card.md, "Depth"), so prediction keeps the
CNN's depth. The constraints are soft (Gaussian fall-off of width ``softness`` in log s).
"""
from __future__ import annotations


import numpy as np

from .. import primitives as prims
from ..scene import Scene
from .metrics import GRID, _bounds

CUBE = 1.0            # the generator's centroid cube half-side (DatasetOptions.vary_position)
SOFTNESS = 0.01       # width in log s of a constraint's fall-off outside its range
SPAN = 0.4            # searched log-scale range either side of the scene as given
STEPS = 801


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
    return scaled_pair_iou(gt, gt, s, n)


def scaled_pair_iou(pred, gt, s: float, n: int = GRID) -> float:
    """Volumetric IoU of `pred` scaled by `s` about the camera against `gt`, on a grid over
    both (the bench's grid size; the scaling is applied to the sample points, so it is exact
    for every primitive, also those with a built-in size)."""
    from ..evaluate import evaluate
    if not np.isfinite(s) or s <= 0:
        return float("nan")
    if not pred.visible_shapes():
        return 0.0
    c = np.asarray(gt.camera.position, float)
    lo, hi = _bounds(gt)
    plo, phi = _bounds(pred)
    lo2, hi2 = c + s * (plo - c), c + s * (phi - c)
    lo, hi = np.minimum(lo, np.minimum(lo2, hi2)), np.maximum(hi, np.maximum(lo2, hi2))
    axes = [np.linspace(lo[i], hi[i], n) for i in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    a = evaluate(gt, pts, with_colour=False)[0] < 0
    b = evaluate(pred, c + (pts - c) / s, with_colour=False)[0] < 0
    union = (a | b).sum()
    return float((a & b).sum() / union) if union else float("nan")


def true_depth_iou(pred, gt) -> float:
    """Vol IoU of the prediction moved along the view rays to the ground truth's mean centroid
    distance: the fit's 3D quality with the one thing one image cannot tell taken out."""
    if not pred.visible_shapes():
        return 0.0
    return scaled_pair_iou(pred, gt, 1.0 / depth_ratio(pred, gt))


def scalable(scene: Scene) -> bool:
    """Whether scaling the scene about the camera keeps its image (no built-in sizes)."""
    return not any(s.primitive.fixed_size for s in scene.visible_shapes())


def length_slots(index: int) -> list:
    """The slots of a type whose generator range scales with the scene (lengths with a range,
    not slopes or fixed values)."""
    return [sl for sl in prims.get(index).slots
            if sl.gen is not None and sl.length and min(sl.gen) != max(sl.gen)]


def log_posterior(scene: Scene, log_s: np.ndarray, softness: float = SOFTNESS) -> np.ndarray:
    """log p(s | image) up to a constant, on the grid `log_s`, for `scene` as the image-fixed
    parameters (s = 1 is the scene as given)."""
    from ..dataset.sampling import centroid
    cam = np.asarray(scene.camera.position, float)
    s = np.exp(log_s)
    logp = np.zeros_like(log_s)
    n = 0

    def interval(lo_s, hi_s):
        """Soft indicator of lo_s <= s <= hi_s, in log space."""
        nonlocal logp
        lo_l = np.log(max(lo_s, 1e-9))
        hi_l = np.log(hi_s) if np.isfinite(hi_s) and hi_s > 0 else np.inf
        below = np.maximum(lo_l - log_s, 0.0)
        above = np.maximum(log_s - hi_l, 0.0)
        logp -= 0.5 * ((below + above) / softness) ** 2

    for sh in scene.visible_shapes():
        rel = centroid(sh.index, sh.position, sh.rotation, sh.dims) - cam
        for axis in range(3):           # cam + s * rel within [-CUBE, CUBE] on this axis
            n += 1
            if abs(rel[axis]) < 1e-9:
                continue
            a = (-CUBE - cam[axis]) / rel[axis]
            b = (CUBE - cam[axis]) / rel[axis]
            lo_s, hi_s = min(a, b), max(a, b)
            if hi_s <= 0:               # the cube lies behind the camera on this axis
                logp -= 1e3
                continue
            interval(max(lo_s, 1e-9), hi_s)
        for sl in length_slots(sh.index):
            v = float(sh.dims[sl.index])
            n += 1
            if abs(v) < 1e-9:
                continue
            g0, g1 = sorted(sl.gen)
            a, b = sorted((g0 / v, g1 / v))
            if b <= 0:
                continue
            interval(max(a, 1e-9), b)
    return logp + (n - 1) * np.log(s) if n else logp


def prior_scale(scene: Scene, softness: float = SOFTNESS) -> float:
    """The posterior median of the scale about the camera (1.0 when the scene is empty or has
    a shape of built-in size, whose image already tells the scale)."""
    if not scene.visible_shapes() or not scalable(scene):
        return 1.0
    log_s = np.linspace(-SPAN, SPAN, STEPS)
    lp = log_posterior(scene, log_s, softness)
    w = np.exp(lp - lp.max())
    cdf = np.cumsum(w)
    return float(np.exp(log_s[np.searchsorted(cdf, 0.5 * cdf[-1])]))


def scale_about_camera(scene: Scene, s: float) -> Scene:
    """The scene scaled by `s` about its camera centre: the same image, s times as far."""
    cam = np.asarray(scene.camera.position, float)
    shapes = []
    for sh in scene.shapes:
        dims = list(sh.dims)
        for sl in prims.get(sh.index).slots:
            if sl.length:
                dims[sl.index] = float(dims[sl.index]) * s
        pos = cam + s * (np.asarray(sh.position, float) - cam)
        shapes.append(sh.copy(position=tuple(float(v) for v in pos), dims=tuple(dims)))
    return Scene(shapes=shapes, camera=scene.camera, light=scene.light, settings=scene.settings,
                 name=scene.name)

