"""The narrow band: evaluate the field only at the corners of voxels the surface can cross.

Coarse to fine: a cell of half-diagonal r whose centre distance exceeds r holds no surface
(a distance, or a bound that underestimates it, of |d| > r at the centre means the ball of
radius r is free of the zero set), so it is dropped with everything inside it. Kept cells split
in eight down to cells of two voxels. A cell of 2^k >= 2 voxels has its centre on a grid sample,
so the centre tests of the last level are samples the mesh needs anyway and are reused.

In a kept two-voxel cell each voxel has two opposite corners known after its cell's eight
corners are evaluated: the cell's corner and its centre. Two balls of radius r at opposite
corners of a unit cube cover it when r >= sqrt(5)/2 (the farthest points from both are the
hexagon vertices (1, 1/2, 0) of the bisecting plane), one alone when r >= sqrt(3); a voxel so
covered, with both signs equal, holds no surface and its other six corners are never evaluated.
Every other voxel gets all eight corners; those whose corner signs differ are the voxels
marching cubes meshes, exactly the voxels a dense grid would give it.

Samples live in 4x4x4-sample pages (one per 4-voxel cell that holds a needed sample), found
through a dense page table of the grid's 4-voxel cells, so no sorting or hashing is needed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..jobs import check
from .field import Plan, SceneField
from .grid import Grid
from .mc_table import CORNERS

SLACK = 1.02           # 2 % more than the half-diagonal, for smooth blends' Lipschitz excess
_CHILDREN = np.array([(i, j, k) for i in (0, 1) for j in (0, 1) for k in (0, 1)])
_LATTICE = np.array([(i, j, k) for i in range(3) for j in range(3) for k in range(3)])
_EVEN = np.flatnonzero(np.all(_LATTICE % 2 == 0, axis=1))        # a 2-cell's eight corners
_CENTRE = 13                                                     # (1, 1, 1)
# voxel v of a 2-cell (v in {0,1}^3), its corner c (numbered x + 2y + 4z, as mc_table): the
# lattice point v + corner c
_VOXEL_CORNERS = np.array([[9 * (v[0] + c[0]) + 3 * (v[1] + c[1]) + v[2] + c[2]
                            for c in CORNERS] for v in _CHILDREN])
_VOXEL_EVEN = np.array([9 * 2 * v[0] + 3 * 2 * v[1] + 2 * v[2] for v in _CHILDREN])
_PAGE_LOCAL = np.array([(i, j, k) for i in range(4) for j in range(4) for k in range(4)])
_PAGE_LOCAL_AXIS = [np.ascontiguousarray(_PAGE_LOCAL[:, axis]) for axis in range(3)]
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

    def rows_of(self, voxels: np.ndarray) -> np.ndarray:
        """Rows of `voxels` (M, 3) in `self.voxels`, -1 for voxels the surface does not cross."""
        n = np.asarray(self.grid.cells, np.int64)
        keys = (self.voxels[:, 0].astype(np.int64) * n[1] + self.voxels[:, 1]) * n[2] + self.voxels[:, 2]
        order = np.argsort(keys)
        want = (voxels[:, 0].astype(np.int64) * n[1] + voxels[:, 1]) * n[2] + voxels[:, 2]
        pos = np.clip(np.searchsorted(keys[order], want), 0, len(keys) - 1)
        found = keys[order][pos] == want if len(keys) else np.zeros(len(want), bool)
        return np.where(found, order[pos], -1)


def _linear(xyz: np.ndarray, stride) -> np.ndarray:
    """Row-major index of integer points (N, 3); numpy's integer matmul is slow."""
    return xyz[:, 0] * stride[0] + xyz[:, 1] * stride[1] + xyz[:, 2] * stride[2]


def _radius(size: float, h: float) -> float:
    return math.sqrt(3) / 2 * size * SLACK + 0.05 * h


def build_band(field: SceneField, grid: Grid, progress=None, cancel=None, cull: bool = True,
               prune: bool = True) -> Band:
    """The band of `grid`. prune=False evaluates all 27 samples of every kept 2-voxel cell."""
    h, b = grid.voxel, grid.block
    if b & (b - 1) or b < 4:
        raise ValueError(f"block size must be a power of two of at least 4, got {b}")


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
    for level in range(levels, -1, -1):
        size = b * (1 << level) * h
        box_lo = grid.lo + cells * size
        d = field.distance_in_boxes(box_lo + size / 2, np.arange(len(cells)), box_lo,
                                    box_lo + size, _radius(size, h) + 2 * h, cull)
        samples += len(cells)
        cells = cells[np.abs(d) <= _radius(size, h)]
        report(0.1 * (levels - level + 1) / (levels + 1), f"band: {len(cells)} cells")
        if level:
            cells = (cells[:, None, :] * 2 + _CHILDREN[None]).reshape(-1, 3)
            cells = cells[np.all(cells * (1 << (level - 1)) < nb, axis=1)]
    blocks = cells
    block_lo = grid.lo + blocks * b * h
    # one culling plan per block, exact for |d| below the largest test inside it; blocks outside
    # the band (whose faces a kept cell's samples can touch) get the full fold
    kept_plan = field.plan(block_lo, block_lo + b * h, _radius(b / 2 * h, h) + 2 * h, cull)
    block_stride = np.array([nb[1] * nb[2], nb[2], 1])
    group = np.full(int(np.prod(nb)), len(kept_plan.folds), np.int64)
    group[_linear(blocks, block_stride)] = kept_plan.group_of_box
    plan = Plan(group, kept_plan.folds + [field.full_fold])

    # 2. sub-block levels: cells of s voxels as lower corners in voxels
    corner = (blocks[:, None, :] * b + _CHILDREN[None] * (b // 2)).reshape(-1, 3)
    s = b // 2
    while True:
        d = field.distance_planned(grid.lo + (corner + s / 2) * h, _linear(corner // b, block_stride),
                                   plan)
        samples += len(d)
        keep = np.abs(d) <= _radius(s * h, h)
        corner, d = corner[keep], d[keep]
        report(0.1 + 0.4 * (1 - s / b), f"band: {len(corner)} cells of {s} voxels")
        if s == 2:
            break
        s //= 2
        corner = (corner[:, None, :] + _CHILDREN[None] * s).reshape(-1, 3)
    centre_value = d

    # 3. pages: the 4-voxel cells holding a sample of a kept 2-cell's 3x3x3 lattice
    pages_per_axis = np.asarray(grid.cells) // 4 + 1
    stride = np.array([pages_per_axis[1] * pages_per_axis[2], pages_per_axis[2], 1])
    page_of = corner // 4
    up = (corner % 4 == 2).astype(np.int64)       # the lattice spills into the next page
    touched = np.zeros(int(np.prod(pages_per_axis)), bool)
    for c in _CHILDREN:
        touched[_linear(page_of + c * up, stride)] = True
    pages = np.flatnonzero(touched)
    del touched
    pages_xyz = np.stack([pages // stride[0], pages // stride[1] % pages_per_axis[1],
                          pages % pages_per_axis[2]], 1)
    # a page lies inside one block (4 divides the block size), whose fold is exact in it; pages
    # are numbered fold by fold, so the samples of one fold are one run of rows
    page_fold = plan.group_of_box[_linear(np.minimum(pages_xyz * 4 // b, nb - 1), block_stride)]
    order = np.argsort(page_fold, kind="stable")
    pages, pages_xyz, page_fold = pages[order], pages_xyz[order], page_fold[order]
    page_table = np.full(int(np.prod(pages_per_axis)), -1, np.int64)
    page_table[pages] = np.arange(len(pages))
    fold_start = np.searchsorted(page_fold, np.arange(len(plan.folds) + 1)) * 64
    # sample rows of each kept cell's lattice (M, 27), built per axis and broadcast
    page_part, local_part = [], []
    for axis in range(3):
        x = corner[:, axis, None] + np.arange(3)[None]                  # (M, 3)
        page_part.append((x // 4) * stride[axis])
        local_part.append((x % 4) * (16, 4, 1)[axis])
    rows = page_table[(page_part[0][:, :, None, None] + page_part[1][:, None, :, None]
                       + page_part[2][:, None, None, :]).reshape(-1, 27)] * 64
    rows += (local_part[0][:, :, None, None] + local_part[1][:, None, :, None]
             + local_part[2][:, None, None, :]).reshape(-1, 27)
    values = np.full(len(pages) * 64, np.nan, np.float32)
    values[rows[:, _CENTRE]] = centre_value

    def evaluate(wanted_rows):
        need = np.zeros(len(values), bool)
        need[wanted_rows.reshape(-1)] = True
        need &= np.isnan(values)
        todo = np.flatnonzero(need)
        page, local = todo // 64, todo % 64
        pts = np.empty((len(todo), 3), np.float32)
        for axis in range(3):          # one axis at a time: 1-D gathers are the fast ones
            coord = page_base[axis][page] + _PAGE_LOCAL_AXIS[axis][local]
            pts[:, axis] = coord * h + grid.lo[axis]
        cut = np.searchsorted(todo, fold_start)
        for g, fold in enumerate(plan.folds):
            if cut[g + 1] > cut[g]:
                run = slice(cut[g], cut[g + 1])
                values[todo[run]] = field.distance_fold(pts[run], fold)
        return len(todo)

    page_base = [np.ascontiguousarray(pages_xyz[:, axis] * 4) for axis in range(3)]
    report(0.5, f"band: {len(corner)} cells of 2 voxels")
    if prune:
        samples += evaluate(rows[:, _EVEN])
        report(0.7, "band: cell corners")
        centre = values[rows[:, _CENTRE]][:, None]
        even = values[rows[:, _VOXEL_EVEN]]                        # (M, 8 voxels)
        near = np.minimum(np.abs(even), np.abs(centre))
        far = np.maximum(np.abs(even), np.abs(centre))
        free = ((even < 0) == (centre < 0)) & (
            (near > _TWO_BALLS * h * SLACK + 0.05 * h) | (far > _ONE_BALL * h * SLACK + 0.05 * h))
        need = ~free
        lattice = np.zeros(rows.shape, bool)        # the lattice points non-free voxels use
        for v in range(8):
            lattice[:, _VOXEL_CORNERS[v]] |= need[:, v, None]
        samples += evaluate(rows[lattice])
    else:
        samples += evaluate(rows)
        need = np.ones((len(corner), 8), bool)
    report(0.9, "band: voxel corners")
    # cases of all eight voxels of every cell from its lattice (garbage where not needed)
    inside = values[rows] < 0                                      # (M, 27)
    case = np.zeros((len(corner), 8), np.uint8)
    for c in range(8):
        case |= inside[:, _VOXEL_CORNERS[:, c]].astype(np.uint8) << c
    flat = np.flatnonzero(need & (case != 0) & (case != 255))
    cell, vox = flat // 8, flat % 8
    case = case.reshape(-1)[flat]
    voxel_rows = rows.reshape(-1)[cell[:, None] * 27 + _VOXEL_CORNERS[vox]]    # (N, 8)
    voxels = (corner[cell] + _CHILDREN[vox]).astype(np.int32)
    # compact: keep only the evaluated samples
    done = ~np.isnan(values)
    compact = np.cumsum(done) - 1
    report(1.0, f"band: {len(voxels)} surface voxels, {samples} samples")
    return Band(grid=grid, voxels=voxels, corners=compact[voxel_rows], values=values[done],
                case=case, samples=int(samples),
                mean_shapes=(field.shape_evals - shape_evals) / max(samples, 1))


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
