"""Marching cubes over the band's blocks, welded into one indexed mesh.

Each block is meshed by scikit-image's Lewiner marching cubes (topologically consistent: a face's
ambiguity is decided from that face's four values alone, so neighbouring blocks agree). Vertices
on a block's faces appear in both neighbours; they are welded exactly by the grid edge they lie
on, an integer key, never by a distance tolerance.
"""
from __future__ import annotations

import numpy as np

from ..jobs import check
from .band import Band

# key = i << 43 | j << 23 | k << 3 | code; code 0-2: on the edge along that axis, 3: on a sample,
# 4: inside a cell (Lewiner's extra vertex for some ambiguous cases, never shared)
_ON_SAMPLE, _INSIDE = 3, 4
_NEAR_INTEGER = 1e-4     # in voxels; skimage's float32 positions are good to ~1e-6 here


def vertex_keys(coords: np.ndarray) -> np.ndarray:
    """Integer keys of vertices at grid coordinates (N, 3) (in voxels from the grid's origin)."""
    r = np.rint(coords)
    frac = np.abs(coords - r) > _NEAR_INTEGER
    nfrac = frac.sum(1)
    base = np.where(frac, np.floor(coords), r).astype(np.int64)
    code = np.where(nfrac == 0, _ON_SAMPLE, np.where(nfrac == 1, np.argmax(frac, 1), _INSIDE))
    return (base[:, 0] << 43) | (base[:, 1] << 23) | (base[:, 2] << 3) | code.astype(np.int64)


def weld(coords: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge vertices with equal keys; drop faces that collapse."""
    keys = vertex_keys(coords)
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    faces = inverse.reshape(-1)[faces]
    ok = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    return coords[first], faces[ok]


def marching_cubes_band(band: Band, progress=None, cancel=None, progress_span=(0.0, 1.0)):
    """(vertices in world units (V, 3), faces (F, 3) int64), welded, normals pointing outwards."""
    from skimage.measure import marching_cubes
    grid, b = band.grid, band.grid.block
    v = band.values.reshape(len(band.values), -1)
    active = np.flatnonzero(band.active & (v.min(1) < 0) & (v.max(1) > 0))
    all_verts, all_faces, count = [], [], 0
    a, span = progress_span[0], progress_span[1] - progress_span[0]
    for n, i in enumerate(active):
        if n % 256 == 0:
            check(cancel)
            if progress:
                progress(a + span * n / max(len(active), 1), f"marching cubes {n}/{len(active)}")
        verts, faces, _, _ = marching_cubes(band.values[i], 0.0, gradient_direction="descent")
        all_verts.append(verts.astype(np.float64) + band.blocks[i] * b)
        all_faces.append(faces.astype(np.int64) + count)
        count += len(verts)
    if not all_verts:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    coords, faces = weld(np.concatenate(all_verts), np.concatenate(all_faces))
    return grid.lo + coords * grid.voxel, faces
