"""What an edited value may be, and how it is stored: one rule with the CSV file.

Every widget edit passes through here before it becomes a command, so the inspector, the
gizmo and the render tab never hold a value the file format would refuse (nan in a blend
turned the whole viewport black; a nan radius made autosave and Save fail later, far from
the edit). The rule is the CSV reader's own: a shape through ``scene.validate_shape`` (what
``csvio.parse`` calls on every row), a camera through an actual write and read of one row,
so that a check the reader gains later applies here too without a second copy.

ImGui's widgets hold float32; a typed 0.45 comes back as 0.44999998807907104, which the
writer's shortest float64 form then keeps. ``short`` stores the shortest decimal that reads
back as the same float32 instead (what the user typed or dragged to, as the field shows it).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np

from sdfcore.scene import Camera, Scene, SceneError, Shape, validate_shape


def short(v: float) -> float:
    """A float32 widget's value as the shortest decimal that is the same float32 (0.45, not
    0.44999998807907104); numpy's str of a float32 is that decimal (non-finite stays so)."""
    return float(str(np.float32(v)))


def short_all(values) -> tuple:
    return tuple(short(v) for v in values)


def shape_problem(shape: Shape) -> Optional[str]:
    """Why the file format would refuse `shape` (None: it would read it back as it is)."""
    try:
        validate_shape(shape)
    except SceneError as e:
        return str(e)
    return None


def camera_problem(camera: Camera) -> Optional[str]:
    """Why the CSV's camera columns would refuse `camera`: written and read back through
    ``csvio`` with one shape, so the reader's rule (finite, field of view in [1, 179), not
    at its target) is the one applied."""
    from sdfcore import csvio
    if not all(_finite(v) for v in (*camera.position, *camera.target, camera.fov_y)):
        return "camera values must be finite numbers"
    try:
        text = csvio.format_scenes({"x.png": Scene(shapes=[Shape()], camera=camera)},
                                   include_camera=True)
        csvio.parse(text, source="camera")
    except SceneError as e:
        return str(e).replace("row 1, ", "")
    return None


def settings_problem(field: str, value) -> Optional[str]:
    """Render settings and the light are not in the CSV; their rule: finite numbers, a
    positive step count, epsilon and distance, an ambient and colours in [0, 1], a light
    direction that is not zero."""
    if field == "camera":
        return camera_problem(value)
    for f in dataclasses.fields(value):
        v = getattr(value, f.name)
        for c in (v if isinstance(v, tuple) else (v,)):
            if isinstance(c, (int, float)) and not isinstance(c, bool) and not _finite(c):
                return f"{f.name.replace('_', ' ')}: {c!r} is not a finite number"
    if field == "settings":
        for name in ("max_steps", "hit_epsilon", "max_distance"):
            if not getattr(value, name) > 0:
                return f"{name.replace('_', ' ')} must be above 0"
        for name in ("sky_bottom", "sky_top"):
            if not all(0.0 <= c <= 1.0 for c in getattr(value, name)):
                return f"{name.replace('_', ' ')} components must be in [0, 1]"
    if field == "light":
        if math.hypot(*value.direction) < 1e-9:
            return "the light direction must not be zero"
        if not 0.0 <= value.ambient <= 1.0:
            return f"ambient {value.ambient} outside [0, 1]"
        if not all(0.0 <= c <= 1.0 for c in value.colour):
            return "light colour components must be in [0, 1]"
    return None


def _finite(v) -> bool:
    try:
        return math.isfinite(float(v))
    except (TypeError, ValueError):
        return False
