"""How far a mesh is from the scene's true surface, measured against the analytic SDF.

Accuracy: points sampled on the mesh (area-weighted), each scored by |sdf| there (exact for
exact distances; a lower bound on the true distance where the scene uses bound distances).
Completeness: points on the true surface (random points in the narrow band projected onto the
zero set by Newton steps p -= d grad / |grad|^2, kept where |d| is tiny), each scored by its
distance to the mesh. Hausdorff is the worse of the two maxima, Chamfer-L1 the mean of the means.
"""
from __future__ import annotations

import numpy as np


def topology(vertices: np.ndarray, faces: np.ndarray) -> dict:
    """Counts, watertightness (every edge in exactly two triangles), consistent winding (those
    two use it in opposite directions), enclosed volume (positive: normals point outwards), area.

    Two sorts of the 3F edge keys in numpy (the compiled kernel this replaced was ~4x faster,
    but loading numba cost a whole export more than the sorts: see sparse.py).
    """
    v = np.ascontiguousarray(vertices, np.float64).reshape(-1, 3)
    f = np.ascontiguousarray(faces, np.int64).reshape(-1, 3)
    n = max(len(v), 1)
    src, dst = f.reshape(-1), f[:, [1, 2, 0]].reshape(-1)
    # one sort decides the usual case: undirected key and direction bit; a closed, consistent
    # mesh gives runs of exactly two keys per edge, one in each direction
    edge = (np.minimum(src, dst) * n + np.maximum(src, dst)) * 2 + (src > dst)
    edge.sort()
    if (len(edge) % 2 == 0 and np.array_equal(edge[0::2] + 1, edge[1::2])
            and not np.any(edge[0::2] & 1) and not np.any(edge[2::2] >> 1 == edge[1:-1:2] >> 1)):
        watertight = consistent = True
    else:
        directed = np.sort(src * n + dst)
        consistent = not np.any(directed[1:] == directed[:-1])   # each directed edge once
        both = edge >> 1
        # watertight: the undirected keys come in runs of exactly two
        watertight = (len(both) % 2 == 0 and np.array_equal(both[0::2], both[1::2])
                      and not np.any(both[2::2] == both[1:-1:2]))
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    cross = np.cross(b - a, c - a)
    volume = float(np.einsum("ij,ij->", a, cross)) / 6.0
    area = float(np.linalg.norm(cross, axis=1).sum()) / 2.0
    return {"vertices": int(len(v)), "triangles": int(len(f)),
            "watertight": bool(len(f)) and bool(watertight),
            "winding_consistent": bool(consistent), "volume": volume,
            "area": area, "outward": volume > 0}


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


def _areas_and_centroids(v, f):
    """Twice each triangle's area (F,) and its centroid (F, 3)."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return np.linalg.norm(np.cross(b - a, c - a), axis=1), (a + b + c) / 3.0


def project_to_surface(field, points: np.ndarray, scale: float, voxel: float,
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
                     k: int = 8, chunk: int = 8192, face_voxel=None, grid=None) -> np.ndarray:
    """Distance from each point to the mesh.

    With face_voxel (the voxel each triangle of a marching-cubes mesh came from) and its grid:
    exact for every point within a voxel of the mesh, from the triangles of the 27 voxels
    around it (a triangle lies in its closed voxel, so one nearer than a voxel is among them);
    the rest, and meshes without face_voxel, go to the k-d tree below.
    """
    points = np.asarray(points, np.float64).reshape(-1, 3)
    vertices = np.ascontiguousarray(vertices, np.float64)
    faces = np.ascontiguousarray(faces, np.int64)
    out = np.full(len(points), np.inf)
    todo = np.arange(len(points))
    if face_voxel is not None and len(faces) and len(points):
        out = _near_voxels(points, vertices, faces, np.asarray(face_voxel, np.int64), grid)
        todo = np.flatnonzero(~(out < grid.voxel))
    if len(todo):
        out[todo] = _tree_distance(points[todo], vertices, faces, k, chunk)
    return out


_OFFSETS = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)])


def _near_voxels(points, vertices, faces, face_voxel, grid, chunk: int = 1 << 18):
    """Distance to the nearest triangle among those of the 27 voxels around each point
    (inf where there are none). The point's own voxel first; then only the neighbours whose box
    is nearer than that (true-surface points sit ~0.05 voxel from the mesh: mostly none)."""
    n = np.asarray(grid.cells, np.int64) + 2          # keys of voxels -1 .. cells

    def key(xyz):
        xyz = np.clip(xyz, -1, n - 2) + 1
        return (xyz[..., 0] * n[1] + xyz[..., 1]) * n[2] + xyz[..., 2]

    fkey = key(face_voxel)
    order = np.argsort(fkey, kind="stable")
    sorted_keys = fkey[order]
    local = (points - grid.lo) / grid.voxel
    home = np.floor(local).astype(np.int64)
    best = np.full(len(points), np.inf)

    def search(point, voxel):
        """best[point] = min(best, distance to the triangles of voxel), for pairs of arrays."""
        wanted = key(voxel)
        first = np.searchsorted(sorted_keys, wanted, "left")
        count = np.searchsorted(sorted_keys, wanted, "right") - first
        keep = count > 0
        point, first, count = point[keep], first[keep], count[keep]
        rows = np.repeat(np.arange(len(count)), count)
        tri = order[np.repeat(first - np.cumsum(count) + count, count) + np.arange(len(rows))]
        who = point[rows]
        d = np.empty(len(tri))
        for s in range(0, len(tri), chunk):
            t = vertices[faces[tri[s:s + chunk]]]
            p = points[who[s:s + chunk]]
            q = closest_point_on_triangles(p, t[:, 0], t[:, 1], t[:, 2])
            d[s:s + chunk] = np.sqrt(((q - p) ** 2).sum(-1))
        if len(d):        # `point` ascends (an arange, or np.nonzero's row order), so does who
            starts = np.flatnonzero(np.r_[True, who[1:] != who[:-1]])
            mine = who[starts]
            best[mine] = np.minimum(best[mine], np.minimum.reduceat(d, starts))

    search(np.arange(len(points)), home)
    inside = local - home                              # in [0, 1): the point in its voxel
    gap = np.stack([np.zeros_like(inside), inside, 1 - inside], 0)    # offsets 0, -1, +1
    pick = np.where(_OFFSETS == -1, 1, np.where(_OFFSETS == 1, 2, 0))
    box = np.sqrt(sum(gap[pick[:, a], :, a].T ** 2 for a in range(3))) * grid.voxel  # (P, 27)
    box[:, 13] = np.inf                                # the home voxel, done
    point, offset = np.nonzero(box < best[:, None])
    if len(point):
        search(point, home[point] + _OFFSETS[offset])
    return best


def _tree_distance(points, vertices, faces, k, chunk):
    """Exact over the k triangles with nearest centroids: never below the true distance, equal
    to it unless the nearest triangle's centroid is not among the k nearest (only possible
    next to very uneven triangles)."""
    from scipy.spatial import cKDTree
    area, centroid = _areas_and_centroids(vertices, faces)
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


def measure(field, vertices: np.ndarray, faces: np.ndarray, truth: np.ndarray,
            voxel: float, n: int = 20_000, seed: int = 0, face_voxel=None, grid=None) -> dict:
    """Two-sided distances between mesh and true surface; `truth` are true-surface points.

    Whatever cannot be measured is said in ``unmeasured`` rather than raised (no true-surface
    point landed, e.g. a voxel as large as the scene): the mesh is not lost over its report.
    """
    rng = np.random.default_rng(seed)
    if len(faces) == 0:
        raise ValueError("the mesh has no triangles to measure")
    on_mesh = sample_surface(vertices, faces, n, rng)
    accuracy = np.abs(field.distance(on_mesh, precise=True))
    accuracy = accuracy[np.isfinite(accuracy)]
    completeness = (distance_to_mesh(truth, vertices, faces, face_voxel=face_voxel, grid=grid)
                    if len(truth) else np.zeros(0))
    out = {"samples": [int(len(accuracy)), int(len(truth))]}
    unmeasured = []
    if len(accuracy):
        out.update(accuracy_mean=float(accuracy.mean()), accuracy_max=float(accuracy.max()))
    else:
        unmeasured.append("accuracy (the field is not finite at any point sampled on the mesh)")
    if len(completeness):
        out.update(completeness_mean=float(completeness.mean()),
                   completeness_max=float(completeness.max()))
    else:
        unmeasured.append("completeness (no sample landed on the true surface: "
                          "try a smaller voxel)")
    if not unmeasured:
        worst = max(out["accuracy_max"], out["completeness_max"])
        out.update(hausdorff=float(worst), hausdorff_voxels=float(worst / voxel),
                   chamfer_l1=float((out["accuracy_mean"] + out["completeness_mean"]) / 2))
    else:
        out["unmeasured"] = unmeasured
    return out


def true_surface(field, voxels: np.ndarray, grid, n: int = 20_000, seed: int = 1):
    rng = np.random.default_rng(seed)
    scale = float(np.max(grid.hi - grid.lo))
    return project_to_surface(field, band_points(voxels, grid, n, rng), scale, grid.voxel)
