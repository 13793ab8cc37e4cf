"""Marching cubes over the band's surface voxels, vectorised, welded by construction.

Each voxel's case (which corners are inside, value < 0) and, for faces whose inside corners are
diagonal, the asymptotic decider's answer (the bilinear saddle is inside exactly when the inside
pair's |product| exceeds the outside pair's) pick a row of ``mc_table``. A face's decision uses
only that face's four values, so the two voxels sharing it agree and the mesh is closed.

Vertices are numbered by the grid edge they lie on (edge 0, 4 or 8 of the surface voxel at its
lower end; the sample at that end and the axis where that voxel lies past the grid), so every
voxel around an edge refers to the same vertex: the mesh is welded without any search by
distance. A vertex that lands exactly on a sample (a value of exactly 0) is merged with the
others there and triangles that collapse are dropped.
"""
from __future__ import annotations

import numpy as np

from ..jobs import check
from . import mc_table as mc
from .band import Band

_UNIT = np.eye(3)


def face_bits(values: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """(N,) bit 2a + s set where face (a, s) is ambiguous and its inside corners are joined."""
    bits = np.zeros(len(values), np.int64)
    for f, q in enumerate(mc.FACE_CORNERS):
        i0, i1, i2, i3 = (inside[:, c] for c in q)
        diagonal = (i0 == i2) & (i1 == i3) & (i0 != i1)
        p02 = np.abs(values[:, q[0]] * values[:, q[2]])
        p13 = np.abs(values[:, q[1]] * values[:, q[3]])
        joined = np.where(i0, p02 > p13, p13 > p02)
        bits |= (diagonal & joined).astype(np.int64) << f
    return bits


def marching_cubes_band(band: Band, progress=None, cancel=None):
    """(vertices in world units (V, 3), faces (F, 3) int64), welded, wound outwards."""
    grid = band.grid
    tb = mc.table()
    if not len(band.voxels):
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    n = len(band.voxels)
    corner_rows = band.corners.reshape(-1)
    case = band.case.astype(np.int64)
    row = case * 64
    amb = np.flatnonzero(tb.ambiguous[case])
    if len(amb):
        vals = band.values[band.corners[amb]]
        row[amb] += face_bits(vals, vals < 0)
    check(cancel)
    if progress:
        progress(0.3, f"marching cubes: {n} voxels")

    flat = np.flatnonzero(tb.cut[case])                            # voxel * 12 + edge
    r, e = flat // 12, flat % 12
    lo = corner_rows[r * 8 + mc.EDGE_LO[e]]
    # a cut edge is edge 0, 4 or 8 (along x, y, z from corner 0) of the voxel whose corner 0 is
    # its lower end; that voxel is a surface voxel unless it lies past the grid's upper faces
    first_of = np.full(len(band.values), -1, np.int64)
    first_of[band.corners[:, 0]] = np.arange(n)
    canonical = first_of[lo]
    if np.all(canonical >= 0):
        own = tb.cut[case][:, [0, 4, 8]].reshape(-1)                  # (N * 3,)
        number = np.cumsum(own, dtype=np.int64) - 1
        vid = number[canonical * 3 + mc.EDGE_AXIS[e]]
        mine = np.flatnonzero(own)
        r1, axis1 = mine // 3, mine % 3
        n_vertices = len(mine)
        lo1 = band.corners[r1, 0]
        hi1 = band.corners[r1, 1 << axis1]
        coords = band.voxels[r1].astype(np.float64)
    else:                # the surface reaches the grid's upper faces: number (sample, axis) pairs
        key = lo * 3 + mc.EDGE_AXIS[e]
        used = np.zeros(3 * len(band.values), bool)
        used[key] = True
        number = np.cumsum(used, dtype=np.int64) - 1
        vid = number[key]
        n_vertices = int(number[-1]) + 1
        one = np.empty(n_vertices, np.int64)          # each vertex from one voxel that uses it
        one[vid] = np.arange(len(vid))
        r1, e1, lo1 = r[one], e[one], lo[one]
        axis1 = mc.EDGE_AXIS[e1]
        hi1 = corner_rows[r1 * 8 + mc.EDGE_HI[e1]]
        coords = (band.voxels[r1] + mc.CORNERS[mc.EDGE_LO[e1]]).astype(np.float64)
    v0 = band.values[lo1].astype(np.float64)
    v1 = band.values[hi1].astype(np.float64)
    t = v0 / (v0 - v1)
    coords[np.arange(n_vertices), axis1] += t
    per_voxel = np.full(n * 13, -1, np.int64)
    per_voxel[r * 13 + e] = vid
    per_voxel = per_voxel.reshape(n, 13)

    # loops that need an extra vertex: at the mean of their edges' vertices
    centre_rows = tb.centre[row]
    extra = np.flatnonzero(centre_rows.any(1))
    if len(extra):
        m = centre_rows[extra]
        ids = np.where(m, per_voxel[extra, :12], 0)
        mean = (coords[ids] * m[..., None]).sum(1) / m.sum(1, keepdims=True)
        per_voxel[extra, 12] = n_vertices + np.arange(len(extra))
        coords = np.concatenate([coords, mean])
    check(cancel)

    # triangles: the row's edge triples, through the voxel's vertex ids
    count = tb.count[row].astype(np.int64)
    tri_voxel = np.repeat(np.arange(n), count)
    first = np.cumsum(count) - count
    k = np.arange(len(tri_voxel)) - first[tri_voxel]
    width = tb.edges.shape[1]
    local = tb.edges.reshape(-1)[(row[tri_voxel] * width + 3 * k)[:, None] + np.arange(3)]
    faces = per_voxel.reshape(-1)[tri_voxel[:, None] * 13 + local]

    on_sample = (t == 0) | (t == 1)
    if on_sample.any():
        sample = np.where(t == 0, lo1, hi1)[on_sample]
        coords, faces = _merge_on_samples(coords, faces, np.flatnonzero(on_sample), sample)
    return grid.lo + coords * grid.voxel, faces


def _merge_on_samples(coords, faces, vertex, sample):
    """Vertices sitting exactly on one sample become one; collapsed triangles go."""
    target = np.arange(len(coords))
    _, first, inverse = np.unique(sample, return_index=True, return_inverse=True)
    target[vertex] = vertex[first][inverse.reshape(-1)]
    faces = target[faces]
    ok = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    faces = faces[ok]
    kept = np.zeros(len(coords), bool)
    kept[faces.reshape(-1)] = True
    renumber = np.cumsum(kept) - 1
    return coords[kept], renumber[faces]
