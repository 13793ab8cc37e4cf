"""Baseline: a tiny NeRF on the CPU, given 1, 4 or 40 posed views (more input than the CNN's one).

As in the first paper's first section and the PyTorch3D tutorial: an MLP (positional encoding,
4 x 64) of density and colour, volume rendered with stratified samples, trained with a Huber
colour loss plus a silhouette loss on the accumulated opacity. Sized for a 2-core CPU: 32x32
views, 24 samples per ray, a fixed iteration count. For the 3D metrics the density is
thresholded on the same occupancy grid as the scenes; novel views threshold the opacity.
"""
from __future__ import annotations

import math
import time

import numpy as np
import torch
import torch.nn.functional as F

from ..scene import Camera

VIEW_RES = 32
SAMPLES = 24
ITERS = 200
RAYS = 512
L_FREQ = 5


def fibonacci_cameras(n: int, distance: float, first: Camera) -> list[Camera]:
    cams = [first]
    golden = math.pi * (3 - math.sqrt(5))
    for i in range(n - 1):
        y = 1 - 2 * (i + 0.5) / max(n - 1, 1)
        r = math.sqrt(max(0.0, 1 - y * y))
        a = golden * i
        cams.append(Camera(position=(distance * r * math.cos(a), distance * y + 1e-3,
                                     distance * r * math.sin(a))))
    return cams[:n]


class TinyNeRF(torch.nn.Module):
    def __init__(self, hidden=64):
        super().__init__()
        d_in = 3 + 3 * 2 * L_FREQ
        self.net = torch.nn.Sequential(torch.nn.Linear(d_in, hidden), torch.nn.ReLU(),
                                       torch.nn.Linear(hidden, hidden), torch.nn.ReLU(),
                                       torch.nn.Linear(hidden, hidden), torch.nn.ReLU(),
                                       torch.nn.Linear(hidden, 4))

    def forward(self, x):
        x = x / 4.0
        enc = [x] + [f(x * (2 ** k) * math.pi) for k in range(L_FREQ) for f in (torch.sin, torch.cos)]
        out = self.net(torch.cat(enc, -1))
        return F.softplus(out[..., 0] - 1.0), torch.sigmoid(out[..., 1:])


def render_rays(model, o, d, near, far, train=True):
    t = torch.linspace(0, 1, SAMPLES)
    t = near + (far - near) * t
    if train:
        t = t + torch.rand(o.shape[0], SAMPLES) * (far - near) / SAMPLES
    else:
        t = t.expand(o.shape[0], SAMPLES)
    pts = o[:, None] + d[:, None] * t[..., None]
    sigma, rgb = model(pts)
    # the last sample's interval is a regular one: an infinite one would make every ray opaque
    delta = torch.cat([t[:, 1:] - t[:, :-1], torch.full_like(t[:, :1], (far - near) / SAMPLES)], 1)
    alpha = 1 - torch.exp(-sigma * delta)
    trans = torch.cumprod(torch.cat([torch.ones_like(alpha[:, :1]), 1 - alpha + 1e-10], 1), 1)[:, :-1]
    w = alpha * trans
    acc = w.sum(1)
    col = (w[..., None] * rgb).sum(1) + (1 - acc[:, None])      # white-ish sky background
    return col, acc


def _rays(cam: Camera, res: int):
    o, d = cam.rays(res, res)
    return torch.tensor(o.reshape(-1, 3), dtype=torch.float32), torch.tensor(d.reshape(-1, 3), dtype=torch.float32)


def fit(scene, views: int, iters: int = ITERS, seed: int = 0):
    """(model, seconds, near, far) trained on `views` renders of the scene."""
    from .decode import renders
    from .metrics import with_camera
    torch.manual_seed(seed)
    dist = float(np.linalg.norm(scene.camera.position))
    cams = fibonacci_cameras(views, dist, scene.camera)
    scenes = [with_camera(scene, c) for c in cams]
    col, mask = renders(scenes, VIEW_RES, VIEW_RES)
    t0 = time.perf_counter()
    os_, ds_ = zip(*[_rays(c, VIEW_RES) for c in cams])
    o, d = torch.cat(os_), torch.cat(ds_)
    target = torch.tensor(col.reshape(-1, 3), dtype=torch.float32) / 255.0
    sil = torch.tensor(mask.reshape(-1), dtype=torch.float32)
    bg = torch.ones(3)
    target = torch.where(sil[:, None] > 0.5, target, bg)            # sky -> the NeRF's white
    near, far = dist - 6.0, dist + 6.0
    model = TinyNeRF()
    opt = torch.optim.Adam(model.parameters(), lr=5e-3)
    for _ in range(iters):
        idx = torch.randint(0, o.shape[0], (RAYS,))
        c, a = render_rays(model, o[idx], d[idx], near, far)
        loss = F.huber_loss(c, target[idx], delta=0.1) + F.binary_cross_entropy(
            a.clamp(1e-4, 1 - 1e-4), sil[idx])
        opt.zero_grad()
        loss.backward()
        opt.step()
    return model, time.perf_counter() - t0, near, far


def nerf_rows(scenes, view_counts=(1, 4, 40)) -> dict:
    """Per view count: mean vol IoU, novel-view silhouette IoU, time (training), n."""
    from .decode import iou, silhouettes
    from .metrics import GRID, NOVEL_CAMERAS, _bounds, occupancy, with_camera
    out = {}
    for views in view_counts:
        vols, novels, times = [], [], []
        for k, scene in enumerate(scenes):
            model, secs, near, far = fit(scene, views, seed=k)
            times.append(secs)
            lo, hi = _bounds(scene)
            lo, hi = lo - 0.5, hi + 0.5
            axes = [np.linspace(lo[i], hi[i], GRID) for i in range(3)]
            pts = torch.tensor(np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3),
                               dtype=torch.float32)
            with torch.no_grad():
                sigma, _ = model(pts)
            # density threshold: a sample interval would be more opaque than not; a surface
            # shell is then filled (the inside of an opaque object is unconstrained by views)
            from scipy import ndimage
            occ_n = (1 - torch.exp(-sigma * (far - near) / SAMPLES)).numpy() > 0.5
            occ_g = occupancy(scene, lo, hi) < 0
            occ_n = ndimage.binary_fill_holes(occ_n.reshape(occ_g.shape))
            union = np.logical_or(occ_n, occ_g).sum()
            vols.append(float(np.logical_and(occ_n, occ_g).sum() / union) if union else 0.0)
            ious = []
            for cam in NOVEL_CAMERAS:
                gt = silhouettes([with_camera(scene, cam)], 64, 64)[0]
                o, d = _rays(cam, 64)
                with torch.no_grad():
                    _, a = render_rays(model, o, d, near, far, train=False)
                ious.append(iou(a.reshape(64, 64).numpy() > 0.5, gt))
            novels.append(float(np.mean(ious)))
        out[views] = {"n": len(scenes), "vol_iou": float(np.mean(vols)),
                      "novel_iou": float(np.mean(novels)), "time_median": float(np.median(times)),
                      "time_p90": float(np.percentile(times, 90))}
    return out
