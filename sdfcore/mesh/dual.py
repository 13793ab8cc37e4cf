"""Dual contouring on the narrow band: one vertex per cut voxel, placed by a QEF, so corners
and edges of the scene come out sharp.

Every voxel edge whose end samples change sign is cut: its crossing is found on the SDF itself
(linear guess, then regula falsi steps evaluated by the field) and the analytic gradient there
(torch autograd) is its normal. A voxel's vertex minimises sum (n_i . (x - p_i))^2 with the
singular directions (eigenvalues below ``TRUNCATE`` of the largest) pinned to the mean crossing,
then is clamped to the voxel. Each cut edge gives one quad joining the four voxels around it,
wound so the outside is on the side of the edge's positive end.
"""
from __future__ import annotations

import numpy as np

from ..jobs import check
from . import mc_table as mc
from .band import Band
from .field import SceneField

TRUNCATE = 0.05
_REFINE_STEPS = 3


def _edges(band: Band):
    """Unique cut voxel edges: (start sample (E, 3) global, axis (E,), v0, v1)."""
    vals = band.values[band.corners]
    inside = vals < 0
    cut = inside[:, mc.EDGE_LO] != inside[:, mc.EDGE_HI]
    r, e = np.nonzero(cut)
    key = band.corners[r, mc.EDGE_LO[e]] * 3 + mc.EDGE_AXIS[e]
    _, first = np.unique(key, return_index=True)      # up to four voxels share an edge
    r, e = r[first], e[first]
    start = band.voxels[r].astype(np.int64) + mc.CORNERS[mc.EDGE_LO[e]]
    return (start, mc.EDGE_AXIS[e], vals[r, mc.EDGE_LO[e]].astype(float),
            vals[r, mc.EDGE_HI[e]].astype(float))


def _crossings(field: SceneField, p0, p1, v0, v1):
    """Zero of the field on segments p0-p1 by regula falsi (Illinois), starting from the ends."""
    lo_t, hi_t = np.zeros(len(p0)), np.ones(len(p0))
    f_lo, f_hi = v0.copy(), v1.copy()
    t = f_lo / (f_lo - f_hi)
    for _ in range(_REFINE_STEPS):
        f = field.distance(p0 + (p1 - p0) * t[:, None], precise=True)
        same = np.sign(f) == np.sign(f_lo)
        lo_t, f_lo = np.where(same, t, lo_t), np.where(same, f, f_lo)
        hi_t, f_hi = np.where(same, hi_t, t), np.where(same, f_hi, f)
        denom = np.where(f_lo - f_hi == 0, 1e-30, f_lo - f_hi)
        t = np.clip(lo_t + (hi_t - lo_t) * f_lo / denom, lo_t, hi_t)
    return p0 + (p1 - p0) * t[:, None]


def _corner_values(band: Band, voxels: np.ndarray) -> np.ndarray:
    """(V, 8) sample values at the corners of global voxels (all crossed by the surface)."""
    rows = band.rows_of(voxels)
    if np.any(rows < 0):
        raise RuntimeError("a cut voxel lies outside the narrow band")
    return band.values[band.corners[rows]]


# the four voxels around an edge along `axis`, in a cycle, as offsets to the edge's start
_RING = {0: [(0, 0, 0), (0, -1, 0), (0, -1, -1), (0, 0, -1)],
         1: [(0, 0, 0), (0, 0, -1), (-1, 0, -1), (-1, 0, 0)],
         2: [(0, 0, 0), (-1, 0, 0), (-1, -1, 0), (0, -1, 0)]}


def _components(corner_values: np.ndarray) -> np.ndarray:
    """(V, 12) label per voxel edge: cut edges on one sheet of surface share a label.

    Two cut edges of a face are joined when the surface's curve on that face links them; a
    face with four cuts is resolved by the asymptotic decider (the bilinear saddle's sign),
    which both voxels sharing the face compute from the same four values, so they agree.
    """
    inside = corner_values < 0
    cut = inside[:, mc.EDGE_LO] != inside[:, mc.EDGE_HI]
    big = np.int64(99)
    labels = np.where(cut, np.arange(12), big)
    pairs = []                                   # (edge i, edge j, mask)
    for corners, edges in mc.FACES:
        v = corner_values[:, corners]
        c = cut[:, edges]
        n = c.sum(1)
        denom = v[:, 0] + v[:, 2] - v[:, 1] - v[:, 3]
        saddle = (v[:, 0] * v[:, 2] - v[:, 1] * v[:, 3]) / np.where(denom == 0, 1e-30, denom)
        diagonal02 = (saddle < 0) == inside[:, corners[0]]   # corners 0 and 2 are linked
        for i in range(4):
            for j in range(i + 1, 4):
                ok = (n == 2) & c[:, i] & c[:, j]
                if j == i + 1 or (i, j) == (0, 3):         # neighbours on the face cycle
                    around = {(0, 1): 1, (1, 2): 2, (2, 3): 3, (0, 3): 0}[(i, j)]
                    # the curve cuts off corner `around`: right when that corner is isolated
                    isolated = diagonal02 if around in (1, 3) else ~diagonal02
                    ok |= (n == 4) & isolated
                pairs.append((edges[i], edges[j], ok))
    for _ in range(12):
        changed = False
        for i, j, ok in pairs:
            low = np.minimum(labels[:, i], labels[:, j])
            upd = ok & ((labels[:, i] != low) | (labels[:, j] != low))
            if upd.any():
                changed = True
                labels[upd, i] = low[upd]
                labels[upd, j] = low[upd]
        if not changed:
            break
    return labels


def dual_contour_band(field: SceneField, band: Band, progress=None, cancel=None):
    """(vertices (V, 3) world, faces (F, 3)): a closed, sharp-featured mesh of the band."""
    grid = band.grid
    h = grid.voxel
    start, axis, v0, v1 = _edges(band)
    if not len(start):
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    check(cancel)
    step = np.eye(3, dtype=np.int64)[axis]
    p0 = grid.lo + start * h
    cross = _crossings(field, p0, p0 + step * h, v0, v1)
    check(cancel)
    if progress:
        progress(0.5, f"dual contouring: {len(cross)} crossings")
    _, _, g = field.attributes(cross)
    normal = g / np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-12)

    # the voxels around each edge, and which of them are real (inside the grid)
    ring = np.empty((len(start), 4, 3), np.int64)
    for ax in range(3):
        sel = axis == ax
        ring[sel] = start[sel][:, None, :] + np.array(_RING[ax])[None]
    cells = grid.cells
    inside = np.all((ring >= 0) & (ring < cells), axis=-1).all(1)
    ring, start, axis, v0 = ring[inside], start[inside], axis[inside], v0[inside]
    cross, normal = cross[inside], normal[inside]
    vkey = (ring[..., 0] << 42) | (ring[..., 1] << 21) | ring[..., 2]
    voxel_keys, voxel_of = np.unique(vkey.reshape(-1), return_inverse=True)
    voxel_of = voxel_of.reshape(-1, 4)
    voxel_xyz = np.stack([voxel_keys >> 42, (voxel_keys >> 21) & ((1 << 21) - 1),
                          voxel_keys & ((1 << 21) - 1)], 1)

    # one vertex per sheet of surface in a voxel (a voxel two sheets pass through gets two)
    labels = _components(_corner_values(band, voxel_xyz))
    local_edge = np.empty((len(start), 4), np.int64)
    for ax in range(3):
        sel = axis == ax
        for k, off in enumerate(_RING[ax]):
            local_edge[sel, k] = mc.edge_id(ax, -np.array(off))
    sheet = labels[voxel_of, local_edge]
    vertex_keys, vertex_of = np.unique(voxel_of * 16 + sheet, return_inverse=True)
    vertex_of = vertex_of.reshape(-1, 4)
    vertex_voxel = vertex_keys // 16

    # QEF per vertex, accumulated over the crossings on its sheet's edges
    nv = len(vertex_keys)
    owner = vertex_of.reshape(-1)
    pts = np.repeat(cross, 4, axis=0)
    nrm = np.repeat(normal, 4, axis=0)
    ata = np.zeros((nv, 3, 3))
    np.add.at(ata, owner, nrm[:, :, None] * nrm[:, None, :])
    count = np.bincount(owner, minlength=nv).astype(float)
    mass = np.stack([np.bincount(owner, pts[:, i], nv) for i in range(3)], 1) / count[:, None]
    atb = np.zeros((nv, 3))
    np.add.at(atb, owner, nrm * ((nrm * (pts - mass[owner])).sum(1))[:, None])
    w, vec = np.linalg.eigh(ata)
    inv = np.where(w > TRUNCATE * w[:, -1:], 1.0 / np.maximum(w, 1e-30), 0.0)
    x = mass + np.einsum("nij,nj,nkj,nk->ni", vec, inv, vec, atb)
    cell_lo = grid.lo + voxel_xyz[vertex_voxel] * h
    vertices = np.clip(x, cell_lo, cell_lo + h)

    # quads: the ring runs counter-clockwise about +axis; flip where the edge leaves the solid
    q = vertex_of
    flip = v0 >= 0                      # start outside, end inside: outside lies towards -axis
    q = np.where(flip[:, None], q[:, ::-1], q)
    # split along the shorter diagonal for better triangles
    d02 = np.linalg.norm(vertices[q[:, 0]] - vertices[q[:, 2]], axis=1)
    d13 = np.linalg.norm(vertices[q[:, 1]] - vertices[q[:, 3]], axis=1)
    use02 = d02 <= d13
    t1 = np.where(use02[:, None], q[:, [0, 1, 2]], q[:, [0, 1, 3]])
    t2 = np.where(use02[:, None], q[:, [0, 2, 3]], q[:, [1, 2, 3]])
    faces = np.concatenate([t1, t2])
    return vertices, faces.astype(np.int64)
