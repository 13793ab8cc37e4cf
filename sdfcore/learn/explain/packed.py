"""Hypotheses straight to shape records: the search's batches without building Scene objects.

A search round renders hundreds of small tiles; building a Scene per tile (Euler angles, the
generator's centring, bounds, spheres and rectangles one shape at a time, with dozens of small
numpy calls each) cost about a millisecond a tile, several times the GL work. Here a whole
batch is computed with a few array operations and packed by ``codegen.pack_records``, the one
packer of the shape record; bounds come from the primitive table, the scene bound and step
scale from ``codegen`` (given light stand-ins for the shapes), the program from
``BatchRenderer.key_for_types``. ``hypothesis.scene_of`` stays the reference: the tests compare
the two renders.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ... import codegen
from ... import primitives as prims
from ...dataset.batch_render import FLOATS_PER_SLOT, AtlasBatch, atlas_grid, tangent_rect
from ...scene import Op
from .hypothesis import free_slots


@dataclass(frozen=True)
class _StandIn:
    """What codegen.scene_bound / step_scale read of a shape."""
    op: Op
    blend: float
    primitive: prims.Primitive


class PackedScene:
    """What the batch renderer reads of a scene whose records are already packed."""
    __slots__ = ("camera", "light", "settings", "shapes", "bound", "step_scale")

    def __init__(self, camera, light, settings, shapes):
        self.camera, self.light, self.settings, self.shapes = camera, light, settings, shapes
        self.bound = (0.0, 0.0, 0.0, 0.0)
        self.step_scale = 1.0

    def visible_shapes(self):
        return self.shapes


@functools.cache
def _type_layout(index: int):
    """(defaults (12,), free slot indices, their lo, their hi) of a primitive."""
    p = prims.get(index)
    free = free_slots(index)
    return (np.asarray(p.defaults(), float), np.array([s.index for s in free], int),
            np.array([s.lo for s in free], float), np.array([s.hi for s in free], float))


def quaternion_matrices(q: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotations of (n, 4) quaternions (w, x, y, z), as sampling.quaternion_matrix."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], 1)


def pack_batch(cands, base, hsv_rgb: dict, renderer, key, res: int) -> AtlasBatch:
    """One atlas pass of candidates (each a list of ShapeHyp in `.shapes`) seen through the
    renderer's window; base: camera, light and settings."""
    hyps = [h for c in cands for h in c.shapes]
    counts = np.array([len(c.shapes) for c in cands])
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    n = len(hyps)
    cam = base.camera
    f, r, u = cam.basis()
    rot = quaternion_matrices(np.array([h.q for h in hyps], float))
    t = np.array([[h.tx, h.ty, h.z] for h in hyps], float)
    centre = np.asarray(cam.position, float) + t[:, 2:3] * (f + t[:, 0:1] * r + t[:, 1:2] * u)
    dims = np.zeros((n, 12))
    lo = np.zeros((n, 3))
    hi = np.zeros((n, 3))
    offset = np.zeros((n, 3))
    for i, h in enumerate(hyps):
        d, idx, slo, shi = _type_layout(h.index)
        row = d.copy()
        row[idx] = np.clip(h.dims, slo, shi)
        dims[i] = row
        p = prims.get(h.index)
        b = p.bounds(row)
        lo[i], hi[i] = b[0], b[1]
        if p.gen_center is not None:
            offset[i] = p.gen_center(row)
    pos = centre + np.einsum("nij,nj->ni", rot, offset)
    sc = np.einsum("nij,nj->ni", rot, (lo + hi) / 2) + pos
    radii = np.linalg.norm((hi - lo) / 2, axis=1)
    rgb = np.array([hsv_rgb[h.region] for h in hyps], float).reshape(n, 3)
    records = codegen.pack_records(rot, pos, dims, rgb, np.zeros(n), sc, radii)
    # program per candidate, kind (type case, operation) per shape
    keys = []
    stride = -(-key.slots * FLOATS_PER_SLOT * 4 // renderer._align) * renderer._align
    blob = np.zeros((len(cands), stride // 4), np.float32)
    proxies, rects = [], []
    corners = _projected_corners(lo, hi, rot, pos, cam, (f, r, u))
    w = renderer.window
    for j, c in enumerate(cands):
        s0, k = int(starts[j]), int(counts[j])
        ck = renderer.key_for_types(key, {h.index for h in c.shapes})
        keys.append(ck)
        rows = np.zeros((ck.slots, FLOATS_PER_SLOT), np.float32)
        rows[:k, :codegen.FLOATS_PER_SHAPE] = records[s0:s0 + k]
        rows[:k, 36] = [ck.types.index(h.index) for h in c.shapes]
        rows[:k, 37] = [int(h.op) if i else int(Op.UNION) for i, h in enumerate(c.shapes)]
        blob[j, :ck.slots * FLOATS_PER_SLOT] = rows.ravel()
        stand = [_StandIn(Op(int(rows[i, 37])), 0.0, prims.get(h.index))
                 for i, h in enumerate(c.shapes)]
        proxy = PackedScene(cam, base.light, base.settings, stand)
        spheres = [(sc[s0 + i], float(radii[s0 + i])) for i in range(k)]
        proxy.bound = codegen.scene_bound(proxy, spheres)
        proxy.step_scale = codegen.step_scale(proxy)
        proxies.append(proxy)
        union = [s0 + i for i, s in enumerate(stand) if s.op == Op.UNION]
        rects.append(_rect(corners, union, w, res))
    cols, rows_ = atlas_grid(res, res)
    return AtlasBatch(proxies, list(range(len(cands))), res, res, cols, rows_, keys, stride,
                      blob, rects, True)


def _projected_corners(lo, hi, rot, pos, cam, basis):
    """(n, 8, 2) tangent coordinates of each shape's local box corners; NaN rows where a
    corner is behind the camera or the box unbounded."""
    f, r, u = basis
    grow = 1e-3
    bits = np.array(list(np.ndindex(2, 2, 2)), bool)
    local = np.where(bits[None], (hi + grow)[:, None, :], (lo - grow)[:, None, :])
    with np.errstate(invalid="ignore"):
        world = np.einsum("nij,nkj->nki", rot, local) + pos[:, None, :]
        rel = world - np.asarray(cam.position, float)
        z = rel @ f
        out = np.stack([(rel @ r) / z, (rel @ u) / z], -1)
    bad = ~np.isfinite(out).all((1, 2)) | (z.min(1) <= 1e-3)
    out[bad] = np.nan
    return out


def _rect(corners, union, window, res: int):
    """Scissor rectangle of the union shapes' corners (screen_rect's, from packed corners)."""
    if not union:
        return None
    p = corners[union].reshape(-1, 2)
    if np.isnan(p).any():
        return (0, 0, res, res)
    return tangent_rect(p, (window.ox, window.oy, window.h, window.h), res, res)
