"""How a scene becomes the CNN's targets and how the CNN's slots become a scene again.

Per slot the network predicts: existence, type (among the model's type list), operation, order
(so the fold order of intersect/subtract survives slot permutation), position, rotation as the
6D representation (two matrix columns), per-type normalised dimensions (slot ranges from the
primitive table's generator ranges), RGB colour and blend. Rotation losses respect each type's
symmetry: a finite rotation group, a single symmetry axis (with or without a flip), or none.
"""
from __future__ import annotations

import itertools
import math

import numpy as np

from .. import primitives as prims
from ..dataset.sampling import centroid, centroid_offset
from ..scene import Op, Shape, euler_from_matrix, euler_matrix, rgb_to_hsv

OPS = (Op.UNION, Op.INTERSECT, Op.SUBTRACT)
N_DIMS = 12


# --- symmetry ------------------------------------------------------------------------------------
def _cube_group() -> list[np.ndarray]:
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            m = np.zeros((3, 3))
            for r, (c, s) in enumerate(zip(perm, signs)):
                m[r, c] = s
            if np.linalg.det(m) > 0:
                out.append(m)
    return out


def _axis_rotations(axis: int, n: int) -> list[np.ndarray]:
    out = []
    for k in range(n):
        a = 2 * math.pi * k / n
        c, s = math.cos(a), math.sin(a)
        i, j = [x for x in range(3) if x != axis]
        m = np.eye(3)
        m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
        out.append(m)
    return out


_D2 = [np.diag(v).astype(float) for v in ((1, 1, 1), (-1, -1, 1), (-1, 1, -1), (1, -1, -1))]
_FLIP_X = np.diag([1.0, -1.0, -1.0])      # 180 degrees about x: y -> -y, z -> -z
_FLIP_Y = np.diag([-1.0, 1.0, -1.0])


def _with(group, extra):
    return [g @ e for g in group for e in extra]


# the groups the primitive table names (primitives.Primitive.symmetry)
GROUPS = {
    "identity": [np.eye(3)],
    "D2": _D2,
    "cube": _cube_group(),
    "C6z+flipx": _with(_axis_rotations(2, 6), [np.eye(3), _FLIP_X]),
    "C3z+flipy": _with(_axis_rotations(2, 3), [np.eye(3), _FLIP_Y]),
    "C4y": _axis_rotations(1, 4),
}


def symmetry(index: int):
    """("group", matrices) | ("axis", local axis, flip symmetric) | ("full",)"""
    spec = prims.get(index).symmetry
    return ("group", GROUPS[spec[1]]) if spec[0] == "group" else spec


# --- rotations -------------------------------------------------------------------------------
def sixd_to_matrix_np(v: np.ndarray) -> np.ndarray:
    a, b = v[:3], v[3:6]
    x = a / max(np.linalg.norm(a), 1e-8)
    b = b - x * np.dot(x, b)
    y = b / max(np.linalg.norm(b), 1e-8)
    return np.stack([x, y, np.cross(x, y)], 1)


def sixd_to_matrix(v):
    """(..., 6) torch -> (..., 3, 3) with the two columns Gram-Schmidt'ed (Zhou et al. 2019)."""
    import torch
    a, b = v[..., :3], v[..., 3:6]
    x = torch.nn.functional.normalize(a, dim=-1)
    y = torch.nn.functional.normalize(b - x * (x * b).sum(-1, keepdim=True), dim=-1)
    return torch.stack([x, y, torch.cross(x, y, dim=-1)], -1)


# --- dimensions --------------------------------------------------------------------------------
def dim_ranges(index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lo, hi, mask) per slot: the generator range of each slot the type samples."""
    lo, hi, mask = np.zeros(N_DIMS), np.ones(N_DIMS), np.zeros(N_DIMS)
    for s in prims.get(index).slots:
        if s.gen is not None:
            lo[s.index], hi[s.index] = min(s.gen), max(s.gen)
            if hi[s.index] - lo[s.index] < 1e-9:
                hi[s.index] = lo[s.index] + 1.0
            mask[s.index] = 1.0
    return lo, hi, mask


def normalise_dims(index: int, dims) -> tuple[np.ndarray, np.ndarray]:
    lo, hi, mask = dim_ranges(index)
    n = np.clip((np.asarray(dims, float) - lo) / (hi - lo), 0.0, 1.0)
    return n * mask, mask


def denormalise_dims(index: int, n) -> tuple[float, ...]:
    lo, hi, mask = dim_ranges(index)
    dims = np.asarray(prims.get(index).defaults(), float)
    vals = lo + np.clip(np.asarray(n, float), 0.0, 1.0) * (hi - lo)
    dims = np.where(mask > 0, vals, dims)
    for s in prims.get(index).slots:       # stay inside the valid range whatever the net says
        dims[s.index] = min(max(dims[s.index], s.lo), s.hi)
    return tuple(float(v) for v in dims)


# --- scene <-> targets ---------------------------------------------------------------------------
def mean_centroid_distance(indices, positions, rotations, dims, camera_pos) -> float:
    """Mean distance from `camera_pos` of the centroids of primitives given per shape by index,
    origin, Euler rotation (degrees) and dims."""
    c = [centroid(i, p, r, d) for i, p, r, d in zip(indices, positions, rotations, dims)]
    return float(np.mean(np.linalg.norm(np.asarray(c) - np.asarray(camera_pos, float), axis=1)))


def shape_target(shape: Shape, order: float, types: tuple[int, ...],
                 centroid: bool = False) -> dict:
    """One ground-truth shape as plain arrays (type -1 when the model cannot name it).

    With `centroid`, the position target is the shape's centroid, which the image shows,
    instead of its origin, which for a cone is the centroid plus a rotated, size-dependent
    offset the net would have to compose itself."""
    r = euler_matrix(shape.rotation)
    dims_n, dims_mask = normalise_dims(shape.index, shape.dims) if shape.index in types else \
        (np.zeros(N_DIMS), np.zeros(N_DIMS))
    op = int(shape.op) if int(shape.op) in (0, 1, 2) else 2
    pos = np.asarray(shape.position, float)
    if centroid:
        pos = pos - centroid_offset(shape.index, shape.dims, r)
    return {"type": types.index(shape.index) if shape.index in types else -1, "op": op,
            "order": order, "pos": pos, "rot": r,
            "dims": dims_n, "dims_mask": dims_mask, "rgb": np.asarray(shape.rgb, float),
            "blend": float(shape.blend)}


def scene_targets(scene, types: tuple[int, ...], seen=None, centroid: bool = False) -> list[dict]:
    """Targets of the scene's shapes; with `seen` (one bool per visible shape) only the shapes
    the image shows (see ``data.shape_visibility``), their fold order renumbered."""
    shapes = scene.visible_shapes()
    if seen is not None:
        shapes = [s for s, v in zip(shapes, seen) if v]
    n = max(len(shapes) - 1, 1)
    return [shape_target(s, i / n, types, centroid) for i, s in enumerate(shapes)]


def slot_to_shape(types, type_idx: int, op_idx: int, pos, rot6, dims_n, rgb, blend,
                  centroid: bool = False) -> Shape:
    """A slot as a Shape; with `centroid`, `pos` is the centroid (see shape_target)."""
    index = types[type_idx]
    m = sixd_to_matrix_np(np.asarray(rot6, float))
    rgb = tuple(float(np.clip(v, 0, 1)) for v in rgb)
    dims = denormalise_dims(index, dims_n)
    pos = np.asarray(pos, float)
    if centroid:
        pos = pos + centroid_offset(index, dims, m)
    return Shape(index=index, op=OPS[op_idx], blend=float(np.clip(blend, 0, 1)),
                 position=tuple(float(v) for v in pos), rotation=euler_from_matrix(m),
                 dims=dims, hsv=rgb_to_hsv(rgb),
                 name=f"{prims.get(index).name.lower()}")
