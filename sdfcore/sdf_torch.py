"""The torch twin of shaders/primitives.glsl and shaders/ops.glsl.

One function per primitive and per operation, with the GLSL name. ``p`` is an (N, 3) tensor of
points in the primitive's local frame; every slot argument is a tensor broadcastable to (N,)
(a 0-d tensor for one shape, (N,) when shapes are batched). Formulas follow the GLSL line for
line so that tests/test_parity.py can hold them to 1e-4; keep them that way when editing.
The functions are differentiable wherever the GLSL is smooth.
"""
from __future__ import annotations

import torch

Tensor = torch.Tensor


# --- GLSL built-ins, spelled as in GLSL so the formulas read the same -------------------------

def length(v: Tensor) -> Tensor:
    # sqrt of a clamped sum keeps the gradient finite at the origin (GLSL has no gradient).
    return torch.sqrt(torch.clamp((v * v).sum(-1), min=1e-30))


def dot(a: Tensor, b: Tensor) -> Tensor:
    return (a * b).sum(-1)


def dot2(v: Tensor) -> Tensor:
    return (v * v).sum(-1)


def ndot(a: Tensor, b: Tensor) -> Tensor:
    return a[..., 0] * b[..., 0] - a[..., 1] * b[..., 1]


def clamp(x: Tensor, lo, hi) -> Tensor:
    return torch.minimum(torch.maximum(x, torch.as_tensor(lo, dtype=x.dtype)),
                         torch.as_tensor(hi, dtype=x.dtype))


def mix(a: Tensor, b: Tensor, t: Tensor) -> Tensor:
    return a + (b - a) * t


def vec2(x, y) -> Tensor:
    x, y = torch.broadcast_tensors(torch.as_tensor(x), torch.as_tensor(y))
    return torch.stack([x, y], -1)


def vec3(x, y, z) -> Tensor:
    x, y, z = torch.broadcast_tensors(torch.as_tensor(x), torch.as_tensor(y), torch.as_tensor(z))
    return torch.stack([x, y, z], -1)


def maxv(v: Tensor, s: float) -> Tensor:
    """GLSL max(vecN, float)."""
    return torch.clamp(v, min=s)


def minv(v: Tensor, s: float) -> Tensor:
    """GLSL min(vecN, float)."""
    return torch.clamp(v, max=s)


def sign(x: Tensor) -> Tensor:
    return torch.sign(x)


def xz(p: Tensor) -> Tensor:
    return p[..., [0, 2]]


def xy(p: Tensor) -> Tensor:
    return p[..., [0, 1]]


def _s(x: Tensor) -> Tensor:
    """A slot argument as a column that broadcasts against (N, k) vectors."""
    return x.unsqueeze(-1) if x.dim() > 0 else x


# --- primitives ------------------------------------------------------------------------------

def sdCylinder(p: Tensor, r: Tensor, h: Tensor) -> Tensor:
    d = torch.abs(vec2(length(xz(p)), p[..., 1])) - vec2(r, h)
    return torch.clamp(torch.maximum(d[..., 0], d[..., 1]), max=0.0) + length(maxv(d, 0.0))


def sdCappedCone(p: Tensor, h: Tensor, r1: Tensor, r2: Tensor) -> Tensor:
    q = vec2(length(xz(p)), p[..., 1])
    k1 = vec2(r2, h)
    k2 = vec2(r2 - r1, 2.0 * h)
    qx, qy = q[..., 0], q[..., 1]
    ca = vec2(qx - torch.minimum(qx, torch.where(qy < 0.0, r1, r2)), torch.abs(qy) - h)
    cb = q - k1 + k2 * _s(clamp(dot(k1 - q, k2) / dot2(k2), 0.0, 1.0))
    s = torch.where((cb[..., 0] < 0.0) & (ca[..., 1] < 0.0), -1.0, 1.0).to(p.dtype)
    return s * torch.sqrt(torch.clamp(torch.minimum(dot2(ca), dot2(cb)), min=1e-30))


def sdSphere(p: Tensor, r: Tensor) -> Tensor:
    return length(p) - r


def sdBox(p: Tensor, s: Tensor) -> Tensor:
    q = torch.abs(p) - _s(s)
    return length(maxv(q, 0.0)) + torch.clamp(q.max(-1).values, max=0.0)


# --- operations ------------------------------------------------------------------------------
# Each returns (distance, t), t being the new shape's colour weight; see shaders/ops.glsl.

def _hard_or_smooth(hard_d, hard_t, smooth_d, smooth_t, k):
    hard = k <= 0.0
    return torch.where(hard, hard_d, smooth_d), torch.where(hard, hard_t, smooth_t)


def _safe_k(k: Tensor) -> Tensor:
    return torch.where(k <= 0.0, torch.ones_like(k), k)


def opUnion(acc: Tensor, d: Tensor, k: Tensor):
    acc, d, k = torch.broadcast_tensors(acc, d, k)
    ks = _safe_k(k)
    h = clamp(0.5 + 0.5 * (acc - d) / ks, 0.0, 1.0)
    hard_t = (d < acc).to(d.dtype)
    return _hard_or_smooth(torch.minimum(acc, d), hard_t, mix(acc, d, h) - ks * h * (1.0 - h), h, k)


def opIntersect(acc: Tensor, d: Tensor, k: Tensor):
    acc, d, k = torch.broadcast_tensors(acc, d, k)
    ks = _safe_k(k)
    h = clamp(0.5 + 0.5 * (d - acc) / ks, 0.0, 1.0)
    hard_t = (d > acc).to(d.dtype)
    return _hard_or_smooth(torch.maximum(acc, d), hard_t, mix(acc, d, h) + ks * h * (1.0 - h), h, k)


def opSubtract(acc: Tensor, d: Tensor, k: Tensor):
    acc, d, k = torch.broadcast_tensors(acc, d, k)
    ks = _safe_k(k)
    h = clamp(0.5 + 0.5 * (-d - acc) / ks, 0.0, 1.0)
    hard_t = (-d > acc).to(d.dtype)
    return _hard_or_smooth(torch.maximum(acc, -d), hard_t, mix(acc, -d, h) + ks * h * (1.0 - h), h, k)


def opSubtractReversed(acc: Tensor, d: Tensor, k: Tensor):
    acc, d, k = torch.broadcast_tensors(acc, d, k)
    ks = _safe_k(k)
    h = clamp(0.5 + 0.5 * (d + acc) / ks, 0.0, 1.0)
    hard_t = (d > -acc).to(d.dtype)
    return _hard_or_smooth(torch.maximum(-acc, d), hard_t, mix(-acc, d, h) + ks * h * (1.0 - h), h, k)
