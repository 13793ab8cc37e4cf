"""The scene model: plain data that every part of SDFNet Studio reads.

Conventions are the original SDFNet's (Unity), so an original ``dataset.csv`` renders the same
picture: y up, left-handed (x right, z into the screen from the default camera's side), positions
in world units, rotations as Euler degrees applied Z, then X, then Y about the world axes
(R = Ry @ Rx @ Rz), scale 1. A shape's local frame is ``local = R.T @ (world - position)``.

A scene is an ordered list of shapes; each shape folds onto everything before it with its
operation. The accumulator starts empty, so a leading intersect or subtract leaves nothing,
as in the original.
"""
from __future__ import annotations

import colorsys
import hashlib
import math
from dataclasses import dataclass, field, replace
from enum import IntEnum

import numpy as np

from . import primitives as prims

# World units of smoothing per unit of blend factor: k = blend * BLEND_SCALE. The polynomial
# smooth min fills a crease by up to k/4, so on shapes of the default sizes (1.5-2 units) the
# paper's Figure 3 values 0.36, 0.59, 0.93 give fillets of about 0.18, 0.30 and 0.47 units:
# visibly increasing, never swallowing a shape.
BLEND_SCALE = 2.0

# The fold's starting value, "nothing here" (the original's 1000): GLSL and torch both start from it.
EMPTY = 1e3


class Op(IntEnum):
    UNION = 0
    INTERSECT = 1
    SUBTRACT = 2
    SUBTRACT_REVERSED = 3    # the original's subtract; produced only by legacy CSV import


OP_FUNCTIONS = {Op.UNION: "opUnion", Op.INTERSECT: "opIntersect", Op.SUBTRACT: "opSubtract",
                Op.SUBTRACT_REVERSED: "opSubtractReversed"}
OP_NAMES = {Op.UNION: "union", Op.INTERSECT: "intersect", Op.SUBTRACT: "subtract",
            Op.SUBTRACT_REVERSED: "subtract (legacy, reversed)"}


class SceneError(ValueError):
    """A scene or file that cannot be used, with where and why."""

    def __init__(self, message: str, row: int | None = None, column: str | None = None):
        where = []
        if row is not None:
            where.append(f"row {row}")
        if column is not None:
            where.append(f"column '{column}'")
        super().__init__(f"{', '.join(where)}: {message}" if where else message)
        self.row, self.column = row, column


Vec3 = tuple[float, float, float]


@dataclass
class Shape:
    index: int = 2
    op: Op = Op.UNION
    blend: float = 0.0
    position: Vec3 = (0.0, 0.0, 0.0)
    rotation: Vec3 = (0.0, 0.0, 0.0)          # Euler degrees
    dims: tuple[float, ...] = field(default_factory=lambda: tuple(prims.get(2).defaults()))
    hsv: Vec3 = (0.0, 0.0, 1.0)               # stored as HSV so the CSV round trip is exact
    visible: bool = True
    name: str = ""

    @classmethod
    def of(cls, index: int, **kw) -> "Shape":
        """A shape of primitive `index` with its default dimensions, overridden by kw."""
        dims = prims.get(index).defaults()
        for key, value in kw.pop("slots", {}).items():
            dims[prims.SLOT_KEYS.index(key)] = float(value)
        if "rgb" in kw:
            kw["hsv"] = rgb_to_hsv(kw.pop("rgb"))
        return cls(index=index, dims=tuple(dims), **kw)

    @property
    def primitive(self) -> prims.Primitive:
        return prims.get(self.index)

    @property
    def rgb(self) -> Vec3:
        return hsv_to_rgb(self.hsv)

    def copy(self, **changes) -> "Shape":
        return replace(self, **changes)

    def rotation_matrix(self) -> np.ndarray:
        return euler_matrix(self.rotation)

    def _local_box(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The primitive's local AABB, or None when it is unbounded."""
        lo, hi = (np.asarray(v, float) for v in self.primitive.bounds(self.dims))
        return (lo, hi) if np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) else None

    def world_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned world box around the shape (inf where the primitive is unbounded)."""
        box = self._local_box()
        if box is None:
            return np.full(3, -np.inf), np.full(3, np.inf)
        lo, hi = box
        rot = self.rotation_matrix()
        centre, half = (lo + hi) / 2, (hi - lo) / 2
        c = rot @ centre + np.asarray(self.position, float)
        h = np.abs(rot) @ half
        return c - h, c + h

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """World centre and radius enclosing the shape; radius inf when unbounded."""
        box = self._local_box()
        if box is None:
            return np.asarray(self.position, float), math.inf
        lo, hi = box
        centre = (lo + hi) / 2
        radius = float(np.linalg.norm((hi - lo) / 2))
        return self.rotation_matrix() @ centre + np.asarray(self.position, float), radius


@dataclass
class Camera:
    position: Vec3 = (5.0, 5.0, -10.0)
    target: Vec3 = (0.0, 0.0, 0.0)
    up: Vec3 = (0.0, 1.0, 0.0)
    fov_y: float = 60.0                       # vertical, degrees

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(forward, right, up) unit vectors; right = up x forward, Unity's screen x."""
        f = np.asarray(self.target, float) - np.asarray(self.position, float)
        f /= np.linalg.norm(f)
        r = np.cross(np.asarray(self.up, float), f)
        if np.linalg.norm(r) < 1e-9:           # looking straight up or down
            r = np.cross((0.0, 0.0, 1.0), f)
        r /= np.linalg.norm(r)
        return f, r, np.cross(f, r)

    def rays(self, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
        """Origins and unit directions (H, W, 3) through pixel centres, row 0 at the top."""
        f, r, u = self.basis()
        t = math.tan(math.radians(self.fov_y) / 2)
        xs = ((np.arange(width) + 0.5) / width * 2 - 1) * t * width / height
        ys = (1 - (np.arange(height) + 0.5) / height * 2) * t
        d = f + xs[None, :, None] * r + ys[:, None, None] * u
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        return np.broadcast_to(np.asarray(self.position, float), d.shape).copy(), d


@dataclass
class Light:
    direction: Vec3 = (0.5, -0.707, 0.5)      # the way the light travels, as in the original
    colour: Vec3 = (1.0, 1.0, 1.0)
    ambient: float = 0.25


@dataclass
class RenderSettings:
    max_steps: int = 225                      # the original's
    hit_epsilon: float = 1e-4                 # relative: a hit is d < eps * max(1, t)
    max_distance: float = 1000.0
    shadows: bool = True
    ambient_occlusion: bool = True
    original_look: bool = False               # Lambert only, like the original
    sky_bottom: Vec3 = (0.863, 0.983, 1.0)    # the original's gradient
    sky_top: Vec3 = (1.0, 1.0, 1.0)


@dataclass
class Scene:
    shapes: list[Shape] = field(default_factory=list)
    camera: Camera = field(default_factory=Camera)
    light: Light = field(default_factory=Light)
    settings: RenderSettings = field(default_factory=RenderSettings)
    name: str = ""

    def visible_shapes(self) -> list[Shape]:
        return [s for s in self.shapes if s.visible]

    def structure_key(self) -> str:
        """Hash of what the generated shader depends on; parameter edits leave it unchanged."""
        # blend is not structural: the operations branch on k = 0 at run time
        parts = [f"{s.index}:{int(s.op)}:{int(math.isfinite(s.bounding_sphere()[1]))}"
                 for s in self.visible_shapes()]
        return hashlib.sha1(";".join(parts).encode()).hexdigest()[:16]

    def validate(self) -> "Scene":
        for row, s in enumerate(self.shapes):
            validate_shape(s, row)
        return self

    def world_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        boxes = [s.world_bounds() for s in self.visible_shapes() if s.op != Op.SUBTRACT]
        if not boxes:
            raise SceneError("the scene has no visible shapes")
        return np.min([b[0] for b in boxes], 0), np.max([b[1] for b in boxes], 0)


def validate_shape(s: Shape, row: int | None = None) -> None:
    try:
        p = prims.get(s.index)
    except KeyError as e:
        raise SceneError(str(e.args[0]), row, "shape") from None
    try:
        Op(int(s.op))
    except ValueError:
        raise SceneError(f"unknown operation {s.op!r}; allowed 0 (union), 1 (intersect), "
                         "2 (subtract)", row, "operation") from None
    _finite(s.blend, row, "blend")
    if not 0.0 <= s.blend <= 1.0:
        raise SceneError(f"blend factor {s.blend} outside [0, 1]", row, "blend")
    for axis, v in zip("xyz", s.position):
        _finite(v, row, f"pos_{axis}")
    for axis, v in zip("xyz", s.rotation):
        _finite(v, row, f"rot_{axis}")
    for name, v in zip(("hue", "sat", "val"), s.hsv):
        _finite(v, row, name)
        if not 0.0 <= v <= 1.0:
            raise SceneError(f"{name} {v} outside [0, 1]", row, name)
    if len(s.dims) != 12:
        raise SceneError(f"expected 12 dimension slots, got {len(s.dims)}", row, "a..l")
    for key, v in zip(prims.SLOT_KEYS, s.dims):
        _finite(v, row, key)
    for slot in p.slots:
        v = s.dims[slot.index]
        if not slot.lo <= v <= slot.hi:
            raise SceneError(f"{p.name} {slot.label} = {v} outside [{slot.lo}, {slot.hi}]",
                             row, slot.key)


def _finite(v, row, column) -> None:
    if not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(float(v)):
        raise SceneError(f"value {v!r} is not a finite number", row, column)


def euler_matrix(degrees: Vec3) -> np.ndarray:
    """Unity's Quaternion.Euler as a matrix: rotate about Z, then X, then Y (world axes)."""
    x, y, z = (math.radians(a) for a in degrees)
    cx, sx, cy, sy, cz, sz = math.cos(x), math.sin(x), math.cos(y), math.sin(y), math.cos(z), math.sin(z)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return ry @ rx @ rz


def hsv_to_rgb(hsv: Vec3) -> Vec3:
    return colorsys.hsv_to_rgb(*hsv)


def rgb_to_hsv(rgb: Vec3) -> Vec3:
    return colorsys.rgb_to_hsv(*rgb)
