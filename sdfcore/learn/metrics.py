"""Accuracy metrics between a predicted and a ground-truth scene.

Per-primitive: shapes are matched (Hungarian on position distance + colour distance); type
accuracy counts ground-truth shapes whose match has the right type. 3D: volumetric IoU on an
occupancy grid from the torch evaluator over both scenes' bounds, Chamfer-L1 between marching
cubes surfaces of the same grid. 2D: silhouette IoU from novel cameras, PSNR and SSIM of the
input view (SSIM: Gaussian window sigma 1.5, as torchmetrics' default).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..scene import Camera, Scene

GRID = 32
NOVEL_CAMERAS = (Camera(position=(-10.0, 5.0, -5.0)), Camera(position=(10.0, 4.0, 6.0)),
                 Camera(position=(0.5, 12.0, -1.0)))


def match_shapes(pred: Scene, gt: Scene):
    a, b = pred.visible_shapes(), gt.visible_shapes()
    if not a or not b:
        return [], a, b
    cost = np.array([[np.linalg.norm(np.subtract(p.position, g.position))
                      + 0.5 * np.abs(np.subtract(p.rgb, g.rgb)).sum() for g in b] for p in a])
    rows, cols = linear_sum_assignment(cost)
    return list(zip(rows, cols)), a, b


def type_accuracy(pred: Scene, gt: Scene) -> float:
    pairs, a, b = match_shapes(pred, gt)
    if not b:
        return math.nan
    return sum(a[r].index == b[c].index for r, c in pairs) / len(b)


def shown_type_accuracy(pred: Scene, gt: Scene, shown) -> float:
    """Type accuracy over the ground-truth shapes the image shows (``data.shape_visibility``),
    matched by the Hungarian assignment among those alone: a shape that leaves no trace in
    the image (a union inside another, a subtraction that misses) cannot be typed from it,
    and as a match target it could take a shown shape's partner."""
    import dataclasses
    keep = [s for s, v in zip(gt.visible_shapes(), shown) if v]
    if not keep:
        return math.nan
    pairs, a, b = match_shapes(pred, dataclasses.replace(gt, shapes=keep))
    return sum(a[r].index == b[c].index for r, c in pairs) / len(b)


def _bounds(*scenes):
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for sc in scenes:
        try:
            l, h = sc.world_bounds()
        except Exception:  # noqa: BLE001 - an empty prediction has no bounds
            continue
        lo, hi = np.minimum(lo, l), np.maximum(hi, h)
    if not np.all(np.isfinite(lo)):
        lo, hi = np.full(3, -4.0), np.full(3, 4.0)
    return np.clip(lo - 0.1, -8, 8), np.clip(hi + 0.1, -8, 8)


def occupancy(scene: Scene, lo, hi, n: int = GRID) -> np.ndarray:
    from ..evaluate import evaluate
    axes = [np.linspace(lo[i], hi[i], n) for i in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    if not scene.visible_shapes():
        return np.ones((n, n, n)) * 1e3
    d, _ = evaluate(scene, pts, with_colour=False)
    return d.reshape(n, n, n)


def _surface(d: np.ndarray, lo, hi, max_points: int = 3000, rng=None):
    from skimage.measure import marching_cubes
    if d.min() >= 0 or d.max() <= 0:
        return None
    n = d.shape[0]
    spacing = tuple((hi[i] - lo[i]) / (n - 1) for i in range(3))
    verts, _, _, _ = marching_cubes(d, 0.0, spacing=spacing)
    verts = verts + lo
    if len(verts) > max_points:
        rng = rng or np.random.default_rng(0)
        verts = verts[rng.choice(len(verts), max_points, replace=False)]
    return verts


def volume_metrics(pred: Scene, gt: Scene, n: int = GRID) -> dict:
    from scipy.spatial import cKDTree
    lo, hi = _bounds(pred, gt)
    dp, dg = occupancy(pred, lo, hi, n), occupancy(gt, lo, hi, n)
    ip, ig = dp < 0, dg < 0
    union = np.logical_or(ip, ig).sum()
    viou = float(np.logical_and(ip, ig).sum() / union) if union else math.nan
    sp, sg = _surface(dp, lo, hi), _surface(dg, lo, hi)
    if sp is None or sg is None:
        chamfer = math.nan
    else:
        chamfer = 0.5 * (cKDTree(sg).query(sp)[0].mean() + cKDTree(sp).query(sg)[0].mean())
    return {"vol_iou": viou, "chamfer_l1": float(chamfer)}


def in_camera_frame(scene: Scene, camera: Camera) -> Scene:
    """The scene moved rigidly so that `camera` sees it as the scene's own camera does (same
    image; the light turns with it). A prediction is made in the training camera's frame; one
    image cannot say where its camera stood in the world, so against a ground truth seen from
    another camera the prediction is compared in that camera's frame."""
    from ..scene import euler_from_matrix
    from ..scene import Light, euler_matrix
    def frame(cam):                  # camera-to-world rotation: columns right, up, forward
        f, r, u = cam.basis()
        return np.stack([r, u, f], 1)

    src, dst = scene.camera, camera
    m = frame(dst) @ frame(src).T
    cs, cd = np.asarray(src.position, float), np.asarray(dst.position, float)
    shapes = [s.copy(position=tuple(float(v) for v in cd + m @ (np.asarray(s.position, float) - cs)),
                     rotation=euler_from_matrix(m @ euler_matrix(s.rotation)))
              for s in scene.shapes]
    light = Light(direction=tuple(float(v) for v in m @ np.asarray(scene.light.direction, float)),
                  colour=scene.light.colour, ambient=scene.light.ambient)
    return Scene(shapes=shapes, camera=dst, light=light, settings=scene.settings, name=scene.name)


def with_camera(scene: Scene, camera: Camera) -> Scene:
    from .decode import dataset_look
    out = Scene(shapes=list(scene.shapes), camera=camera, light=scene.light,
                settings=scene.settings, name=scene.name)
    return dataset_look(out)


def novel_view_iou(preds: list[Scene], gts: list[Scene], res: int = 64) -> list[float]:
    from .decode import iou, silhouettes
    out = np.zeros((len(preds), len(NOVEL_CAMERAS)))
    for j, cam in enumerate(NOVEL_CAMERAS):
        sp = silhouettes([with_camera(s, cam) for s in preds], res, res)
        sg = silhouettes([with_camera(s, cam) for s in gts], res, res)
        for i in range(len(preds)):
            out[i, j] = iou(sp[i], sg[i]) if preds[i].shapes else 0.0
    return out.mean(1).tolist()


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)
    return float(10 * math.log10(255.0 ** 2 / mse)) if mse > 0 else 99.0


def ssim(a: np.ndarray, b: np.ndarray) -> float:
    from skimage.metrics import structural_similarity
    return float(structural_similarity(a, b, channel_axis=2, data_range=255,
                                       gaussian_weights=True, sigma=1.5,
                                       use_sample_covariance=False))
