"""Where to mesh: the scene's box (from the primitives' own bounding boxes) and the voxel grid."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..scene import Op, Scene, SceneError, blend_reach

DEFAULT_RESOLUTION = 128
SLACK = 1.02           # 2 % more than the half-diagonal, for smooth blends' Lipschitz excess
MAX_CELLS = 4096          # the largest resolution (cells along the longest side of the box);
#                           the memory check (budget.py) refuses far smaller ones on most machines


def cell_radius(size: float, h: float) -> float:
    """The ball test of both bands (band.py, sparse.py): a cell of edge `size` (world units) on a
    grid of voxel h holds no surface when |d| at its centre exceeds this."""
    return math.sqrt(3) / 2 * size * SLACK + 0.05 * h


def scene_bounds(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """A box holding every surface of the scene, folded as the scene folds.

    Union grows the box (by k/4 for a smooth union, the most a fillet can bulge), intersect
    shrinks it to the overlap, subtract leaves it. Raises SceneError when it is empty or
    unbounded (an infinite primitive that nothing intersects away).
    """
    shapes = scene.visible_shapes()
    if not shapes:
        raise SceneError("the scene is empty: it has no visible shapes to mesh")
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    unbounded = None
    grow = blend_reach(shapes)
    for row, s in enumerate(shapes):
        slo, shi = (np.asarray(v, float) for v in s.world_bounds())
        op = Op(int(s.op))
        if op == Op.UNION:
            lo, hi = np.minimum(lo, slo - grow), np.maximum(hi, shi + grow)
            if not np.all(np.isfinite(slo)) or not np.all(np.isfinite(shi)):
                unbounded = unbounded or (row, s)
        elif op == Op.INTERSECT:
            lo, hi = np.maximum(lo, slo), np.minimum(hi, shi)
        elif op == Op.SUBTRACT_REVERSED:   # new shape minus the rest: inside the new shape
            lo, hi = slo, shi
    if np.any(lo > hi):
        raise SceneError("the scene is empty: its shapes leave nothing after the operations")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        row, s = unbounded if unbounded else (0, shapes[0])
        raise SceneError(f"the scene is unbounded (shape {row}, {s.primitive.name}, extends to "
                         "infinity); pass bounds=(lo, hi) (CLI: --bounds X0 Y0 Z0 X1 Y1 Z1)")
    return lo, hi


@dataclass(frozen=True)
class Grid:
    """A cubic-voxel grid of cells, padded to whole blocks. Sample (i, j, k) is at lo + h*(i,j,k)."""
    lo: np.ndarray
    voxel: float
    blocks: tuple[int, int, int]     # blocks per axis
    block: int                       # cells per block edge

    @property
    def cells(self) -> np.ndarray:
        return np.asarray(self.blocks) * self.block

    @property
    def hi(self) -> np.ndarray:
        return self.lo + self.cells * self.voxel

    def dense_samples(self) -> int:
        return int(np.prod(self.cells + 1))


def make_grid(scene: Scene, resolution=None, voxel=None, bounds=None, block: int = 8,
              margin_voxels: float = 2.0) -> Grid:
    """The grid for `scene`: `resolution` cells along the longest side, or cubic `voxel`s."""
    if resolution is not None and voxel is not None:
        raise ValueError("give either resolution or voxel, not both")
    if bounds is not None:
        lo, hi = (np.asarray(b, float).reshape(3) for b in bounds)
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))) or np.any(hi <= lo):
            raise ValueError(f"bounds must be finite with lo < hi on every axis, got {lo}, {hi}")
        if not scene.visible_shapes():
            raise SceneError("the scene is empty: it has no visible shapes to mesh")
    else:
        lo, hi = scene_bounds(scene)
    size = hi - lo
    if voxel is not None:
        voxel = float(voxel)
        if not (math.isfinite(voxel) and voxel > 0):
            raise ValueError(f"voxel size must be a positive number, got {voxel}")
        # the limit is on the resolution a voxel means, as for --resolution; the margins and
        # block padding below may add up to 2 * margin + block - 1 cells beyond it
        implied = int(math.ceil(float(size.max()) / voxel - 1e-9))
        if implied > MAX_CELLS:
            raise ValueError(f"voxel {voxel:g} gives {implied} cells along the longest side "
                             f"(at most {MAX_CELLS}, as --resolution); use a larger voxel")
    if voxel is None:
        resolution = DEFAULT_RESOLUTION if resolution is None else int(resolution)
        if not 4 <= resolution <= MAX_CELLS:
            raise ValueError(f"resolution {resolution} outside [4, {MAX_CELLS}]")
        voxel = float(size.max()) / resolution
    if bounds is None:                 # room so that no surface touches the grid's faces
        lo, hi = lo - margin_voxels * voxel, hi + margin_voxels * voxel
        size = hi - lo
    cells = np.maximum(np.ceil(size / voxel - 1e-9).astype(int), 1)
    blocks = tuple(int(b) for b in -(-cells // block))
    # centre the padded grid on the requested box
    pad = (np.asarray(blocks) * block - size / voxel) * voxel / 2
    return Grid(lo=lo - pad, voxel=voxel, blocks=blocks, block=block)
