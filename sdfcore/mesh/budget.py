"""Memory an export will need, predicted before the work, against the memory the machine has.

A mesh's size follows its surface, not its grid: triangles ~ 2 per surface voxel, and the
surface voxels are estimated from a coarse pass of centre tests (the band's own ball test at
cells of S voxels, at most ~110k of them: a few ms through either field). A kept cell holds about
S² surface voxels on average (a band of kept cells is ~1.7 S thick around a surface cut by ~1.6
voxels per voxel face of area), so triangles ~ 2 S² per kept cell: an overestimate for flat
scenes, close for curved ones (1.4-1.55x the actual count for the bottle, showcase and README scene at 256-512).

Bytes per estimated triangle were measured as peak resident memory (``/usr/bin/time %M``) of
whole ``sdfnet export`` runs (bottle at 64-512, showcase at 384, the README scene at 512; OBJ
and STL alike): the GL path 135-140 MB for the process (libraries, the context) plus 310-330 B
per estimated triangle (the estimate runs 1.4-1.55x over the actual count: 440-480 B per actual
triangle for the leaf samples, welding keys, vertices, colours, normals and a writer's chunk);
the torch path ~400 MB (torch) plus 256-300 B, and its dense page table of one int32 per 4³
voxels. The model then predicts 5-15 % above the measured peaks. An occupancy grid is one byte
per cell.

The budget is MemAvailable from /proc/meminfo (the OS's estimate of what can be allocated
without swapping), or SDFNET_MEMORY_LIMIT_MB when that is set and smaller.
"""
from __future__ import annotations

import math
import os

import numpy as np

from ..scene import SceneError
from .grid import Grid, cell_radius

BYTES_PER_TRIANGLE = {"glsl": 330, "torch": 300}     # per estimated triangle
PROCESS_BYTES = {"glsl": 140 << 20, "torch": 400 << 20}   # the libraries, the context
BASE_BYTES = 140 << 20         # without a mesh (an occupancy grid's process)
COARSE_CELLS = 48              # coarse cells along the longest axis for the estimate
MAX_TRIANGLES_PER_VOXEL = 10   # the marching-cubes table's largest row (mc_table: count.max())


class MemoryBudgetError(SceneError):
    """The export would need more memory than the machine has free (a ValueError)."""


def available_bytes() -> int:
    limit = None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    limit = int(line.split()[1]) * 1024
    except OSError:
        pass
    forced = os.environ.get("SDFNET_MEMORY_LIMIT_MB")
    if forced:
        limit = min(limit or 1 << 62, int(float(forced) * (1 << 20)))
    return int(limit) if limit else 1 << 62


def estimate_triangles(field, grid: Grid) -> int:
    """Triangles a marching-cubes mesh of `grid` will have, from a coarse pass of the field."""
    n = np.asarray(grid.cells, np.int64)
    size = max(1, int(math.ceil(int(n.max()) / COARSE_CELLS)))
    axes = [np.arange(0, c, size) + size / 2 for c in n]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    d = field.distance((grid.lo + centres * grid.voxel).astype(np.float32))
    kept = int(np.count_nonzero(np.abs(d) <= cell_radius(size * grid.voxel, grid.voxel)))
    return 2 * kept * size * size


def mesh_bytes(triangles: int, grid: Grid, evaluator: str) -> int:
    out = PROCESS_BYTES[evaluator] + BYTES_PER_TRIANGLE[evaluator] * triangles
    if evaluator == "torch":               # band.py's dense page table, int32 per 4^3 voxels
        out += 4 * int(np.prod(np.asarray(grid.cells) // 4 + 1))
    return int(out)


def _mb(n: int) -> str:
    return f"{n / 2 ** 20:,.0f} MB"


def check_mesh(field, grid: Grid, evaluator: str, resolution_of, grid_at) -> dict:
    """Refuse (MemoryBudgetError) before the work when the mesh will not fit; returns the
    estimate. resolution_of(voxel): the longest side in cells, for the message; grid_at(res):
    the grid at another resolution, to find the largest that fits by the same estimate.

    When even the table's most triangles in every voxel of the grid would fit, the coarse pass
    is skipped (a default-resolution export on most machines: 0.035 s of CPU saved)."""
    have = available_bytes()
    ceiling = MAX_TRIANGLES_PER_VOXEL * int(np.prod(np.asarray(grid.cells, np.int64)))
    if mesh_bytes(ceiling, grid, evaluator) <= have:
        return {"triangles_at_most": ceiling, "bytes_at_most": mesh_bytes(ceiling, grid, evaluator),
                "available_bytes": have}
    triangles = estimate_triangles(field, grid)
    need = mesh_bytes(triangles, grid, evaluator)
    estimate = {"triangles": triangles, "bytes": need, "available_bytes": have}
    if need > have:
        res = resolution_of(grid.voxel)
        base = PROCESS_BYTES[evaluator]
        # triangles grow with the square of the resolution: a first guess, then the very
        # estimate this check makes, stepped down until it passes (a few ms a step)
        fits = int(res * math.sqrt(max(have - base, 0) / max(need - base, 1)))
        while fits > 4:
            g = grid_at(fits)
            if mesh_bytes(estimate_triangles(field, g), g, evaluator) <= have:
                break
            fits = max(4, min(fits - 1, int(fits * 0.97)))
        raise MemoryBudgetError(
            f"this export needs about {_mb(need)} (~{triangles:,} triangles at resolution "
            f"{res}) but {_mb(have)} is free; the largest resolution that fits is about "
            f"{fits} (--resolution {fits})")
    return estimate


def check_occupancy(grid: Grid, resolution: int) -> None:
    need = BASE_BYTES + int(np.prod(grid.cells))
    have = available_bytes()
    if need > have:
        fits = int(resolution * ((have - BASE_BYTES) / max(need - BASE_BYTES, 1)) ** (1 / 3))
        raise MemoryBudgetError(
            f"an occupancy grid of {' x '.join(str(int(c)) for c in grid.cells)} needs about "
            f"{_mb(need)} but {_mb(have)} is free; the largest resolution that fits is about "
            f"{max(fits, 4)} (--resolution {max(fits, 4)})")
