"""A differentiable silhouette and colour renderer on the torch evaluator (for refinement).

Rays through a window of the camera frame are sphere-traced a fixed number of steps without
gradient; each ray keeps its closest approach. One differentiable evaluation there gives the
soft silhouette ``sigmoid((2 tau - d) / tau)`` (a hit reads ~0.88, a near miss fades out) and,
from a tetrahedral finite difference of the same distance, a normal for the original look's
Lambert shading (albedo x max(n . -light, 0)). Gradients reach every continuous parameter.
"""
from __future__ import annotations

import math

import numpy as np
import torch

from ..evaluate import SceneTensors, evaluate_tensors

_TAPS = torch.tensor([[1.0, -1.0, -1.0], [-1.0, -1.0, 1.0], [-1.0, 1.0, -1.0], [1.0, 1.0, 1.0]])


def window_rays(camera, frame_hw, window, res: int, dtype=torch.float32):
    """Origins and unit directions (res*res, 3) through the window (x0, y0, side) of a
    frame of frame_hw (height, width) pixels, row 0 at the top, like Camera.rays."""
    h, w = frame_hw
    x0, y0, side = window
    f, r, u = (np.asarray(v, float) for v in camera.basis())
    t = math.tan(math.radians(camera.fov_y) / 2)
    px = x0 + (np.arange(res) + 0.5) / res * side
    py = y0 + (np.arange(res) + 0.5) / res * side
    xs = (px / w * 2 - 1) * t * w / h
    ys = (1 - py / h * 2) * t
    d = f + xs[None, :, None] * r + ys[:, None, None] * u
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    o = np.broadcast_to(np.asarray(camera.position, float), d.shape)
    return (torch.tensor(o.reshape(-1, 3), dtype=dtype), torch.tensor(d.reshape(-1, 3), dtype=dtype))


def render_soft(st: SceneTensors, origins, dirs, light_dir, steps: int = 40, tau: float = 0.03,
                far: float = 30.0, shade: bool = True):
    """(silhouette (N,), shaded colour (N, 3) or None, hard hit mask (N,) bool)."""
    n = origins.shape[0]
    with torch.no_grad():
        t = torch.zeros(n, dtype=origins.dtype)
        best_t = torch.zeros(n, dtype=origins.dtype)
        best_d = torch.full((n,), float("inf"), dtype=origins.dtype)
        active = torch.arange(n)
        for _ in range(steps):
            if active.numel() == 0:
                break
            ta = t[active]
            d, _ = evaluate_tensors(st, origins[active] + dirs[active] * ta[:, None], with_colour=False)
            better = d < best_d[active]
            best_d[active] = torch.where(better, d, best_d[active])
            best_t[active] = torch.where(better, ta, best_t[active])
            ta = torch.clamp(ta + d.clamp(min=-0.5) * 0.9, 0.0, far)
            t[active] = ta
            # converged rays and escaped rays need no more steps
            active = active[(d.abs() > 1e-3 * torch.clamp(ta, min=1.0)) & (ta < far)]
        hit = best_d < 2e-3 * torch.clamp(best_t, min=1.0)
    p = origins + dirs * best_t[:, None]
    d, rgb = evaluate_tensors(st, p, with_colour=shade)
    sil = torch.sigmoid((2 * tau - d) / tau)
    if not shade:
        return sil, None, hit
    h = 5e-3
    taps = _TAPS.to(p.dtype)
    nsum = 0.0
    for k in range(4):
        dk, _ = evaluate_tensors(st, p + taps[k] * h, with_colour=False)
        nsum = nsum + taps[k] * dk[:, None]
    normal = torch.nn.functional.normalize(nsum, dim=-1)
    tl = -torch.nn.functional.normalize(torch.as_tensor(light_dir, dtype=p.dtype), dim=0)
    lambert = (normal * tl).sum(-1).clamp(min=0.0)
    return sil, rgb * lambert[:, None], hit
