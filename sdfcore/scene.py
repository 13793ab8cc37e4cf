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
        """Every value the renderer, the mesher and the file format read (see check_value)."""
        for row, s in enumerate(self.shapes):
            validate_shape(s, row)
        validate_camera(self.camera)
        validate_light(self.light)
        validate_settings(self.settings)
        return self

    def world_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        boxes = [s.world_bounds() for s in self.visible_shapes() if s.op != Op.SUBTRACT]
        if not boxes:
            raise SceneError("the scene has no visible shapes")
        return np.min([b[0] for b in boxes], 0), np.max([b[1] for b in boxes], 0)


# One rule for every way a value arrives (CSV, command line, editor): finite, and inside the
# stated world. Why a world size at all: the GPU holds positions as float32, so past ~1e38 they
# become inf and the renderer's screen rectangles NaN (issue 13 item 7), and far before that a
# coordinate stops meaning anything (float32 spacing is 0.001 at 1e4, 1 unit at 1e7). The
# raymarcher sees at most max_distance (1000 by default) from the camera; 1e4 leaves room for
# cameras pulled far back without admitting values no picture can show.
WORLD_SIZE = 1e4           # |x|, |y|, |z| of positions, camera points and targets
ANGLE_LIMIT = 1e5          # degrees: float32 turns 1e5 deg to within 0.01 deg; beyond, noise
MAX_STEPS = 10_000         # march steps: 225 is the original's; the editor's slider stops at 1024
FOV_RANGE = (1.0, 179.0)   # degrees, the lower bound included, the upper not


def check_value(value, lo: float, hi: float, what: str, row: int | None = None,
                column: str | None = None, hi_open: bool = False) -> float:
    """`value` as a float if it is a finite number in [lo, hi] (or [lo, hi) with hi_open), else
    SceneError naming `what` (and the CSV row / column where given). The editor's fields, the
    CLI's options and the CSV reader all call this (or the validate_* built on it), so the three
    never disagree about what a scene may hold."""
    if not isinstance(value, (int, float, np.floating, np.integer)) or not math.isfinite(value):
        raise SceneError(f"{what} {value!r} is not a finite number", row, column)
    v = float(value)
    if not lo <= v <= hi or (hi_open and v >= hi):
        upper = f"{hi:g})" if hi_open else f"{hi:g}]"
        shown = value if type(value) in (int, float) else v     # -1 stays -1, not -1.0
        raise SceneError(f"{what} {shown!r} outside [{lo:g}, {upper}", row, column)
    return v


def _check_vec(values, lo, hi, what, row=None, columns=None) -> None:
    if len(values) != 3:
        raise SceneError(f"{what} needs three numbers, got {len(values)}", row)
    for k, v in enumerate(values):
        check_value(v, lo, hi, what, row, columns[k] if columns else None)


def validate_camera(c: Camera, row: int | None = None) -> None:
    """Position and target inside the world, apart from each other, a finite non-zero up, a
    field of view in FOV_RANGE. `row` (a CSV row) names the cam_* columns in the message."""
    cols = (lambda *names: names if row is not None else None)
    _check_vec(c.position, -WORLD_SIZE, WORLD_SIZE, "camera position", row,
               cols("cam_x", "cam_y", "cam_z"))
    _check_vec(c.target, -WORLD_SIZE, WORLD_SIZE, "camera target", row,
               cols("cam_tx", "cam_ty", "cam_tz"))
    _check_vec(c.up, -WORLD_SIZE, WORLD_SIZE, "camera up", row)
    check_value(c.fov_y, *FOV_RANGE, "field of view", row, "cam_fov" if row is not None else None,
                hi_open=True)
    p, t = np.asarray(c.position, float), np.asarray(c.target, float)
    # relative: float32 cannot tell apart two points closer than ~1e-7 of their size
    if np.linalg.norm(t - p) <= 1e-6 * max(1.0, np.abs(p).max(), np.abs(t).max()):
        raise SceneError("camera position equals its target (nothing to look along)", row,
                         "cam_x" if row is not None else None)
    if np.linalg.norm(np.asarray(c.up, float)) < 1e-9:
        raise SceneError("camera up vector is zero", row)


def validate_light(light: Light) -> None:
    """A finite, non-zero direction (it is normalised), colour and ambient in [0, 1]."""
    _check_vec(light.direction, -WORLD_SIZE, WORLD_SIZE, "light direction")
    if np.linalg.norm(np.asarray(light.direction, float)) < 1e-9:
        raise SceneError("light direction is zero; give the way the light travels, e.g. 0.5,-0.707,0.5")
    _check_vec(light.colour, 0.0, 1.0, "light colour")
    check_value(light.ambient, 0.0, 1.0, "ambient light")


def validate_settings(st: RenderSettings) -> None:
    """March steps a whole number in [1, MAX_STEPS]; the relative hit epsilon in (0, 1]; the
    march's reach positive and inside the world's diagonal; sky colours in [0, 1]."""
    if isinstance(st.max_steps, bool) or not float(check_value(st.max_steps, 1, MAX_STEPS,
                                                               "march steps")).is_integer():
        raise SceneError(f"march steps {st.max_steps!r} is not a whole number")
    check_value(st.hit_epsilon, 0.0, 1.0, "hit epsilon")
    if st.hit_epsilon <= 0:
        raise SceneError(f"hit epsilon {st.hit_epsilon:g} must be above 0")
    check_value(st.max_distance, 1e-3, 4 * WORLD_SIZE, "max distance")
    _check_vec(st.sky_bottom, 0.0, 1.0, "sky colour (bottom)")
    _check_vec(st.sky_top, 0.0, 1.0, "sky colour (top)")


def _whole_number(v) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, bool)


def validate_shape(s: Shape, row: int | None = None) -> None:
    # the index and the operation pick code: 1.5 is neither primitive 1 nor 2 (found by the fuzz
    # test, tests/test_fuzz_values.py: the writer then produced a CSV its reader refused)
    if not _whole_number(s.index):
        raise SceneError(f"shape index {s.index!r} is not a whole number", row, "shape")
    if not _whole_number(s.op):
        raise SceneError(f"operation {s.op!r} is not a whole number", row, "operation")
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
        check_value(v, -WORLD_SIZE, WORLD_SIZE, f"pos_{axis}", row, f"pos_{axis}")
    for axis, v in zip("xyz", s.rotation):
        check_value(v, -ANGLE_LIMIT, ANGLE_LIMIT, f"rot_{axis}", row, f"rot_{axis}")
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
    # slots the primitive does not read still travel to the GPU as float32: 3.4e38 there is inf
    # (found by tests/test_fuzz_values.py)
    used = {slot.index for slot in p.slots}
    for k, (key, v) in enumerate(zip(prims.SLOT_KEYS, s.dims)):
        if k not in used:
            check_value(v, -WORLD_SIZE, WORLD_SIZE, f"unused slot {key}", row, key)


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


def euler_from_matrix(r: np.ndarray) -> tuple[float, float, float]:
    """Inverse of ``euler_matrix`` (R = Ry Rx Rz): degrees (x, y, z), x in [-90, 90]. At gimbal
    lock (cos x ~ 0) y and z turn about one axis; everything goes into y."""
    r = np.asarray(r, float)[:3, :3]
    x = math.asin(max(-1.0, min(1.0, float(-r[1, 2]))))
    if abs(math.cos(x)) > 1e-6:
        y = math.atan2(r[0, 2], r[2, 2])
        z = math.atan2(r[1, 0], r[1, 1])
    else:
        y = math.atan2(-r[2, 0], r[0, 0])
        z = 0.0
    return math.degrees(x), math.degrees(y), math.degrees(z)


def blend_reach(shapes) -> float:
    """How far outside its hard-CSG surface a scene's surface can lie, in world units: every
    bound, box and cull rectangle grows by this (plus its own numeric margin). A smooth union
    (opUnion: mix(acc, d, h) - k h (1 - h)) lowers the field by at most k/4, and successive
    unions' lowerings add up; smooth intersections and subtractions only raise it."""
    return sum(s.blend * BLEND_SCALE / 4 for s in shapes if s.op == Op.UNION and s.blend > 0)


def hsv_to_rgb(hsv: Vec3) -> Vec3:
    return colorsys.hsv_to_rgb(*hsv)


def rgb_to_hsv(rgb: Vec3) -> Vec3:
    return colorsys.rgb_to_hsv(*rgb)
