"""The torch twin of shaders/ops.glsl: CSG operations under the GLSL names.

Each folds a new shape's distance d into the accumulated distance acc and returns
(distance, t), t being the new shape's weight in the colour mix; k is the smoothing width in
world units, 0 for hard CSG. See shaders/ops.glsl for the meaning of each.
"""
from __future__ import annotations

import torch

from .glsl_builtins import clamp, mix

Tensor = torch.Tensor


def _hard_or_smooth(hard_d, hard_t, smooth_d, smooth_t, k):
    hard = k <= 0.0
    return torch.where(hard, hard_d, smooth_d), torch.where(hard, hard_t, smooth_t)


def _plainly_hard(k) -> bool:
    """One blend width, known to be 0 and not being optimised: the smooth branch would be computed
    only to be thrown away (10x the cost of the min/max), so skip it. Same values either way."""
    if isinstance(k, (int, float)):
        return k <= 0.0
    return k.numel() == 1 and not k.requires_grad and float(k) <= 0.0


def _safe_k(k: Tensor) -> Tensor:
    return torch.where(k <= 0.0, torch.ones_like(k), k)


def opUnion(acc: Tensor, d: Tensor, k: Tensor):
    hard_d, hard_t = torch.minimum(acc, d), (d < acc).to(d.dtype)
    if _plainly_hard(k):
        return hard_d, hard_t
    acc, d, k = torch.broadcast_tensors(acc, d, k)
    ks = _safe_k(k)
    h = clamp(0.5 + 0.5 * (acc - d) / ks, 0.0, 1.0)
    return _hard_or_smooth(hard_d, hard_t, mix(acc, d, h) - ks * h * (1.0 - h), h, k)


def opIntersect(acc: Tensor, d: Tensor, k: Tensor):
    hard_d, hard_t = torch.maximum(acc, d), (d > acc).to(d.dtype)
    if _plainly_hard(k):
        return hard_d, hard_t
    acc, d, k = torch.broadcast_tensors(acc, d, k)
    ks = _safe_k(k)
    h = clamp(0.5 + 0.5 * (d - acc) / ks, 0.0, 1.0)
    return _hard_or_smooth(hard_d, hard_t, mix(acc, d, h) + ks * h * (1.0 - h), h, k)


def opSubtract(acc: Tensor, d: Tensor, k: Tensor):
    hard_d, hard_t = torch.maximum(acc, -d), (-d > acc).to(d.dtype)
    if _plainly_hard(k):
        return hard_d, hard_t
    acc, d, k = torch.broadcast_tensors(acc, d, k)
    ks = _safe_k(k)
    h = clamp(0.5 + 0.5 * (-d - acc) / ks, 0.0, 1.0)
    return _hard_or_smooth(hard_d, hard_t, mix(acc, -d, h) + ks * h * (1.0 - h), h, k)


def opSubtractReversed(acc: Tensor, d: Tensor, k: Tensor):
    hard_d, hard_t = torch.maximum(-acc, d), (d > -acc).to(d.dtype)
    if _plainly_hard(k):
        return hard_d, hard_t
    acc, d, k = torch.broadcast_tensors(acc, d, k)
    ks = _safe_k(k)
    h = clamp(0.5 + 0.5 * (d + acc) / ks, 0.0, 1.0)
    return _hard_or_smooth(hard_d, hard_t, mix(-acc, d, h) + ks * h * (1.0 - h), h, k)
