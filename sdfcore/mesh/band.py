"""The narrow band: evaluate the field only where the surface can be.

Coarse to fine: a cell of half-diagonal r whose centre distance exceeds r holds no surface
(a distance, or a bound that underestimates it, of |d| > r at the centre means the ball of
radius r is free of the zero set), so it is dropped with everything inside it, and its sign
holds on all of it, corners included. Kept cells split in eight down to single voxels; only
the corners of the kept voxels are evaluated.

Marching cubes then runs on blocks of ``grid.block`` cells. A block's samples that were never
evaluated are painted with the centre distance of the dropped cell that holds them: the sign is
right, and only the sign matters there, because every voxel whose corners change sign was kept
and has all eight true values. So the mesh is exactly what a dense grid would give.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..jobs import check
from .field import Plan, SceneField
from .grid import Grid

FINEST = 2             # bench/mesh.py: testing single voxels costs more samples than it saves
SLACK = 1.02           # 2 % more than the half-diagonal, for smooth blends' Lipschitz excess
_CHILDREN = np.array([(i, j, k) for i in (0, 1) for j in (0, 1) for k in (0, 1)])


@dataclass
class Band:
    grid: Grid
    blocks: np.ndarray         # (M, 3) int block coordinates
    values: np.ndarray         # (M, b+1, b+1, b+1) float32 distances (sign-only where painted)
    active: np.ndarray         # (M,) bool: the block holds a voxel the surface may cross
    voxels: np.ndarray         # (K, 3) int global coordinates of the kept voxels
    samples: int               # field evaluations spent (all levels)
    mean_shapes: float         # shapes per evaluation after culling


def _keep(d: np.ndarray, size: float, h: float) -> np.ndarray:
    return np.abs(d) <= math.sqrt(3) / 2 * size * SLACK + 0.05 * h


def build_band(field: SceneField, grid: Grid, progress=None, cancel=None, cull: bool = True,
               progress_span=(0.0, 1.0), finest: int = FINEST) -> Band:
    """The band of `grid`; `finest` is the smallest cell (in voxels) tested by its centre."""
    h, b = grid.voxel, grid.block
    finest = min(finest, b // 2)
    if b & (b - 1):
        raise ValueError(f"block size must be a power of two, got {b}")
    a, span = progress_span[0], progress_span[1] - progress_span[0]

    def report(f, msg):
        check(cancel)
        if progress:
            progress(a + span * f, msg)

    # 1. whole-block levels: cells of b * 2^level voxels, centres only
    nb = np.asarray(grid.blocks)
    levels = max(0, int(math.ceil(math.log2(max(nb.max(), 1)))) - 2)
    cells = np.stack(np.meshgrid(*[np.arange(t) for t in -(-nb // (1 << levels))],
                                 indexing="ij"), -1).reshape(-1, 3)
    samples = 0
    for level in range(levels, -1, -1):
        size = b * (1 << level) * h
        box_lo = grid.lo + cells * size
        d = field.distance_in_boxes(box_lo + size / 2, np.arange(len(cells)), box_lo,
                                    box_lo + size, math.sqrt(3) / 2 * size * SLACK + 2 * h, cull)
        samples += len(cells)
        cells = cells[_keep(d, size, h)]
        report(0.1 * (levels - level + 1) / (levels + 1), f"band: {len(cells)} cells")
        if level:
            cells = (cells[:, None, :] * 2 + _CHILDREN[None]).reshape(-1, 3)
            cells = cells[np.all(cells * (1 << (level - 1)) < nb, axis=1)]
    blocks = cells
    m = len(blocks)
    block_lo = grid.lo + blocks * b * h
    # one culling plan for everything inside a block: exact for |d| below the largest test
    plan = field.plan(block_lo, block_lo + b * h, math.sqrt(3) / 4 * b * h * SLACK + 2 * h, cull)

    # 2. sub-block levels: cells of s voxels as (block, local corner). A dropped cell's centre
    # distance is kept per level; coarse to fine, each voxel then takes the value of the dropped
    # cell that holds it (NaN where the voxel itself is kept).
    owner = np.repeat(np.arange(m), 8)
    local = np.tile(_CHILDREN * (b // 2), (m, 1))
    painted = None
    s = b // 2
    while True:
        centres = block_lo[owner] + (local + s / 2) * h
        d = field.distance_planned(centres, owner, plan)
        samples += len(d)
        keep = _keep(d, s * h, h)
        n = b // s
        level = np.full((m, n, n, n), np.nan, np.float32)
        lo_idx = local[~keep] // s
        level[owner[~keep], lo_idx[:, 0], lo_idx[:, 1], lo_idx[:, 2]] = d[~keep]
        if painted is not None:
            up = painted.repeat(2, 1).repeat(2, 2).repeat(2, 3)
            level = np.where(np.isnan(up), level, up)
        painted = level
        owner, local = owner[keep], local[keep]
        report(0.1 + 0.5 * (1 - s / b), f"band: {len(owner)} cells of {s} voxels")
        if s <= finest:
            break
        s //= 2
        owner = np.repeat(owner, 8)
        local = (local[:, None, :] + _CHILDREN[None] * s).reshape(-1, 3)
    # blocks whose sub-cells were all dropped hold no surface: drop them before the big arrays
    used = np.zeros(m, bool)
    used[owner] = True
    keep_blocks = np.flatnonzero(used)
    remap = np.full(m, -1, np.int64)
    remap[keep_blocks] = np.arange(len(keep_blocks))
    blocks, block_lo, painted = blocks[keep_blocks], block_lo[keep_blocks], painted[keep_blocks]
    owner, m = remap[owner], len(keep_blocks)
    plan = Plan(plan.group_of_box[keep_blocks], plan.folds)
    if s > 1:                           # every voxel of a kept cell counts as kept
        painted = painted.repeat(s, 1).repeat(s, 2).repeat(s, 3)
        sub = np.stack(np.meshgrid(*[np.arange(s)] * 3, indexing="ij"), -1).reshape(-1, 3)
        owner = np.repeat(owner, len(sub))
        local = (local[:, None, :] + sub[None]).reshape(-1, 3)
    # a sample takes its voxel's value (the last layer its neighbour's, by edge padding)
    values = np.pad(painted, ((0, 0), (0, 1), (0, 1), (0, 1)), mode="edge")

    # 3. the corners of the kept voxels, evaluated exactly (they overwrite the painting)
    kept = np.zeros((m, b + 2, b + 2, b + 2), bool)
    kept[owner, local[:, 0] + 1, local[:, 1] + 1, local[:, 2] + 1] = True
    need = np.zeros(values.shape, bool)
    for c in _CHILDREN:                # sample (x) is a corner of voxels x - c
        need |= kept[:, 1 - c[0]:b + 2 - c[0], 1 - c[1]:b + 2 - c[1], 1 - c[2]:b + 2 - c[2]]
    need |= np.isnan(values)           # never happens if the band is sound; cheap insurance
    flat = np.flatnonzero(need)
    bi, *xyz = np.unravel_index(flat, need.shape)
    pts = np.empty((len(flat), 3), np.float32)
    for axis in range(3):
        pts[:, axis] = grid.lo[axis] + (blocks[bi, axis] * b + xyz[axis]) * h
    values.reshape(-1)[flat] = field.distance_planned(pts, bi, plan)
    samples += len(pts)
    report(1.0, f"band: {len(pts)} corner samples")
    active = np.zeros(m, bool)
    active[owner] = True
    return Band(grid=grid, blocks=blocks, values=values, active=active,
                voxels=(blocks[owner] * b + local).astype(np.int32), samples=samples,
                mean_shapes=plan.mean_shapes())
