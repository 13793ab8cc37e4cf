"""The viewport's gizmo (ImGuizmo): move (W/G), rotate (E/R) and scale (S) the selection.

With several shapes selected the gizmo sits at their centre and moves, turns or scales the
group about it, as one undo step per drag. Holding Ctrl while dragging snaps: moves to
0.25-unit steps, turns to 15 degrees, scale factors to 0.1 (ImGuizmo snaps the whole drag,
not each frame's step). Shapes have no scale of their own (the file has none), so scaling
multiplies a shape's length slots (radii, half-sizes, heights, end points; not angles,
ratios, iteration counts or a plane's normal) by one factor, however the handle is dragged.
"""
from __future__ import annotations

import time

import numpy as np
from imgui_bundle import imgui, imguizmo

from sdfcore.scene import euler_matrix

from .. import camera as cam_math
from ..values import short, short_all

gz = imguizmo.im_guizmo
OPS = {"translate": gz.OPERATION.translate, "rotate": gz.OPERATION.rotate,
       "scale": gz.OPERATION.scale}
SNAP = {"translate": 0.25, "rotate": 15.0, "scale": 0.1}


def scaled(shape, factor: float):
    """`shape` with its length slots times `factor`, each kept in its slot's range."""
    dims = list(shape.dims)
    for slot in shape.primitive.slots:
        if not slot.length:
            continue                     # an angle, a slope, a ratio, a count or a direction
        dims[slot.index] = min(max(short(dims[slot.index] * factor), slot.lo), slot.hi)
    return shape.copy(dims=tuple(dims))


def _factor(m: np.ndarray) -> float:
    """One scale factor from ImGuizmo's scaled matrix: the axis dragged farthest from 1."""
    s = np.linalg.norm(m[:3, :3], axis=0)
    return float(s[np.argmax(np.abs(np.log(np.maximum(s, 1e-6))))])


def draw(state, app, x, y, w, h) -> None:
    nav = app.nav
    gz.begin_frame()
    gz.set_drawlist()
    gz.set_rect(x, y, w, h)
    gz.set_orthographic(False)
    group = [i for i in state.selected_indices if state.scene.shapes[i].visible]
    if not group:
        nav.gizmo_using = nav.gizmo_over = False
        return
    shapes = {i: state.scene.shapes[i] for i in group}
    if not nav.gizmo_using:
        nav.gizmo_start = dict(shapes)    # the drag's start: scale is relative to it
    op_name = state.view.gizmo_op if state.view.gizmo_op in OPS else "translate"
    single = len(group) == 1
    if single:
        s = shapes[group[0]]
        centre, rotation = np.asarray(s.position, float), s.rotation
    else:
        start = nav.gizmo_start if op_name == "scale" else shapes
        centre = np.mean([start[i].position for i in group], axis=0)
        rotation = (0.0, 0.0, 0.0)        # a group turns about the world axes
    cam = state.view.camera
    view = gz.Matrix16(cam_math.view_to_gizmo(cam))
    proj = gz.Matrix16(cam_math.projection_to_gizmo(cam, w / h))
    model = gz.Matrix16(cam_math.to_gizmo(cam_math.model_matrix(centre, rotation)))
    io = imgui.get_io()
    snap = gz.Matrix3([SNAP[op_name]] * 3) if io.key_ctrl else None
    changed = gz.manipulate(view, proj, OPS[op_name], gz.MODE.world, model, None, snap)
    was_using = nav.gizmo_using
    nav.gizmo_using = gz.is_using()
    nav.gizmo_over = gz.is_over()
    if nav.gizmo_using and not was_using:
        nav.gizmo_drags += 1
    if not changed:
        return
    m = cam_math.from_gizmo(model.values)
    after = _transform(op_name, m, centre, shapes, nav.gizmo_start, single)
    if single:
        i = group[0]
        state.edit_shape(i, key="gizmo", continuous=True,
                         **{k: getattr(after[i], k) for k in ("position", "rotation", "dims")})
    else:
        state.edit_shapes(after, key="gizmo", continuous=True)
    state.view.interacting_until = time.monotonic() + 0.2


def _transform(op_name, m, centre, shapes, start, single) -> dict:
    """The shapes after this frame's gizmo matrix `m` (world space, from ImGuizmo)."""
    out = {}
    if op_name == "translate":
        # ImGuizmo moves the matrix it was given this frame: the step is relative to it
        delta = m[:3, 3] - centre
        for i, s in shapes.items():
            out[i] = s.copy(position=short_all(np.add(s.position, delta)))
    elif op_name == "rotate":
        if single:
            (i, s), = shapes.items()
            # nearest the angles the shape had: a turn past 90 degrees must not flip them
            return {i: s.copy(rotation=cam_math.euler_near(m[:3, :3], s.rotation))}
        turn = m[:3, :3]                  # this frame's turn: the group's matrix had none
        for i, s in shapes.items():
            pos = centre + turn @ (np.asarray(s.position, float) - centre)
            rot = turn @ euler_matrix(s.rotation)
            out[i] = s.copy(position=short_all(pos), rotation=cam_math.euler_near(rot, s.rotation))
    else:
        # ImGuizmo's scale is the whole drag's, applied to a matrix of scale 1: from the start
        f = _factor(m)
        for i, s in shapes.items():
            first = start.get(i, s)
            pos = centre + f * (np.asarray(first.position, float) - centre)
            out[i] = scaled(first, f).copy(position=short_all(pos) if not single else s.position,
                                           rotation=s.rotation)
    return out
