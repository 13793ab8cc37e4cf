"""How far a mesh is from the scene's true surface, measured against the analytic SDF.

Accuracy: points sampled on the mesh (area-weighted), each scored by |sdf| there (exact for
exact distances; a lower bound on the true distance where the scene uses bound distances).
Completeness: points on the true surface (random points in the narrow band projected onto the
zero set by Newton steps p -= d grad / |grad|^2, kept where |d| is tiny), each scored by its
distance to the mesh. Hausdorff is the worse of the two maxima, Chamfer-L1 the mean of the means.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .field import SceneField


def topology(vertices: np.ndarray, faces: np.ndarray) -> dict:
    """Counts, watertightness (every edge in exactly two triangles), consistent winding (those
    two use it in opposite directions), enclosed volume (positive: normals point outwards), area.
    """
    v = np.ascontiguousarray(vertices, np.float64)
    f = np.ascontiguousarray(faces, np.int64)
    watertight, consistent, volume, area = _topology(v, f)
    return {"vertices": int(len(v)), "triangles": int(len(f)),
            "watertight": bool(len(f)) and bool(watertight),
            "winding_consistent": bool(consistent), "volume": float(volume),
            "area": float(area), "outward": float(volume) > 0}


@njit(cache=True)
def _topology(v, f):
    """(watertight, consistent, volume, area): directed edges grouped by their first vertex
    (counting sort), then each edge's uses and its reverse's looked up among a few neighbours."""
    n = len(v)
    start = np.zeros(n + 1, np.int64)
    for t in range(len(f)):
        for k in range(3):
            start[f[t, k] + 1] += 1
    for i in range(n):
        start[i + 1] += start[i]
    nxt = start[:-1].copy()
    dst = np.empty(3 * len(f), np.int64)
    volume = 0.0
    area = 0.0
    for t in range(len(f)):
        for k in range(3):
            s = f[t, k]
            dst[nxt[s]] = f[t, (k + 1) % 3]
            nxt[s] += 1
        a, b, c = f[t, 0], f[t, 1], f[t, 2]
        ux, uy, uz = v[b, 0] - v[a, 0], v[b, 1] - v[a, 1], v[b, 2] - v[a, 2]
        wx, wy, wz = v[c, 0] - v[a, 0], v[c, 1] - v[a, 1], v[c, 2] - v[a, 2]
        cx, cy, cz = uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx
        volume += (v[a, 0] * cx + v[a, 1] * cy + v[a, 2] * cz) / 6.0
        area += np.sqrt(cx * cx + cy * cy + cz * cz) / 2.0
    watertight = True
    consistent = True
    for s in range(n):
        for i in range(start[s], start[s + 1]):
            d = dst[i]
            same = 0
            for j in range(start[s], start[s + 1]):
                same += dst[j] == d
            back = 0
            if d != s:
                for j in range(start[d], start[d + 1]):
                    back += dst[j] == s
            if same != 1:
                consistent = False
            if same + back != 2:   # an undirected edge in exactly two triangles
                watertight = False
    return watertight, consistent, volume, area


def sample_surface(vertices: np.ndarray, faces: np.ndarray, n: int, rng) -> np.ndarray:
    """n points uniformly by area on the triangles."""
    area, _ = _areas_and_centroids(np.ascontiguousarray(vertices, np.float64),
                                   np.ascontiguousarray(faces, np.int64))
    cdf = np.cumsum(area)
    tri = np.minimum(np.searchsorted(cdf, rng.random(n) * cdf[-1], side="right"), len(faces) - 1)
    a, b, c = (vertices[faces[tri, i]] for i in range(3))
    u, v = rng.random(n), rng.random(n)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    return a + u[:, None] * (b - a) + v[:, None] * (c - a)


@njit(cache=True)
def _areas_and_centroids(v, f):
    """Twice each triangle's area (F,) and its centroid (F, 3), without (F, 3, 3) temporaries."""
    area = np.empty(len(f))
    centroid = np.empty((len(f), 3))
    for t in range(len(f)):
        a, b, c = f[t, 0], f[t, 1], f[t, 2]
        ux, uy, uz = v[b, 0] - v[a, 0], v[b, 1] - v[a, 1], v[b, 2] - v[a, 2]
        wx, wy, wz = v[c, 0] - v[a, 0], v[c, 1] - v[a, 1], v[c, 2] - v[a, 2]
        cx, cy, cz = uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx
        area[t] = np.sqrt(cx * cx + cy * cy + cz * cz)
        for k in range(3):
            centroid[t, k] = (v[a, k] + v[b, k] + v[c, k]) / 3.0
    return area, centroid


def project_to_surface(field: SceneField, points: np.ndarray, scale: float, voxel: float,
                       steps: int = 6) -> np.ndarray:
    """Newton-project points onto the zero set; returns those that landed on the boundary.

    Landed: |d| < 1e-6 scale. On the boundary: the field is positive a quarter voxel outwards
    and negative a quarter voxel inwards, which drops points on faces where two solids touch
    (d = 0 there with the solid on both sides: no surface, nothing for a mesh to match).
    """
    p = np.asarray(points, float).copy()
    for i in range(steps):
        d, _, g = field.attributes(p, precise=i >= steps - 2, colour=False)
        g2 = np.maximum((g * g).sum(1), 1e-12)
        p -= (d / g2)[:, None] * g
    d, _, g = field.attributes(p, precise=True, colour=False)
    n = g / np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-12)
    ok = np.abs(d) < 1e-6 * scale
    ok &= field.distance(p + n * voxel / 4, precise=True) > 0
    ok &= field.distance(p - n * voxel / 4, precise=True) < 0
    return p[ok]


def closest_point_on_triangles(p, a, b, c):
    """Closest points to p (N, 3) on triangles (a, b, c) (N, 3) each (Ericson, RTCD 5.1.5)."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = (ab * ap).sum(-1), (ac * ap).sum(-1)
    bp = p - b
    d3, d4 = (ab * bp).sum(-1), (ac * bp).sum(-1)
    cp = p - c
    d5, d6 = (ab * cp).sum(-1), (ac * cp).sum(-1)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    denom = va + vb + vc
    denom = np.where(np.abs(denom) < 1e-300, 1e-300, denom)
    v, w = vb / denom, vc / denom
    out = a + ab * v[..., None] + ac * w[..., None]          # inside the face

    def put(mask, value):
        nonlocal out
        out = np.where(mask[..., None], value, out)

    with np.errstate(divide="ignore", invalid="ignore"):
        # edges, then vertices, so the vertex regions win where they overlap
        t = np.clip((d4 - d3) / ((d4 - d3) + (d5 - d6)), 0, 1)
        put((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), b + (c - b) * t[..., None])
        t = np.clip(d2 / (d2 - d6), 0, 1)
        put((vb <= 0) & (d2 >= 0) & (d6 <= 0), a + ac * t[..., None])
        t = np.clip(d1 / (d1 - d3), 0, 1)
        put((vc <= 0) & (d1 >= 0) & (d3 <= 0), a + ab * t[..., None])
    put((d6 >= 0) & (d5 <= d6), c)
    put((d3 >= 0) & (d4 <= d3), b)
    put((d1 <= 0) & (d2 <= 0), a)
    return out


def distance_to_mesh(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray,
                     k: int = 8, chunk: int = 8192) -> np.ndarray:
    """Distance from each point to the mesh: exact over the k triangles with nearest centroids.

    Never below the true distance; equal to it unless the nearest triangle's centroid is not
    among the k nearest centroids (only possible next to very uneven triangles).
    """
    from scipy.spatial import cKDTree
    vertices = np.ascontiguousarray(vertices, np.float64)
    area, centroid = _areas_and_centroids(vertices, np.ascontiguousarray(faces, np.int64))
    # zero-area triangles add no surface and would divide by zero below
    keep = np.flatnonzero(area > 0)
    faces, centroid = faces[keep], centroid[keep]
    # unbalanced, uncompacted: half the build time for the same (exact) neighbours
    tree = cKDTree(centroid, balanced_tree=False, compact_nodes=False)
    k = min(k, len(faces))
    out = np.empty(len(points))
    for s in range(0, len(points), chunk):
        p = points[s:s + chunk]
        _, idx = tree.query(p, k=k)
        idx = idx.reshape(len(p), k)
        t = vertices[faces[idx]]
        q = closest_point_on_triangles(p[:, None, :], t[..., 0, :], t[..., 1, :], t[..., 2, :])
        out[s:s + chunk] = np.sqrt(((q - p[:, None, :]) ** 2).sum(-1)).min(1)
    return out


def band_points(voxels: np.ndarray, grid, n: int, rng) -> np.ndarray:
    """n random points in the kept voxels (the band the surface runs through)."""
    pick = voxels[rng.integers(0, len(voxels), n)]
    return grid.lo + (pick + rng.random((n, 3))) * grid.voxel


def measure(field: SceneField, vertices: np.ndarray, faces: np.ndarray, truth: np.ndarray,
            voxel: float, n: int = 20_000, seed: int = 0) -> dict:
    """Two-sided distances between mesh and true surface; `truth` are true-surface points."""
    rng = np.random.default_rng(seed)
    if len(faces) == 0:
        raise ValueError("the mesh has no triangles to measure")
    on_mesh = sample_surface(vertices, faces, n, rng)
    accuracy = np.abs(field.distance(on_mesh, precise=True))
    completeness = distance_to_mesh(truth, vertices, faces)
    return {
        "hausdorff": float(max(accuracy.max(), completeness.max())),
        "hausdorff_voxels": float(max(accuracy.max(), completeness.max()) / voxel),
        "chamfer_l1": float((accuracy.mean() + completeness.mean()) / 2),
        "accuracy_mean": float(accuracy.mean()), "accuracy_max": float(accuracy.max()),
        "completeness_mean": float(completeness.mean()),
        "completeness_max": float(completeness.max()),
        "samples": [int(len(on_mesh)), int(len(truth))],
    }


def true_surface(field: SceneField, voxels: np.ndarray, grid, n: int = 20_000, seed: int = 1):
    rng = np.random.default_rng(seed)
    scale = float(np.max(grid.hi - grid.lo))
    return project_to_surface(field, band_points(voxels, grid, n, rng), scale, grid.voxel)
