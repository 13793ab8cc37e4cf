"""The GL path's narrow band and marching cubes: numpy array passes around the shader's samples.

The compiled band (``band.py``, numba) is cheapest per sample, but loading numba and its cached
kernels costs 0.8-1.1 s of a whole ``sdfnet export`` here, more than the mesh itself at the
default resolution. This path needs only numpy: cells of 4·2^m voxels are tested at their
centre as in ``band.py`` (|d| > the half-diagonal + 2 % means no surface in the cell), kept
cells split in eight down to leaves of LEAF voxels, and the shader evaluates each kept leaf's
whole (LEAF + 1)³ lattice in one dispatch (``GLField.cells``: ~2x the samples the compiled band
takes, at several times torch's rate per sample). A leaf's samples on a face it shares with a
neighbour are evaluated by both, from the same double-precision grid point, so both see the same
values and the mesh closes. A voxel the surface crosses lies in a leaf whose ball test keeps it,
so the surface voxels are exactly a dense grid's.

Marching cubes uses ``mc_table``'s rows (case + asymptotic decider, as ``extract.py``) and
welds by grid edge: a vertex is keyed by (sample at the edge's lower end, axis), so every voxel
around an edge gets the same vertex; vertices landing exactly on a sample are merged there.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..jobs import check
from . import mc_table as mc
from .grid import Grid, cell_radius

LEAF = 4                      # voxels per leaf edge: 125 samples per leaf, 64 voxels
_CHILDREN = np.array([(i, j, k) for i in (0, 1) for j in (0, 1) for k in (0, 1)])


@dataclass
class Leaves:
    """What the sparse band found: kept leaves and the surface voxels inside them."""
    grid: Grid
    corner: np.ndarray         # (K, 3) int64: kept leaves' lower corners, in voxels
    values: np.ndarray         # (K, LEAF+1, LEAF+1, LEAF+1) float32: their samples
    voxels: np.ndarray         # (N, 3) int64: surface voxels (corner signs differ)
    corner_values: np.ndarray  # (N, 8) float32: their corners' values (corner x + 2y + 4z)
    case: np.ndarray           # (N,) uint8: bit c set where corner c is inside
    samples: int               # field evaluations spent
    mean_shapes: float         # shapes per evaluation (the full fold: nothing is culled)
    plan: object = None        # the compiled band's culling plan; none here


def sparse_band(field, grid: Grid, progress=None, cancel=None) -> Leaves:
    """Leaves of LEAF voxels the surface may cross, their samples, and the surface voxels."""
    h = grid.voxel
    n = np.asarray(grid.cells, np.int64)
    m = max(0, int(math.ceil(math.log2(max(int(n.max()) / LEAF, 1)))) - 2)
    size = LEAF << m
    corner = np.stack(np.meshgrid(*[np.arange(0, c, size) for c in n], indexing="ij"),
                      -1).reshape(-1, 3).astype(np.int64)
    samples = 0
    while True:
        check(cancel)
        d = field.distance((grid.lo + (corner + size / 2) * h).astype(np.float32))
        samples += len(corner)
        corner = corner[np.abs(d) <= cell_radius(size * h, h)]
        if progress:
            progress(0.5 * (1 - size / (LEAF << m)) if m else 0.5,
                     f"band: {len(corner)} cells of {size} voxels")
        if size == LEAF:
            break
        size //= 2
        corner = (corner[:, None, :] + _CHILDREN[None] * size).reshape(-1, 3)
        corner = corner[np.all(corner < n, axis=1)]
    check(cancel)
    values = field.cells(corner, LEAF + 1, grid.lo, h)
    samples += values.size
    voxels, corner_values, case = _surface_voxels(corner, values)
    if progress:
        progress(1.0, f"band: {len(voxels)} surface voxels, {samples} samples")
    return Leaves(grid=grid, corner=corner, values=values, voxels=voxels,
                  corner_values=corner_values, case=case, samples=int(samples),
                  mean_shapes=float(len(field.shapes)))


def _surface_voxels(corner: np.ndarray, values: np.ndarray):
    """(voxels (N, 3), corner values (N, 8), case (N,)) of the leaves' voxels whose corner
    signs differ."""
    L = LEAF
    inside = values < 0
    case = np.zeros((len(corner), L, L, L), np.uint8)
    for c, (x, y, z) in enumerate(mc.CORNERS):
        case |= inside[:, x:x + L, y:y + L, z:z + L].astype(np.uint8) << np.uint8(c)
    flat = case.reshape(-1)
    hit = np.flatnonzero((flat != 0) & (flat != 255))
    leaf, local = np.divmod(hit, L ** 3)
    xyz = np.stack([local // (L * L), local // L % L, local % L], 1)
    corner_values = np.empty((len(hit), 8), np.float32)
    for c, (x, y, z) in enumerate(mc.CORNERS):
        corner_values[:, c] = values[leaf, xyz[:, 0] + x, xyz[:, 1] + y, xyz[:, 2] + z]
    return corner[leaf] + xyz, corner_values, flat[hit]


def table_rows(case: np.ndarray, cv: np.ndarray, ambiguous: np.ndarray) -> np.ndarray:
    """Table row of each voxel: 64 case + one bit per ambiguous face whose inside corners are
    joined (the inside diagonal's |product| is the larger), as extract._rows."""
    c = case.astype(np.int64)
    row = c * 64
    amb = ambiguous[case]
    for f, (q0, q1, q2, q3) in enumerate(mc.FACE_CORNERS):
        i0, i1 = c >> q0 & 1, c >> q1 & 1
        diagonal = amb & (i0 != i1) & (i0 == (c >> q2 & 1)) & (i1 == (c >> q3 & 1))
        p02 = np.abs(cv[:, q0] * cv[:, q2])
        p13 = np.abs(cv[:, q1] * cv[:, q3])
        joined = np.where(i0 == 1, p02 > p13, p13 > p02)
        row |= (diagonal & joined).astype(np.int64) << f
    return row


def marching_cubes_leaves(band: Leaves, progress=None, cancel=None):
    """(vertices (V, 3) world units, faces (F, 3) int64, face_voxel (F, 3) int64: the voxel
    each triangle came from), welded, wound outwards."""
    grid, tb = band.grid, mc.table()
    if not len(band.voxels):
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros((0, 3), np.int64)
    vox, cv, case = band.voxels, band.corner_values, band.case
    row = table_rows(case, cv, tb.ambiguous)
    check(cancel)
    # one vertex per cut grid edge, keyed by (sample at its lower end, axis)
    vi, e = np.nonzero(tb.cut[case])
    s = np.asarray(grid.cells, np.int64) + 1
    stride = np.array([s[1] * s[2], s[2], 1])
    lower = vox[:, 0] * stride[0] + vox[:, 1] * stride[1] + vox[:, 2]   # numpy's int matmul is slow
    edge_key = (mc.CORNERS[mc.EDGE_LO] @ stride) * 3 + mc.EDGE_AXIS   # per edge, from corner 0
    key = lower[vi] * 3 + edge_key[e]
    _, first, vertex = np.unique(key, return_index=True, return_inverse=True)
    fi, fe = vi[first], e[first]
    v0 = cv[fi, mc.EDGE_LO[fe]].astype(np.float64)
    v1 = cv[fi, mc.EDGE_HI[fe]].astype(np.float64)
    t = v0 / (v0 - v1)
    x = (vox[fi] + mc.CORNERS[mc.EDGE_LO[fe]]).astype(np.float64)
    x[np.arange(len(fe)), mc.EDGE_AXIS[fe]] += t
    coords = np.asarray(grid.lo, np.float64) + x * float(grid.voxel)
    base = key[first] // 3               # the lower sample; the upper is one step along axis
    step = stride[mc.EDGE_AXIS[fe]]
    on_sample = np.where(t == 0.0, base, np.where(t == 1.0, base + step, -1))
    ids = np.full((len(vox), 13), -1, np.int64)
    ids[vi, e] = vertex.reshape(-1)
    # loops triangulated around an extra vertex at the mean of their edges' vertices
    loop = tb.centre[row]
    centred = np.flatnonzero(loop.any(1))
    if len(centred):
        mask = loop[centred]
        pts = coords[np.where(mask, ids[centred, :12], 0)] * mask[..., None]
        extra = pts.sum(1) / mask.sum(1, keepdims=True)
        ids[centred, 12] = len(coords) + np.arange(len(centred))
        coords = np.concatenate([coords, extra])
        on_sample = np.concatenate([on_sample, np.full(len(centred), -1)])
    check(cancel)
    count = tb.count[row].astype(np.int64)
    # the used table slots only (3 per triangle), not the table's full width per voxel
    owner = np.repeat(np.arange(len(vox)), 3 * count)
    slot = np.arange(len(owner)) - np.repeat(np.cumsum(3 * count) - 3 * count, 3 * count)
    faces = ids[owner, tb.edges[row[owner], slot]].reshape(-1, 3)
    face_voxel = np.repeat(vox, count, axis=0)
    merged = np.flatnonzero(on_sample >= 0)
    if len(merged):
        coords, faces, kept = merge_on_samples(coords, faces, merged, on_sample[merged])
        face_voxel = face_voxel[kept]
    if progress:
        progress(1.0, f"marching cubes: {len(faces)} triangles")
    return coords, faces, face_voxel


def merge_on_samples(coords, faces, vertex, sample):
    """Vertices sitting exactly on one sample become one; collapsed triangles go. Returns
    (coords, faces, which of the given faces were kept)."""
    target = np.arange(len(coords))
    _, first, inverse = np.unique(sample, return_index=True, return_inverse=True)
    target[vertex] = vertex[first][inverse.reshape(-1)]
    faces = target[faces]
    ok = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    faces = faces[ok]
    kept = np.zeros(len(coords), bool)
    kept[faces.reshape(-1)] = True
    renumber = np.cumsum(kept) - 1
    return coords[kept], renumber[faces], ok
