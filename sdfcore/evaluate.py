"""The scene in torch: distances and blended colours at points, batched and differentiable.

This is the same fold as the generated GLSL (``codegen.scene_map``): each visible shape, in
order, is moved into its local frame, evaluated by its ``sdf_torch`` function and combined with
its operation; colour mixes with the operation's weight. Gradients flow to every continuous
parameter of ``SceneTensors`` (position, rotation, dimensions, colour, blend).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from . import primitives as prims
from . import ops_torch, sdf_torch
from .scene import BLEND_SCALE, EMPTY, OP_FUNCTIONS, Op, Scene, Shape, rgb_to_hsv



@dataclass
class SceneTensors:
    """The continuous parameters of a scene's visible shapes as tensors, structure as lists."""
    index: list[int]
    op: list[int]
    position: torch.Tensor     # (S, 3)
    rotation: torch.Tensor     # (S, 3) Euler degrees
    dims: torch.Tensor         # (S, 12)
    rgb: torch.Tensor          # (S, 3)
    blend: torch.Tensor        # (S,)

    @classmethod
    def from_scene(cls, scene: Scene, dtype=torch.float32, requires_grad: bool = False):
        shapes = scene.visible_shapes()

        def t(rows, width):
            arr = np.asarray(rows, np.float64).reshape(len(shapes), width)
            return torch.tensor(arr, dtype=dtype, requires_grad=requires_grad)

        return cls(index=[s.index for s in shapes], op=[int(s.op) for s in shapes],
                   position=t([s.position for s in shapes], 3),
                   rotation=t([s.rotation for s in shapes], 3),
                   dims=t([s.dims for s in shapes], 12), rgb=t([s.rgb for s in shapes], 3),
                   blend=t([s.blend for s in shapes], 1).reshape(-1).detach().requires_grad_(requires_grad))

    def parameters(self) -> list[torch.Tensor]:
        return [self.position, self.rotation, self.dims, self.rgb, self.blend]

    def to_shapes(self) -> list[Shape]:
        out = []
        for i, (index, op) in enumerate(zip(self.index, self.op)):
            rgb = tuple(float(np.clip(v, 0, 1)) for v in self.rgb[i].detach().cpu().numpy())
            out.append(Shape(index=index, op=Op(op),
                             blend=float(np.clip(self.blend[i].item(), 0, 1)),
                             position=tuple(float(v) for v in self.position[i].detach()),
                             rotation=tuple(float(v) for v in self.rotation[i].detach()),
                             dims=tuple(float(v) for v in self.dims[i].detach()),
                             hsv=rgb_to_hsv(rgb)))
        return out


def euler_matrix(degrees: torch.Tensor) -> torch.Tensor:
    """(S, 3) Euler degrees -> (S, 3, 3), Ry @ Rx @ Rz as scene.euler_matrix."""
    r = torch.deg2rad(degrees)
    cx, cy, cz = torch.cos(r).unbind(-1)
    sx, sy, sz = torch.sin(r).unbind(-1)
    o, z = torch.ones_like(cx), torch.zeros_like(cx)
    rx = torch.stack([o, z, z, z, cx, -sx, z, sx, cx], -1).reshape(-1, 3, 3)
    ry = torch.stack([cy, z, sy, z, o, z, -sy, z, cy], -1).reshape(-1, 3, 3)
    rz = torch.stack([cz, -sz, z, sz, cz, z, z, z, o], -1).reshape(-1, 3, 3)
    return ry @ rx @ rz


def primitive_distance(index: int, q: torch.Tensor, dims: torch.Tensor) -> torch.Tensor:
    """Distance of primitive `index` at local points q (N, 3), dims a (12,) tensor."""
    p = prims.get(index)
    fn = getattr(sdf_torch, p.fn)
    return fn(q, *[dims[s.index] for s in p.slots])


def evaluate_tensors(st: SceneTensors, points: torch.Tensor, with_colour: bool = True):
    """(distance (N,), rgb (N, 3) or None) of the scene at world points (N, 3)."""
    n = points.shape[0]
    acc = torch.full((n,), EMPTY, dtype=points.dtype, device=points.device)
    col = torch.ones((n, 3), dtype=points.dtype, device=points.device) if with_colour else None
    if not st.index:
        return acc, col
    rots = euler_matrix(st.rotation.to(points.dtype))
    for i, (index, op) in enumerate(zip(st.index, st.op)):
        # local = R^T (p - pos); with points as rows that is (p - pos) @ R
        q = (points - st.position[i].to(points.dtype)) @ rots[i]
        d = primitive_distance(index, q, st.dims[i].to(points.dtype))
        k = (st.blend[i] * BLEND_SCALE).to(points.dtype)
        acc, t = getattr(ops_torch, OP_FUNCTIONS[Op(op)])(acc, d, k)
        if with_colour:
            col = col + (st.rgb[i].to(points.dtype) - col) * t.unsqueeze(-1)
    return acc, col


def evaluate(scene: Scene, points, dtype=torch.float64, with_colour: bool = True,
             chunk: int = 1 << 18):
    """Distances (N,) and colours (N, 3) as numpy, in chunks so memory stays bounded."""
    st = SceneTensors.from_scene(scene, dtype=dtype)
    pts = torch.as_tensor(np.asarray(points), dtype=dtype).reshape(-1, 3)
    ds, cs = [], []
    with torch.no_grad():
        for start in range(0, len(pts), chunk):
            d, c = evaluate_tensors(st, pts[start:start + chunk], with_colour)
            ds.append(d)
            if with_colour:
                cs.append(c)
    d = torch.cat(ds).numpy() if ds else np.zeros(0)
    c = torch.cat(cs).numpy() if cs else (np.zeros((0, 3)) if with_colour else None)
    return d, c
