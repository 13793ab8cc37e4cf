"""A differentiable silhouette and colour renderer on the torch evaluator (for refinement).

Rays through a window of the camera frame are sphere-traced a fixed number of steps without
gradient. The silhouette of a ray is read from the smallest distance along it, ``m``: for a
miss the tracer's closest approach (> 0), for a hit the deepest of a few samples behind the
surface (< 0), so ``m < 0`` is exactly the hard silhouette and ``sigmoid(-m / width)`` a soft
one whose edge is not shifted. One differentiable evaluation at each ray's ``m`` point gives
its gradient; ``m`` in units of the ray's pixel footprint makes the softness one value for
every scale. (The earlier ``sigmoid((2 tau - d) / tau)`` at the closest approach read 0.88 on
every hit, so covered pixels never stopped pulling, and its edge sat 2 tau outside the
surface: its loss was lowest for a rendered sphere and box 5% smaller than they are, and 40
Adam steps from the ground truth took the 128x128 silhouette IoU from 1.0 to 0.84 on average
over 12 held-out scenes; 0.93 with this one.)
Colour: the original look's Lambert shading (albedo x max(n . -light, 0)) at the surface
point, the normal from a tetrahedral finite difference, evaluated only where it is compared.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from ..evaluate import SceneTensors, evaluate_tensors

_TAPS = torch.tensor([[1.0, -1.0, -1.0], [-1.0, -1.0, 1.0], [-1.0, 1.0, -1.0], [1.0, 1.0, 1.0]])
# Behind a hit the deepest point is looked for at t_hit + span x 2^(-k/2), k = 0..INSIDE_SAMPLES-1
# (span: the window's side at that depth), so thin parts and thick bodies both get a sample.
INSIDE_SAMPLES = 16
NORMAL_STEP = 5e-3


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


def window_angle(camera, frame_hw, window) -> float:
    """The window's side as an angle (radians, small-angle): world size per unit of depth."""
    return window[2] / frame_hw[0] * 2 * math.tan(math.radians(camera.fov_y) / 2)


@dataclass
class SoftRender:
    m: torch.Tensor             # (N,) smallest distance along each ray (differentiable)
    t: torch.Tensor             # (N,) depth of the surface point (hits) / closest approach
    hit: torch.Tensor           # (N,) bool, the tracer converged on a surface
    colour: torch.Tensor | None  # (N, 3) shaded colour where `shade` was asked, else zeros

    def silhouette(self) -> torch.Tensor:
        """The hard silhouette (N,) bool."""
        return (self.m.detach() < 0) | self.hit


def ray_interval(st: SceneTensors, origins, dirs, far: float = 30.0):
    """(t_in, t_out) per ray: where it crosses the union of the shapes' local boxes (the
    primitive table's AABBs, grown by a smooth blend's bulge); t_in > t_out for a ray that
    misses them all. The march starts at t_in and ends at t_out: most of its work was the
    approach and the escape."""
    from ..scene import blend_reach, euler_matrix
    n = origins.shape[0]
    t_in = torch.full((n,), math.inf, dtype=torch.float64)
    t_out = torch.full((n,), -math.inf, dtype=torch.float64)
    o64, d64 = origins.double(), dirs.double()
    shapes = st.to_shapes()
    reach = blend_reach(shapes)
    for s in shapes:
        lo, hi = (np.asarray(v, float) for v in s.primitive.bounds(s.dims))
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            return torch.zeros(n, dtype=origins.dtype), torch.full((n,), far, dtype=origins.dtype)
        grow = 0.01 * float(np.max(hi - lo)) + reach + 1e-3
        rot = torch.as_tensor(euler_matrix(s.rotation), dtype=torch.float64)
        # local = R^T (p - pos): rows times R
        lo_ = o64 - torch.as_tensor(s.position, dtype=torch.float64)
        ol, dl = lo_ @ rot, d64 @ rot
        inv = 1.0 / torch.where(dl.abs() < 1e-12, torch.full_like(dl, 1e-12), dl)
        a = (torch.as_tensor(lo - grow) - ol) * inv
        b = (torch.as_tensor(hi + grow) - ol) * inv
        near = torch.minimum(a, b).amax(-1).clamp(min=0)
        farr = torch.maximum(a, b).amin(-1)
        crosses = near <= farr
        t_in = torch.where(crosses, torch.minimum(t_in, near), t_in)
        t_out = torch.where(crosses, torch.maximum(t_out, farr), t_out)
    return t_in.to(origins.dtype), t_out.clamp(max=far).to(origins.dtype)


def march(st: SceneTensors, origins, dirs, steps: int, far: float = 30.0):
    """(t of the closest approach, distance there, converged) per ray, no gradient; a ray
    that misses every box keeps its closest point to the shapes' mean position, unmarched.
    Every ray is evaluated every step (finished ones stand still): for the few thousand rays
    of a refinement window a call costs about the same for any count, and compacting the
    active set cost as much as the evaluations."""
    n = origins.shape[0]
    with torch.no_grad():
        t_in, t_out = ray_interval(st, origins, dirs, far)
        inside = t_in <= t_out
        centre = st.position.detach().mean(0).to(origins.dtype)
        t = torch.where(inside, t_in, ((centre - origins) * dirs).sum(-1).clamp(min=0))
        best_t = t.clone()
        best_d = torch.full((n,), float("inf"), dtype=origins.dtype)
        live = inside.clone()
        eps = 1e-3 * t_in.clamp(min=1.0)
        for k in range(steps):
            d, _ = evaluate_tensors(st, origins + dirs * t[:, None], with_colour=False)
            better = live & (d < best_d)
            best_d = torch.where(better, d, best_d)
            best_t = torch.where(better, t, best_t)
            t = torch.where(live, t + d.clamp(min=-0.5) * 0.9, t)
            # converged rays and rays out of their boxes need no more steps
            live = live & (d.abs() > eps) & (t < t_out)
            if k % 4 == 3 and not live.any():
                break
        hit = best_d < 2e-3 * torch.clamp(best_t, min=1.0)
    return best_t, best_d, hit


def _deepest(st, origins, dirs, best_t, best_d, hit, span_angle: float):
    """t of the smallest sampled distance along each ray (the closest approach for misses)."""
    t_m = best_t.clone()
    idx = torch.nonzero(hit).reshape(-1)
    if idx.numel() == 0:
        return t_m
    with torch.no_grad():
        th = best_t[idx]
        k = INSIDE_SAMPLES
        frac = torch.tensor([2.0 ** ((i - k + 1) / 2) for i in range(k)], dtype=th.dtype)
        ts = th[:, None] + (th * span_angle)[:, None] * frac[None, :]
        pts = origins[idx, None, :] + dirs[idx, None, :] * ts[..., None]
        d, _ = evaluate_tensors(st, pts.reshape(-1, 3), with_colour=False)
        dm, j = d.reshape(-1, k).min(1)
        t_m[idx] = torch.where(dm < best_d[idx], ts.gather(1, j[:, None])[:, 0], th)
    return t_m


def render_soft(st: SceneTensors, origins, dirs, light_dir, span_angle: float, steps: int = 24,
                shade=None) -> SoftRender:
    """The rays' smallest distances and, at the hits among `shade` (bool (N,), None: all),
    the shaded colour. `span_angle`: the window's side per unit depth (``window_angle``);
    pass light_dir None for no colour."""
    best_t, best_d, hit = march(st, origins, dirs, steps)
    t_m = _deepest(st, origins, dirs, best_t, best_d, hit, span_angle)
    m, _ = evaluate_tensors(st, origins + dirs * t_m[:, None], with_colour=False)
    if light_dir is None:
        return SoftRender(m, best_t, hit, None)
    colour = torch.zeros(origins.shape[0], 3, dtype=origins.dtype)
    idx = torch.nonzero(hit if shade is None else hit & shade).reshape(-1)
    if idx.numel():
        p = origins[idx] + dirs[idx] * best_t[idx, None]
        taps = _TAPS.to(p.dtype)
        d4, c4 = evaluate_tensors(st, (p[:, None, :] + taps[None] * NORMAL_STEP).reshape(-1, 3))
        normal = torch.nn.functional.normalize((taps[None] * d4.reshape(-1, 4, 1)).sum(1), dim=-1)
        tl = -torch.nn.functional.normalize(torch.as_tensor(light_dir, dtype=p.dtype), dim=0)
        lambert = (normal * tl).sum(-1).clamp(min=0.0)
        colour = colour.index_copy(0, idx, c4.reshape(-1, 4, 3).mean(1) * lambert[:, None])
    return SoftRender(m, best_t, hit, colour)
