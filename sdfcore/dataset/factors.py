"""The `factors` preset: one primitive on a discrete grid of factors, 3dshapes style.

Factors (in this order): type (the included shapes), hue, size, position, rotation. Image k
is the grid point ``numpy.unravel_index(k, grid.shape)`` (the last factor varies fastest), so
the dataset holds every combination once and any combination can be looked up. The
FactorVAE score needs batches that hold one factor fixed: ``FactorGrid.fixed_factor_batch``.

Values: hue i / levels; size a factor in [0.75, 1.25] on the primitive's mid-range dimensions
(the generator range's midpoint, else its default; for angle-like slots this also changes the
proportions); position x in [-1, 1]; rotation an angle in [-45, 45] degrees about the oblique
axis (1, 1, 0) / sqrt 2, which no dataset primitive is symmetric about.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import primitives as prims
from ..scene import Op, Scene, Shape
from .options import DatasetOptions

FACTOR_NAMES = ("type", "hue", "size", "position", "rotation")
ROTATION_AXIS = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)


def _levels(n: int, lo: float, hi: float) -> np.ndarray:
    return np.array([(lo + hi) / 2]) if n == 1 else np.linspace(lo, hi, n)


def axis_angle_matrix(axis: np.ndarray, degrees: float) -> np.ndarray:
    a = math.radians(degrees)
    x, y, z = axis
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + math.sin(a) * k + (1 - math.cos(a)) * (k @ k)


@dataclass(frozen=True)
class FactorGrid:
    types: tuple[int, ...]
    hues: int = 10
    sizes: int = 8
    positions: int = 6
    rotations: int = 15
    options: DatasetOptions | None = None

    @classmethod
    def from_options(cls, o: DatasetOptions) -> "FactorGrid":
        return cls(tuple(o.shapes), *o.factor_levels, options=o)

    @property
    def shape(self) -> tuple[int, ...]:
        return (len(self.types), self.hues, self.sizes, self.positions, self.rotations)

    @property
    def total(self) -> int:
        return int(np.prod(self.shape))

    def factors(self, k) -> np.ndarray:
        """Factor indices (..., 5) of image index/indices k."""
        return np.stack(np.unravel_index(np.asarray(k), self.shape), axis=-1)

    def index(self, factors) -> np.ndarray:
        """Image indices of factor index rows (..., 5)."""
        f = np.asarray(factors)
        return np.ravel_multi_index(tuple(np.moveaxis(f, -1, 0)), self.shape)

    def values(self, k: int) -> dict:
        t, hu, si, po, ro = (int(v) for v in self.factors(k))
        return {"type": self.types[t], "hue": hu / self.hues,
                "size": float(_levels(self.sizes, 0.75, 1.25)[si]),
                "position": float(_levels(self.positions, -1.0, 1.0)[po]),
                "rotation": float(_levels(self.rotations, -45.0, 45.0)[ro])}

    def scene(self, k: int) -> Scene:
        from ..scene import euler_from_matrix
        from .sampling import centred_position, fixed_camera
        v = self.values(k)
        p = prims.get(v["type"])
        dims = p.defaults()
        for s in p.slots:
            mid = (s.gen[0] + s.gen[1]) / 2 if s.gen else s.default
            dims[s.index] = round(mid * v["size"], 4)
        rot = tuple(round(a, 3) for a in
                    euler_from_matrix(axis_angle_matrix(ROTATION_AXIS, v["rotation"])))
        rot = tuple(0.0 if a == 0 else a for a in rot)
        pos = centred_position(p, dims, rot, (round(v["position"], 4), 0.0, 0.0))
        shape = Shape(index=p.index, op=Op.UNION, dims=tuple(dims), rotation=rot, position=pos,
                      hsv=(round(v["hue"], 4), 1.0, 1.0))
        o = self.options or DatasetOptions(preset="factors", shapes=self.types, size=1)
        return Scene(shapes=[shape], camera=fixed_camera(o))

    def fixed_factor_batch(self, batch: int, rng: np.random.Generator, factor: int | None = None,
                           value: int | None = None) -> tuple[int, int, np.ndarray]:
        """(factor, value, image indices (batch,)): `factor` held at `value`, the rest uniform.

        factor and value are drawn uniformly when not given (as the FactorVAE score does).
        """
        if factor is None:
            factor = int(rng.integers(len(self.shape)))
        if not 0 <= factor < len(self.shape):
            raise ValueError(f"factor {factor} outside 0..{len(self.shape) - 1} ({FACTOR_NAMES})")
        if value is None:
            value = int(rng.integers(self.shape[factor]))
        if not 0 <= value < self.shape[factor]:
            raise ValueError(f"factor {FACTOR_NAMES[factor]} has {self.shape[factor]} values; "
                             f"{value} is out of range")
        f = np.stack([rng.integers(0, n, batch) for n in self.shape], axis=1)
        f[:, factor] = value
        return factor, value, self.index(f)

    def render(self, ks, resolution=None, renderer=None) -> np.ndarray:
        """Images (B, H, W, 3) uint8 of grid points ks, rendered now (no dataset on disk)."""
        from .batch_render import render_batch
        from .sampling import finish_scene
        o = self.options or DatasetOptions(preset="factors", shapes=self.types, size=1)
        scenes = [finish_scene(self.scene(int(k)), o) for k in np.ravel(ks)]
        from .generator import program_key
        return render_batch(scenes, resolution or o.resolution, key=program_key(o),
                            renderer=renderer)
