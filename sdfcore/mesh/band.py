"""The narrow band: evaluate the field only at the corners of voxels the surface can cross.

Coarse to fine: a cell of half-diagonal r whose centre distance exceeds r holds no surface
(a distance, or a bound that underestimates it, of |d| > r at the centre means the ball of
radius r is free of the zero set), so it is dropped with everything inside it. Kept cells split
in eight down to cells of two voxels. A cell of 2^k >= 2 voxels has its centre on a grid sample,
so the centre tests below block size are samples the mesh may need anyway and are kept.

In a kept two-voxel cell each voxel has two opposite corners known after its cell's eight
corners are evaluated: the cell's corner and its centre. Two balls of radius r at opposite
corners of a unit cube cover it when r >= sqrt(5)/2 (the farthest points from both are the
hexagon vertices (1, 1/2, 0) of the bisecting plane), one alone when r >= sqrt(3); a voxel so
covered, with both signs equal, holds no surface and its other six corners are never evaluated.
Every other voxel gets all eight corners; those whose corner signs differ are the voxels
marching cubes meshes, exactly the voxels a dense grid would give it.

Samples live in 4x4x4-sample pages (one per 4-voxel cell that holds a needed sample), found
through a dense page table of the grid's 4-voxel cells, so no sorting or hashing is needed. The
bookkeeping is compiled (numba): each step is one pass over the cells or the pages. Blocks are
ordered by their culled fold, children follow their parents and pages are numbered fold by fold,
so every batch of samples handed to the evaluator is one contiguous run per fold.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..jobs import check
from .field import Plan, SceneField
from .grid import SLACK, Grid, cell_radius
from .mc_table import CORNERS

MIN_FOLD_BLOCKS = 4    # folds used by fewer blocks are evaluated through the full fold instead:
#                        one call instead of many tiny ones (torch costs ~0.3 ms a call)
_CHILDREN = np.array([(i, j, k) for i in (0, 1) for j in (0, 1) for k in (0, 1)])
_TWO_BALLS = math.sqrt(5) / 2
_ONE_BALL = math.sqrt(3)


@dataclass
class Band:
    grid: Grid
    voxels: np.ndarray         # (N, 3) int32: voxels whose corner signs differ (the surface's)
    corners: np.ndarray        # (N, 8) int64: their corners' rows in `values` (corner x+2y+4z)
    values: np.ndarray         # (P,) float32: every evaluated sample, exact near the surface
    case: np.ndarray           # (N,) uint8: bit c set where corner c is inside (value < 0)
    samples: int               # field evaluations spent (all levels)
    mean_shapes: float         # shapes per evaluation after culling
    plan: Plan | None = None   # the fold of each of the grid's blocks (dense), exact near the
    #                            surface in that block: for colours and normals at the vertices

    def rows_of(self, voxels: np.ndarray) -> np.ndarray:
        """Rows of `voxels` (M, 3) in `self.voxels`, -1 for voxels the surface does not cross."""
        n = np.asarray(self.grid.cells, np.int64)
        stride = np.array([n[1] * n[2], n[2], 1])
        keys = _linear(self.voxels.astype(np.int64), stride)
        want = _linear(np.asarray(voxels, np.int64), stride)
        order = np.argsort(keys)
        sorted_keys = keys[order]
        pos = np.clip(np.searchsorted(sorted_keys, want), 0, len(keys) - 1)
        found = sorted_keys[pos] == want if len(keys) else np.zeros(len(want), bool)
        return np.where(found, order[pos], -1)


def _linear(xyz: np.ndarray, stride) -> np.ndarray:
    """Row-major index of integer points (N, 3); numpy's integer matmul is slow."""
    return xyz[:, 0] * stride[0] + xyz[:, 1] * stride[1] + xyz[:, 2] * stride[2]


_radius = cell_radius


# --- compiled kernels -------------------------------------------------------------------------
# Child c of a cell and voxel v of a 2-cell are numbered 4x + 2y + z (x slowest); corner c of a
# voxel is numbered x + 2y + 4z, as in mc_table.

@njit(cache=True)
def _centres(corner, half, lo, h):
    """float32 world points of the samples corner + half (M, 3)."""
    out = np.empty((len(corner), 3), np.float32)
    for i in range(len(corner)):
        for a in range(3):
            out[i, a] = (corner[i, a] + half) * h + lo[a]
    return out


@njit(cache=True)
def _split(corner, fold, block, d, radius, s):
    """Children (size s) of the cells whose |d| <= radius, in parent order, with their folds
    and blocks; and the kept cells' centres (corner + s) with their values."""
    n = 0
    for i in range(len(d)):
        if abs(d[i]) <= radius:
            n += 1
    child = np.empty((8 * n, 3), np.int32)
    child_fold = np.empty(8 * n, np.int64)
    child_block = np.empty(8 * n, np.int64)
    centre = np.empty((n, 3), np.int32)
    centre_value = np.empty(n, np.float32)
    k = 0
    for i in range(len(d)):
        if abs(d[i]) <= radius:
            for a in range(3):
                centre[k // 8, a] = corner[i, a] + s
            centre_value[k // 8] = d[i]
            for c in range(8):
                child[k, 0] = corner[i, 0] + (c >> 2 & 1) * s
                child[k, 1] = corner[i, 1] + (c >> 1 & 1) * s
                child[k, 2] = corner[i, 2] + (c & 1) * s
                child_fold[k] = fold[i]
                child_block[k] = block[i]
                k += 1
    return child, child_fold, child_block, centre, centre_value


@njit(cache=True)
def _page_index(table, n1, n2, x, y, z):
    """Row of grid sample (x, y, z) in the page store, -1 when its page does not exist."""
    p = table[((x >> 2) * n1 + (y >> 2)) * n2 + (z >> 2)]
    if p < 0:
        return np.int64(-1)
    return np.int64(p) * 64 + (x & 3) * 16 + (y & 3) * 4 + (z & 3)


@njit(cache=True)
def _pages(corner, n_pages, block, nb, block_fold, n_folds):
    """The page table (dense over 4-voxel cells, -1 where no page), each page's lower sample
    (P, 3) and the first row of each fold's pages (n_folds + 1,): pages numbered fold by fold."""
    n0, n1, n2 = n_pages[0], n_pages[1], n_pages[2]
    table = np.full(n0 * n1 * n2, -1, np.int32)
    for i in range(len(corner)):          # the cell's 3x3x3 lattice spills into the next page
        x, y, z = corner[i, 0], corner[i, 1], corner[i, 2]
        for px in range(x >> 2, ((x + 2) >> 2) + 1):
            for py in range(y >> 2, ((y + 2) >> 2) + 1):
                for pz in range(z >> 2, ((z + 2) >> 2) + 1):
                    table[(px * n1 + py) * n2 + pz] = 0
    page_fold = np.full(len(table), -1, np.int64)
    start = np.zeros(n_folds + 1, np.int64)
    for p in range(len(table)):
        if table[p] == 0:
            bx = min(p // (n1 * n2) * 4 // block, nb[0] - 1)
            by = min(p // n2 % n1 * 4 // block, nb[1] - 1)
            bz = min(p % n2 * 4 // block, nb[2] - 1)
            f = block_fold[(bx * nb[1] + by) * nb[2] + bz]
            page_fold[p] = f
            start[f + 1] += 1
    for f in range(n_folds):
        start[f + 1] += start[f]
    nxt = start[:-1].copy()
    xyz = np.empty((start[n_folds], 3), np.int32)
    for p in range(len(table)):
        f = page_fold[p]
        if f >= 0:
            q = nxt[f]
            nxt[f] += 1
            table[p] = q
            xyz[q, 0], xyz[q, 1], xyz[q, 2] = p // (n1 * n2) * 4, p // n2 % n1 * 4, p % n2 * 4
    return table, xyz, start * 64


@njit(cache=True)
def _store(values, table, n1, n2, points, d):
    """values[sample] = d where the sample's page exists (centre tests the band can reuse)."""
    for i in range(len(d)):
        r = _page_index(table, n1, n2, points[i, 0], points[i, 1], points[i, 2])
        if r >= 0:
            values[r] = d[i]


@njit(cache=True)
def _mark_lattice(need, corner, table, n1, n2, step):
    """Mark the lattice points corner + (0..2 by step)^3 of every cell."""
    for i in range(len(corner)):
        for a in range(0, 3, step):
            for b in range(0, 3, step):
                for c in range(0, 3, step):
                    need[_page_index(table, n1, n2, corner[i, 0] + a, corner[i, 1] + b,
                                     corner[i, 2] + c)] = True


@njit(cache=True)
def _lattice(table, n1, n2, x, y, z, rows):
    """rows[9a + 3b + c] = the row of sample (x + a, y + b, z + c), a, b, c in 0..2."""
    for a in range(3):
        pa = ((x + a) >> 2) * n1
        la = ((x + a) & 3) * 16
        for b in range(3):
            pb = (pa + ((y + b) >> 2)) * n2
            lb = la + ((y + b) & 3) * 4
            for c in range(3):
                rows[9 * a + 3 * b + c] = np.int64(table[pb + ((z + c) >> 2)]) * 64 + lb + ((z + c) & 3)


@njit(cache=True)
def _voxel_corner(v, c):
    """Index in a cell's 27 lattice samples (as `_lattice`) of corner c of its voxel v."""
    return 9 * ((v >> 2 & 1) + (c & 1)) + 3 * ((v >> 1 & 1) + (c >> 1 & 1)) + (v & 1) + (c >> 2 & 1)


@njit(cache=True)
def _prune(need, corner, table, n1, n2, values, two_balls, one_ball):
    """(M,) uint8, bit v set where voxel v of cell m may hold surface (see the module doc);
    marks the eight corners of each such voxel in `need`."""
    out = np.zeros(len(corner), np.uint8)
    rows = np.empty(27, np.int64)
    for i in range(len(corner)):
        _lattice(table, n1, n2, corner[i, 0], corner[i, 1], corner[i, 2], rows)
        centre = values[rows[13]]
        for v in range(8):
            vx, vy, vz = v >> 2 & 1, v >> 1 & 1, v & 1
            e = values[rows[18 * vx + 6 * vy + 2 * vz]]
            near = min(abs(e), abs(centre))
            far = max(abs(e), abs(centre))
            if (e < 0) == (centre < 0) and (near > two_balls or far > one_ball):
                continue
            out[i] |= np.uint8(1 << v)
            for c in range(8):
                need[rows[_voxel_corner(v, c)]] = True
    return out


@njit(cache=True)
def _todo(need, values):
    """Rows marked in `need` not evaluated yet (ascending: one run per fold); clears `need`."""
    n = 0
    for r in range(len(need)):
        if need[r] and np.isnan(values[r]):
            n += 1
    out = np.empty(n, np.int64)
    k = 0
    for r in range(len(need)):
        if need[r]:
            need[r] = False
            if np.isnan(values[r]):
                out[k] = r
                k += 1
    return out


@njit(cache=True)
def _sample_points(rows, page_xyz, lo, h):
    out = np.empty((len(rows), 3), np.float32)
    for i in range(len(rows)):
        p, local = rows[i] >> 6, rows[i] & 63
        out[i, 0] = (page_xyz[p, 0] + (local >> 4)) * h + lo[0]
        out[i, 1] = (page_xyz[p, 1] + (local >> 2 & 3)) * h + lo[1]
        out[i, 2] = (page_xyz[p, 2] + (local & 3)) * h + lo[2]
    return out


@njit(cache=True)
def _scatter(values, rows, d):
    for i in range(len(rows)):
        values[rows[i]] = d[i]


def _surface(corner, block, n_blocks, voxel_need, table, n1, n2, values):
    """The needed voxels whose corner signs differ: (voxels (N, 3), corner rows (N, 8), case)
    with the evaluated samples compacted (values (P',)), rows into them. Voxels come block by
    block in `block` order (stable), so their order does not depend on the culling. (Four
    kernels: as one, numba compiled it 1.5x slower.)"""
    compact, kept = _compact(values)
    cases, n = _cases(corner, voxel_need, table, n1, n2, values)
    voxels, rows, case = _surface_voxels(corner, _stable_order(block, n_blocks), voxel_need,
                                         table, n1, n2, cases, n, compact)
    return voxels, rows, case, kept


@njit(cache=True)
def _stable_order(key, n_keys):
    """Indices sorting `key` (values in 0..n_keys-1), stable: a counting sort."""
    first = np.zeros(n_keys + 1, np.int64)
    for i in range(len(key)):
        first[key[i] + 1] += 1
    for j in range(n_keys):
        first[j + 1] += first[j]
    order = np.empty(len(key), np.int64)
    for i in range(len(key)):
        order[first[key[i]]] = i
        first[key[i]] += 1
    return order


@njit(cache=True)
def _compact(values):
    """(new row of each evaluated sample, the evaluated values in order)."""
    compact = np.empty(len(values), np.int32)     # fewer than 2^31 samples
    kept = np.empty(len(values), np.float32)
    k = 0
    for r in range(len(values)):
        if not np.isnan(values[r]):
            compact[r] = k
            kept[k] = values[r]
            k += 1
    return compact, kept[:k].copy()


@njit(cache=True)
def _cases(corner, voxel_need, table, n1, n2, values):
    """(M, 8) marching-cubes case of each needed voxel of each cell, and how many are cut."""
    cases = np.zeros((len(corner), 8), np.uint8)
    rows = np.empty(27, np.int64)
    inside = np.empty(27, np.bool_)
    n = 0
    for i in range(len(corner)):
        if voxel_need[i] == 0:
            continue
        _lattice(table, n1, n2, corner[i, 0], corner[i, 1], corner[i, 2], rows)
        for q in range(27):
            inside[q] = values[rows[q]] < 0
        for v in range(8):
            if voxel_need[i] >> v & 1:
                case = 0
                for c in range(8):
                    if inside[_voxel_corner(v, c)]:
                        case |= 1 << c
                cases[i, v] = case
                if case != 0 and case != 255:
                    n += 1
    return cases, n


@njit(cache=True)
def _surface_voxels(corner, order, voxel_need, table, n1, n2, cases, n, compact):
    rows = np.empty(27, np.int64)
    voxels = np.empty((n, 3), np.int32)
    out_rows = np.empty((n, 8), np.int64)
    case_out = np.empty(n, np.uint8)
    k = 0
    for i in order:
        if voxel_need[i] == 0:
            continue
        _lattice(table, n1, n2, corner[i, 0], corner[i, 1], corner[i, 2], rows)
        for v in range(8):
            case = cases[i, v]
            if voxel_need[i] >> v & 1 and case != 0 and case != 255:
                vx, vy, vz = v >> 2 & 1, v >> 1 & 1, v & 1
                voxels[k, 0], voxels[k, 1], voxels[k, 2] = corner[i, 0] + vx, corner[i, 1] + vy, corner[i, 2] + vz
                for c in range(8):
                    out_rows[k, c] = compact[rows[_voxel_corner(v, c)]]
                case_out[k] = case
                k += 1
    return voxels, out_rows, case_out


# --- the band ---------------------------------------------------------------------------------

def _runs(fold_of_item: np.ndarray, n_folds: int) -> np.ndarray:
    """Start of each fold's run in a list sorted by fold, (n_folds + 1,)."""
    return np.searchsorted(fold_of_item, np.arange(n_folds + 1))


def build_band(field: SceneField, grid: Grid, progress=None, cancel=None, cull: bool = True,
               prune: bool = True) -> Band:
    """The band of `grid`. prune=False evaluates all 27 samples of every kept 2-voxel cell."""
    h, b = grid.voxel, grid.block
    if b & (b - 1) or b < 4:
        raise ValueError(f"block size must be a power of two of at least 4, got {b}")
    lo = np.asarray(grid.lo, np.float64)

    def report(f, msg):
        check(cancel)
        if progress:
            progress(f, msg)

    # 1. whole-block levels: cells of b * 2^level voxels, centres only, culled per cell
    nb = np.asarray(grid.blocks)
    levels = max(0, int(math.ceil(math.log2(max(nb.max(), 1)))) - 2)
    cells = np.stack(np.meshgrid(*[np.arange(t) for t in -(-nb // (1 << levels))],
                                 indexing="ij"), -1).reshape(-1, 3)
    samples = 0
    shape_evals = field.shape_evals
    whole = [field.full_fold]
    for level in range(levels, -1, -1):      # a few thousand cells: the full fold, one call
        size = b * (1 << level) * h
        d = field.distance_runs((grid.lo + (cells + 0.5) * size).astype(np.float32),
                                [0, len(cells)], whole)
        samples += len(cells)
        cells = cells[np.abs(d) <= _radius(size, h)]
        report(0.1 * (levels - level + 1) / (levels + 1), f"band: {len(cells)} cells")
        if level:
            cells = (cells[:, None, :] * 2 + _CHILDREN[None]).reshape(-1, 3)
            cells = cells[np.all(cells * (1 << (level - 1)) < nb, axis=1)]
    blocks = cells
    block_lo = grid.lo + blocks * b * h
    # one culling plan per block, exact for |d| below the largest test inside it; blocks outside
    # the band (whose faces a kept cell's samples can touch) get the full fold, and so do the
    # blocks of folds too rare to be worth a call of their own
    kept_plan = field.plan(block_lo, block_lo + b * h, _radius(b / 2 * h, h) + 2 * h, cull)
    folds = kept_plan.folds + [field.full_fold]
    full = len(folds) - 1
    fold = kept_plan.group_of_box.astype(np.int64)
    rare = np.bincount(fold, minlength=full) < MIN_FOLD_BLOCKS
    rare[[i for i, f in enumerate(kept_plan.folds) if f == field.full_fold]] = True
    fold = np.where(rare[fold], full, fold)
    order = np.argsort(fold, kind="stable")
    blocks, fold = blocks[order], fold[order]
    block_fold = np.full(int(np.prod(nb)), full, np.int64)
    block_fold[_linear(blocks, np.array([nb[1] * nb[2], nb[2], 1]))] = fold
    plan = Plan(block_fold, folds)

    def evaluate(points, fold_of_point):
        nonlocal samples
        samples += len(points)
        return field.distance_runs(points, _runs(fold_of_point, len(folds)), folds)

    # 2. sub-block levels: cells of s voxels as lower corners in voxels, fold-sorted
    corner = (blocks[:, None, :] * b + _CHILDREN[None] * (b // 2)).reshape(-1, 3).astype(np.int32)
    corner_fold = np.repeat(fold, 8)
    corner_block = np.repeat(order, 8)             # its block's place before the fold sort
    centres, centre_values = [], []      # coarser kept centres: samples pages may hold
    s = b // 2
    while True:
        d = evaluate(_centres(corner, s / 2, lo, h), corner_fold)
        report(0.1 + 0.4 * (1 - s / b), f"band: {len(corner)} cells of {s} voxels")
        if s == 2:
            keep = np.abs(d) <= _radius(s * h, h)
            corner, corner_fold, d = corner[keep], corner_fold[keep], d[keep]
            corner_block = corner_block[keep]
            break
        corner, corner_fold, corner_block, centre, centre_value = _split(
            corner, corner_fold, corner_block, d, _radius(s * h, h), s // 2)
        centres.append(centre)
        centre_values.append(centre_value)
        s //= 2

    # 3. pages: the 4-voxel cells holding a sample of a kept 2-cell's 3x3x3 lattice
    n_pages = np.asarray(grid.cells) // 4 + 1
    table, page_xyz, fold_start = _pages(corner, n_pages.astype(np.int64), b, nb.astype(np.int64),
                                         block_fold, len(folds))
    n1, n2 = int(n_pages[1]), int(n_pages[2])
    values = np.full(len(page_xyz) * 64, np.nan, np.float32)
    _store(values, table, n1, n2, corner + 1, d)
    for centre, centre_value in zip(centres, centre_values):
        _store(values, table, n1, n2, centre, centre_value)
    need = np.zeros(len(values), np.bool_)

    def evaluate_needed():
        rows = _todo(need, values)
        pts = _sample_points(rows, page_xyz, lo, h)
        nonlocal samples
        samples += len(rows)
        _scatter(values, rows, field.distance_runs(pts, np.searchsorted(rows, fold_start), folds))

    report(0.5, f"band: {len(corner)} cells of 2 voxels")
    if prune:
        _mark_lattice(need, corner, table, n1, n2, 2)
        evaluate_needed()
        report(0.7, "band: cell corners")
        voxel_need = _prune(need, corner, table, n1, n2, values,
                            _TWO_BALLS * h * SLACK + 0.05 * h, _ONE_BALL * h * SLACK + 0.05 * h)
    else:
        _mark_lattice(need, corner, table, n1, n2, 1)
        voxel_need = np.full(len(corner), 255, np.uint8)
    evaluate_needed()
    report(0.9, "band: voxel corners")
    voxels, rows, case, kept = _surface(corner, corner_block, len(blocks), voxel_need, table, n1, n2, values)
    report(1.0, f"band: {len(voxels)} surface voxels, {samples} samples")
    return Band(grid=grid, voxels=voxels, corners=rows, values=kept, case=case,
                samples=int(samples),
                mean_shapes=(field.shape_evals - shape_evals) / max(samples, 1), plan=plan)


def band_from_samples(grid: Grid, values: np.ndarray) -> Band:
    """A band holding every voxel of a dense sample array (nx+1, ny+1, nz+1) that the surface
    crosses: marching cubes on a whole volume, for tests and comparisons."""
    values = np.ascontiguousarray(values, np.float32)
    n = np.asarray(values.shape) - 1
    stride = np.array([values.shape[1] * values.shape[2], values.shape[2], 1])
    voxels = np.stack(np.meshgrid(*[np.arange(k) for k in n], indexing="ij"), -1).reshape(-1, 3)
    corners = _linear(voxels, stride)[:, None] + _linear(CORNERS, stride)[None]
    case = np.packbits(values.reshape(-1)[corners] < 0, axis=1, bitorder="little")[:, 0]
    crossing = (case != 0) & (case != 255)
    return Band(grid=grid, voxels=voxels[crossing].astype(np.int32), corners=corners[crossing],
                values=values.reshape(-1), case=case[crossing], samples=int(values.size),
                mean_shapes=0.0)
