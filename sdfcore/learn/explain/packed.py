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
import math
import numpy as np

from ... import codegen
from ... import primitives as prims
from ...dataset.batch_render import FLOATS_PER_SLOT, AtlasBatch, atlas_grid
from ...scene import Op
from .hypothesis import free_slots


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
    q = q / np.sqrt(((q[:, 0] * q[:, 0] + q[:, 1] * q[:, 1]) + q[:, 2] * q[:, 2])
                    + q[:, 3] * q[:, 3])[:, None]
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
    # per shape: its candidate, its slot in it, its operation (a candidate's first is a union)
    cand = np.repeat(np.arange(len(cands)), counts)
    slot = np.arange(n) - starts[cand]
    ops = np.array([int(h.op) for h in hyps], int)
    ops[slot == 0] = int(Op.UNION)
    keys = [_program_key(renderer, key, c.shapes) for c in cands]
    rows = np.zeros((n, FLOATS_PER_SLOT), np.float32)
    rows[:, :codegen.FLOATS_PER_SHAPE] = records
    rows[:, 36] = [keys[j].types.index(h.index) for j, h in zip(cand, hyps)]
    rows[:, 37] = ops
    bounds = candidate_bounds(cand, len(cands), ops, sc, radii)
    inexact = np.array([prims.get(h.index).kind != "exact" for h in hyps], bool)
    scales = np.where(np.bincount(cand, inexact, len(cands)) > 0, 0.85, 1.0)
    proxies = []
    for j, c in enumerate(cands):
        proxy = PackedScene(cam, base.light, base.settings, c.shapes)
        proxy.bound = tuple(float(v) for v in bounds[j])
        proxy.step_scale = float(scales[j])
        proxies.append(proxy)
    corners = _projected_corners(lo, hi, rot, pos, cam, (f, r, u))
    rects = candidate_rects(corners, cand, len(cands), ops == int(Op.UNION), renderer.window, res)
    cols, rows_ = atlas_grid(res, res)
    return AtlasBatch(proxies, list(range(len(cands))), res, res, cols, rows_, keys, rows,
                      starts.astype(int), counts, rects, True)


def _program_key(renderer, key, shapes):
    types = frozenset(h.index for h in shapes)
    memo = _KEYS.setdefault(key, {})
    k = memo.get(types)
    if k is None:
        k = memo[types] = renderer.key_for_types(key, types)
    return k


_KEYS: dict = {}


def candidate_bounds(cand, count: int, ops, centres, radii) -> np.ndarray:
    """(count, 4) codegen.scene_bound of every candidate at once (no blends: k = 0): the
    sphere around the bounding spheres of its shapes that are not subtracted."""
    keep = ops != int(Op.SUBTRACT)
    lo = np.full((count, 3), np.inf)
    hi = np.full((count, 3), -np.inf)
    c, r, ci = centres[keep], radii[keep], cand[keep]
    np.minimum.at(lo, ci, c - r[:, None])
    np.maximum.at(hi, ci, c + r[:, None])
    centre = (lo + hi) / 2
    reach = np.full(count, -np.inf)
    np.maximum.at(reach, ci, np.linalg.norm(c - centre[ci], axis=1) + r)
    out = np.zeros((count, 4))
    has = np.bincount(ci, minlength=count) > 0
    unbounded = np.bincount(ci, ~np.isfinite(r), count) > 0
    ok = has & ~unbounded
    out[ok, :3] = centre[ok]
    out[ok, 3] = reach[ok] + codegen.CULL_MARGIN
    return out


def candidate_rects(corners, cand, count: int, union, window, res: int, pad: int = 2) -> list:
    """Each candidate's scissor rectangle: tangent_rect of its union shapes' corners; None
    without union shapes or off the tile, the whole tile where a corner is not finite."""
    p = corners[union]
    ci = cand[union]
    bad = np.bincount(ci, np.isnan(p).any((1, 2)), count) > 0
    lo = np.full((count, 2), np.inf)
    hi = np.full((count, 2), -np.inf)
    with np.errstate(invalid="ignore"):
        np.fmin.at(lo, ci, np.nanmin(np.where(np.isnan(p), np.inf, p), 1))
        np.fmax.at(hi, ci, np.nanmax(np.where(np.isnan(p), -np.inf, p), 1))
    has = np.bincount(ci, minlength=count) > 0
    half = np.array([window.h, window.h])
    centre = np.array([window.ox, window.oy])
    a = ((lo - centre) / half + 1) / 2 * res
    b = ((hi - centre) / half + 1) / 2 * res
    rects = []
    for j in range(count):
        if not has[j]:
            rects.append(None)
        elif bad[j]:
            rects.append((0, 0, res, res))
        else:
            x0 = max(0, math.floor(a[j, 0]) - pad)
            x1 = min(res, math.ceil(b[j, 0]) + pad)
            y0 = max(0, math.floor(a[j, 1]) - pad)
            y1 = min(res, math.ceil(b[j, 1]) + pad)
            rects.append(None if x1 <= x0 or y1 <= y0 else (x0, y0, x1 - x0, y1 - y0))
    return rects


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
