"""Marching cubes over the band's surface voxels, compiled (numba), welded by construction.

Each voxel's case (which corners are inside, value < 0) and, for faces whose inside corners are
diagonal, the asymptotic decider's answer (the bilinear saddle is inside exactly when the inside
pair's |product| exceeds the outside pair's) pick a row of ``mc_table``. A face's decision uses
only that face's four values, so the two voxels sharing it agree and the mesh is closed.

Vertices are numbered by the grid edge they lie on (the sample at its lower end and its axis),
through a table over the band's samples, so every voxel around an edge refers to the same
vertex: the mesh is welded without any search by distance. A vertex that lands exactly on a
sample (a value of exactly 0) is merged with the others there and triangles that collapse are
dropped.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
from numba import njit

from ..jobs import check
from . import mc_table as mc
from .band import Band
from .sparse import merge_on_samples


@njit(cache=True)
def _rows(case, corners, values, ambiguous, face_corners):
    """Table row of each voxel: 64 * case + one bit per ambiguous face whose inside corners
    are joined (the bilinear saddle is inside: the inside diagonal's |product| is larger)."""
    row = np.empty(len(case), np.int64)
    for i in range(len(case)):
        c = np.int64(case[i])
        r = c * 64
        if ambiguous[c]:
            for f in range(6):
                q0, q1, q2, q3 = face_corners[f, 0], face_corners[f, 1], face_corners[f, 2], face_corners[f, 3]
                i0, i1 = c >> q0 & 1, c >> q1 & 1
                if i0 != i1 and i0 == (c >> q2 & 1) and i1 == (c >> q3 & 1):
                    p02 = abs(values[corners[i, q0]] * values[corners[i, q2]])
                    p13 = abs(values[corners[i, q1]] * values[corners[i, q3]])
                    if (p02 > p13) if i0 else (p13 > p02):
                        r |= 1 << f
        row[i] = r
    return row


@njit(cache=True)
def _triangulate(voxels, corners, values, case, row, count, edges, has_centre, centre, cut_list,
                 n_cut, corner_xyz, edge_lo, edge_hi, edge_axis, lo, h):
    """(vertices in world units, faces, the sample each vertex sits exactly on or -1)."""
    n_faces = 0
    n_refs = 0
    for i in range(len(case)):
        n_faces += count[row[i]]
        n_refs += n_cut[case[i]]
    vertex_of = np.full(3 * len(values), -1, np.int32)      # (sample, axis) -> vertex
    coords = np.empty((n_refs + len(case), 3))                # upper bound, untouched beyond use
    on_sample = np.empty(n_refs + len(case), np.int64)
    faces = np.empty((n_faces, 3), np.int64)
    ids = np.empty(13, np.int64)
    nv = 0
    nf = 0
    for i in range(len(case)):
        c = case[i]
        for j in range(n_cut[c]):
            e = cut_list[c, j]
            a = corners[i, edge_lo[e]]
            axis = edge_axis[e]
            v = vertex_of[3 * a + axis]
            if v < 0:
                v = nv
                nv += 1
                vertex_of[3 * a + axis] = v
                v0 = np.float64(values[a])
                b = corners[i, edge_hi[e]]
                t = v0 / (v0 - np.float64(values[b]))
                for k in range(3):
                    x = np.float64(voxels[i, k] + corner_xyz[edge_lo[e], k])
                    if k == axis:
                        x += t
                    coords[v, k] = lo[k] + x * h
                on_sample[v] = a if t == 0.0 else (b if t == 1.0 else -1)
            ids[e] = v
        r = row[i]
        if has_centre[r]:  # a loop triangulated around an extra vertex at its edges' mean
            m = 0
            for e in range(12):
                m += centre[r, e]
            for k in range(3):
                s = 0.0
                for e in range(12):
                    if centre[r, e]:
                        s += coords[ids[e], k]
                coords[nv, k] = s / m
            on_sample[nv] = -1
            ids[12] = nv
            nv += 1
        for t in range(count[r]):
            for k in range(3):
                faces[nf, k] = ids[edges[r, 3 * t + k]]
            nf += 1
    return coords[:nv].copy(), faces, on_sample[:nv].copy()


@lru_cache(maxsize=1)
def _cut_lists():
    """Per case: its cut edges in ascending order (256, 12) and how many (256,)."""
    cut = mc.table().cut
    lists = np.zeros((256, 12), np.int64)
    for c in range(256):
        e = np.flatnonzero(cut[c])
        lists[c, :len(e)] = e
    return lists, cut.sum(1).astype(np.int64), np.ascontiguousarray(mc.table().centre.any(1))


def marching_cubes_band(band: Band, progress=None, cancel=None):
    """(vertices in world units (V, 3), faces (F, 3) int64), welded, wound outwards."""
    grid = band.grid
    tb = mc.table()
    if not len(band.voxels):
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    corners = np.ascontiguousarray(band.corners, np.int64)
    values = np.ascontiguousarray(band.values, np.float32)
    case = np.ascontiguousarray(band.case, np.uint8)
    row = _rows(case, corners, values, tb.ambiguous, mc.FACE_CORNERS)
    check(cancel)
    if progress:
        progress(0.3, f"marching cubes: {len(case)} voxels")
    cut_list, n_cut, has_centre = _cut_lists()
    coords, faces, on_sample = _triangulate(
        np.ascontiguousarray(band.voxels, np.int32), corners, values, case, row, tb.count,
        tb.edges, has_centre, tb.centre, cut_list, n_cut, mc.CORNERS, mc.EDGE_LO, mc.EDGE_HI, mc.EDGE_AXIS,
        np.asarray(grid.lo, np.float64), float(grid.voxel))
    merged = np.flatnonzero(on_sample >= 0)
    if len(merged):
        coords, faces, _ = merge_on_samples(coords, faces, merged, on_sample[merged])
    return coords, faces

