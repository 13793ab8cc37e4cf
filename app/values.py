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

from typing import Optional

import numpy as np

from sdfcore.scene import (Camera, SceneError, Shape, validate_camera, validate_light,
                           validate_settings, validate_shape)


def short(v: float) -> float:
    """A float32 widget's value as the shortest decimal that is the same float32 (0.45, not
    0.44999998807907104); numpy's str of a float32 is that decimal (non-finite stays so)."""
    return float(str(np.float32(v)))


def short_all(values) -> tuple:
    return tuple(short(v) for v in values)


def shape_problem(shape: Shape) -> Optional[str]:
    """Why the file format would refuse `shape` (None: it would read it back as it is)."""
    return _problem(validate_shape, shape)


def camera_problem(camera: Camera) -> Optional[str]:
    """Why the CSV's camera columns would refuse `camera` (the view camera's field of view
    typed as nan or 500 included)."""
    return _problem(validate_camera, camera)


def settings_problem(field: str, value) -> Optional[str]:
    """Why the core would refuse these render settings, this light or this scene camera."""
    check = {"camera": validate_camera, "light": validate_light,
             "settings": validate_settings}[field]
    return _problem(check, value)


def _problem(check, value) -> Optional[str]:
    try:
        check(value)
    except SceneError as e:
        return str(e)
    return None
