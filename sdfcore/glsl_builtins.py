"""GLSL built-ins in torch, spelled as in GLSL so that sdf_torch's formulas read like the shaders.

Vectors are tensors whose last axis holds the components; scalars broadcast. ``length`` and
``sqrt0`` clamp under the root so gradients stay finite where GLSL would have none.
"""
from __future__ import annotations

import torch

Tensor = torch.Tensor


def _sum_sq(v: Tensor) -> Tensor:
    # component by component: for the 2- and 3-vectors here this beats a reduction over the
    # last axis by about a third per point (measured on the mesher's hot path)
    comps = v.unbind(-1)
    total = comps[0] * comps[0]
    for c in comps[1:]:
        total = total + c * c
    return total


def length(v: Tensor) -> Tensor:
    # sqrt of a clamped sum keeps the gradient finite at the origin (GLSL has no gradient).
    return torch.sqrt(torch.clamp(_sum_sq(v), min=1e-30))


def dot(a: Tensor, b: Tensor) -> Tensor:
    return (a * b).sum(-1)


def dot2(v: Tensor) -> Tensor:
    return _sum_sq(v)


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
    return p[..., ::2]          # a view, where fancy indexing would copy


def xy(p: Tensor) -> Tensor:
    return p[..., :2]


def _s(x: Tensor) -> Tensor:
    """A slot argument as a column that broadcasts against (N, k) vectors."""
    return x.unsqueeze(-1) if x.dim() > 0 else x


def sqrt0(x: Tensor) -> Tensor:
    """GLSL sqrt of a quantity that is >= 0 in exact arithmetic; finite gradient at 0."""
    return torch.sqrt(torch.clamp(x, min=1e-30))


def cross(a: Tensor, b: Tensor) -> Tensor:
    a, b = torch.broadcast_tensors(a, b)
    return torch.linalg.cross(a, b, dim=-1)


def _rect(dx: Tensor, dy: Tensor) -> Tensor:
    """GLSL min(max(d.x, d.y), 0.0) + length(max(d, 0.0)) for d = vec2(dx, dy)."""
    return torch.clamp(torch.maximum(dx, dy), max=0.0) + length(maxv(vec2(dx, dy), 0.0))
