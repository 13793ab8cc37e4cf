"""Every option of a generated dataset, validated, and the presets.

A dataset is a pure function of its ``DatasetOptions``: image k depends only on
(seed, k, options), so the options written to ``manifest.json`` regenerate it bit for bit
(on the same GL driver). The defaults are the second paper's generator: the 17 dataset shapes
with the original generator's ranges, up to 4 shapes, random count, orientation and position,
hue uniform with saturation = value = 1, hard CSG (blend 0) and the original's Lambert light.
"""
from __future__ import annotations

import math
import secrets
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Optional

from .. import primitives as prims

PRESETS = ("random", "bottles", "factors")
LIGHTING = ("original", "soft", "full")
OPERATIONS = (0, 1, 2)                      # union, intersect, subtract (the usual meaning)
DEFAULT_CAMERA_DISTANCE = math.sqrt(5 ** 2 + 5 ** 2 + 10 ** 2)   # the original camera (5, 5, -10)
# images in one dataset: 10 million at the measured few hundred a second is days of rendering
# and terabytes of PNGs; past it a number is a typo (or a factor grid's product, issue 13 item 14)
MAX_IMAGES = 10_000_000
MAX_SHAPES_LIMIT = 32                        # the uniform block holds at most this many shapes


def _default_shapes() -> tuple[int, ...]:
    return tuple(prims.DATASET_SHAPES)


@dataclass(frozen=True)
class DatasetOptions:
    size: int = 1000                         # number of images
    max_shapes: int = 4
    randomize_count: bool = True             # count ~ U{1..max_shapes}; else always max_shapes
    vary_orientation: bool = True            # uniform random rotation (Unity's Random.rotation)
    vary_position: bool = True               # uniform in the 2-unit cube [-1, 1]^3
    vary_camera: bool = False                # camera uniform on a sphere, looking at the origin
    resolution: tuple[int, int] = (128, 128)  # width, height
    shapes: tuple[int, ...] = field(default_factory=_default_shapes)
    operations: tuple[int, ...] = OPERATIONS  # for every shape after the first (always union)
    seed: Optional[int] = None               # None: pick one at generation (written out)
    blend_range: tuple[float, float] = (0.0, 0.0)   # blend factor ~ U[lo, hi] ...
    blend_probability: float = 1.0           # ... for this fraction of shapes, else 0
    hue_range: tuple[float, float] = (0.0, 1.0)
    sat_range: tuple[float, float] = (1.0, 1.0)
    val_range: tuple[float, float] = (1.0, 1.0)
    lighting: str = "original"               # original (Lambert) | soft (+ sky, specular) | full (+ shadows, AO)
    vary_light: bool = False                 # random light direction from above
    face_shapes: bool = False                # camera and light face the shapes (paper 2's dark-image fix)
    camera_distance: float = DEFAULT_CAMERA_DISTANCE
    fov: float = 60.0
    preset: str = "random"                   # random | bottles | factors
    factor_levels: tuple[int, int, int, int] = (10, 8, 6, 15)   # factors preset: hue, size, position, rotation
    masks: bool = False                      # also write masks/ (shape id + 1 per pixel, 0 = background)
    png_compression: int = 1                 # zlib level; part of the bytes, so part of the options

    # --- construction -------------------------------------------------------------------------
    def __post_init__(self):
        # accept lists and a single int resolution (JSON, CLI) but store tuples: the options hash
        res = self.resolution
        if isinstance(res, (int, float)):
            res = (int(res), int(res))
        object.__setattr__(self, "resolution", tuple(int(v) for v in res))
        for name in ("shapes", "operations", "factor_levels"):
            object.__setattr__(self, name, tuple(int(v) for v in getattr(self, name)))
        for name in ("blend_range", "hue_range", "sat_range", "val_range"):
            object.__setattr__(self, name, tuple(float(v) for v in getattr(self, name)))

    def replace(self, **changes) -> "DatasetOptions":
        return replace(self, **changes)

    def resolved(self) -> "DatasetOptions":
        """These options with a concrete seed (a fresh random one when none was given)."""
        if self.seed is not None:
            return self
        return replace(self, seed=secrets.randbelow(2 ** 31))

    def to_dict(self) -> dict:
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = list(v)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "DatasetOptions":
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"unknown dataset option(s): {', '.join(unknown)}; "
                             f"known: {', '.join(sorted(known))}")
        return cls(**d)

    # --- checks -------------------------------------------------------------------------------
    def validate(self) -> "DatasetOptions":
        def bad(name, why):
            raise ValueError(f"dataset option '{name}': {why}")

        if not isinstance(self.size, int) or self.size < 1:
            bad("size", f"must be a whole number >= 1, got {self.size!r}")
        if not 1 <= self.max_shapes <= MAX_SHAPES_LIMIT:
            bad("max_shapes", f"must be in 1..{MAX_SHAPES_LIMIT}, got {self.max_shapes}")
        w, h = self.resolution if len(self.resolution) == 2 else (0, 0)
        if not (8 <= w <= 4096 and 8 <= h <= 4096):
            bad("resolution", f"must be two sizes in 8..4096, got {self.resolution}")
        if not self.shapes:
            bad("shapes", "include at least one shape")
        for s in self.shapes:
            if s not in prims.BY_INDEX:
                bad("shapes", f"unknown shape index {s}; known: {sorted(prims.BY_INDEX)}")
            if not prims.get(s).bounded:
                bad("shapes", f"shape {s} ({prims.get(s).name}) is unbounded and would fill the view")
        if len(set(self.shapes)) != len(self.shapes):
            bad("shapes", f"listed twice: {self.shapes}")
        if not self.operations or any(o not in OPERATIONS for o in self.operations):
            bad("operations", f"must be a non-empty subset of {OPERATIONS} "
                "(0 union, 1 intersect, 2 subtract)")
        if self.seed is not None and not (isinstance(self.seed, int) and 0 <= self.seed < 2 ** 63):
            bad("seed", f"must be a whole number in [0, 2^63), got {self.seed!r}")
        for name in ("blend_range", "hue_range", "sat_range", "val_range"):
            lo, hi = getattr(self, name) if len(getattr(self, name)) == 2 else (1, 0)
            if not (0.0 <= lo <= hi <= 1.0):
                bad(name, f"must be (lo, hi) with 0 <= lo <= hi <= 1, got {getattr(self, name)}")
        if not 0.0 <= self.blend_probability <= 1.0:
            bad("blend_probability", f"must be in [0, 1], got {self.blend_probability}")
        if self.face_shapes and self.vary_light:
            bad("face_shapes", "sets the light's direction itself; it cannot be combined with "
                "vary_light")
        if self.lighting not in LIGHTING:
            bad("lighting", f"must be one of {', '.join(LIGHTING)}, got {self.lighting!r}")
        if not (math.isfinite(self.camera_distance) and self.camera_distance > 0.5):
            bad("camera_distance", f"must be a finite number > 0.5, got {self.camera_distance}")
        if not 1.0 <= self.fov < 179.0:
            bad("fov", f"must be in [1, 179) degrees, got {self.fov}")
        if self.preset not in PRESETS:
            bad("preset", f"must be one of {', '.join(PRESETS)}, got {self.preset!r}")
        if len(self.factor_levels) != 4 or any(n < 1 for n in self.factor_levels):
            bad("factor_levels", f"must be four counts >= 1 (hue, size, position, rotation), "
                f"got {self.factor_levels}")
        if not 0 <= self.png_compression <= 9:
            bad("png_compression", f"must be a zlib level 0..9, got {self.png_compression}")
        if self.preset == "factors":
            from .factors import FactorGrid
            total = FactorGrid.from_options(self).total
            if self.size > total:
                bad("size", f"the factors grid holds {total} images; size {self.size} is larger")
            if self.size > MAX_IMAGES:
                bad("factor_levels", f"the factors grid holds {total:,} images, above the "
                    f"{MAX_IMAGES:,} a dataset may have; give --size to take part of it, or "
                    "fewer levels")
        if self.size > MAX_IMAGES:
            bad("size", f"{self.size:,} images is above the {MAX_IMAGES:,} a dataset may have")
        return self


def preset_options(name: str, **overrides) -> DatasetOptions:
    """Options for a named preset, with the caller's overrides on top."""
    if name == "random":
        return DatasetOptions(**overrides)
    if name == "bottles":
        # paper 1: base cylinder, frustum, top cylinder stacked upright, seen from farther away
        base = dict(preset="bottles", size=400, max_shapes=3, randomize_count=False,
                    vary_orientation=False, vary_position=False, shapes=(0, 1),
                    operations=(0,), camera_distance=1.4 * DEFAULT_CAMERA_DISTANCE)
    elif name == "factors":
        base = dict(preset="factors", max_shapes=1, randomize_count=False, operations=(0,))
        from .factors import FactorGrid
        probe = DatasetOptions(**{**base, **overrides, "size": 1})
        base["size"] = FactorGrid.from_options(probe).total
    else:
        raise ValueError(f"unknown preset {name!r}; known: {', '.join(PRESETS)}")
    return DatasetOptions(**{**base, **overrides})


# One line per option, for the editor's panel and docs (the CLI's --help says the same).
OPTION_HELP = {
    "size": "number of images",
    "max_shapes": f"most shapes per image (1..{MAX_SHAPES_LIMIT})",
    "randomize_count": "shape count uniform in 1..max_shapes (else always max_shapes)",
    "vary_orientation": "uniform random rotation per shape (else all rotations 0)",
    "vary_position": "centroid uniform in the 2-unit cube [-1, 1]^3 (else at the origin)",
    "vary_camera": "camera uniform on a sphere around the origin, looking at it",
    "resolution": "image width and height in pixels (8..4096)",
    "shapes": "primitive indices to draw from, uniformly (default: the 17 dataset shapes)",
    "operations": "operations for shapes after the first (0 union, 1 intersect, 2 subtract)",
    "seed": "random seed (None: a random one, written to random_seed.txt)",
    "blend_range": "blend factor range (lo, hi); (0, 0) is hard CSG",
    "blend_probability": "fraction of shapes that get a blend factor from blend_range",
    "hue_range": "hue range", "sat_range": "saturation range", "val_range": "value range",
    "lighting": "original (Lambert), soft (+ sky light, highlight), full (+ shadows, AO)",
    "vary_light": "random light direction from above",
    "face_shapes": "camera aimed at the shapes' centroid, light shining from the camera "
                   "(paper 2's fix for dark images; factors preset: aimed at the grid's centre)",
    "camera_distance": "camera distance from the origin",
    "fov": "vertical field of view, degrees",
    "preset": "random, bottles (paper 1) or factors (one primitive on a factor grid)",
    "factor_levels": "factors preset: levels of hue, size, position, rotation",
    "masks": "also write masks/ (shape index + 1 per pixel)",
    "png_compression": "PNG zlib level 0..9",
}
