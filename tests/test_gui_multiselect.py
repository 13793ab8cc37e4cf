"""GUI tests of the Blender / Unity habits of issue 13 item 22, in the real window under Xvfb:
Ctrl/Shift-click selection in the outliner and the viewport, the gizmo moving a group as one
undo step, the scale gizmo on S, Ctrl snapping while dragging, and a click on a dimension
field that leaves its value alone. Helpers and the Xvfb fixture: test_gui_editor.
"""
from pathlib import Path

import numpy as np
import pytest

from test_gui_editor import (centre, click, display, drag, frames, key, move,  # noqa: F401
                             run_scenario, save, settle)

THIS = Path(__file__).resolve()
X = (-3.0, 0.0, 3.0)                # the three spheres' x (radius 0.6, y = z = 0)


def with_mod(io, mod, steps):
    """Run the input `steps` (a generator) with a modifier held, as a user holds Ctrl."""
    io.add_key_event(mod, True)
    yield from frames(1)
    yield from steps
    io.add_key_event(mod, False)
    yield from frames(2)


def screen(app, point):
    from app import camera as cm
    x, y, w, h = app.viewport_rect
    px, py = cm.project(app.state.view.camera, point, w, h)
    return x + px, y + py


def find_handle(app, io, origin, axis=(1.0, 0.0, 0.0)):
    """A point on the gizmo's handle along `axis` from `origin` (world), or None."""
    c = np.array(screen(app, origin))
    e = np.array(screen(app, np.add(origin, axis)))
    d = (e - c) / np.linalg.norm(e - c)
    for dist in range(20, 220, 4):
        p = tuple(c + d * dist)
        yield from move(io, p)
        if app.nav.gizmo_over:
            return p, d
    return None, d


def scenario_multiselect(app, out):
    from imgui_bundle import imgui
    from sdfcore.scene import Scene, Shape
    io, st, r = imgui.get_io(), app.state, {}
    K = imgui.Key
    shapes = [Shape.of(2, slots={"a": 0.6}, position=(x, 0.0, 0.0), rgb=rgb)
              for x, rgb in zip(X, ((0.9, 0.2, 0.2), (0.2, 0.9, 0.2), (0.2, 0.2, 0.9)))]
    st.replace_scene(Scene(shapes=shapes, name="three.png"), None)
    st.view.show_grid = False
    yield from settle(app)
    # the outliner: click, Ctrl-click adds, Shift-click takes the range, Ctrl-click removes
    yield from click(io, centre(app, "outliner.row0"))
    r["click"] = st.selected_indices
    yield from with_mod(io, K.mod_ctrl, click(io, centre(app, "outliner.row2")))
    r["ctrl_click"] = st.selected_indices
    yield from click(io, centre(app, "outliner.row0"))
    yield from with_mod(io, K.mod_shift, click(io, centre(app, "outliner.row2")))
    r["shift_click"] = st.selected_indices
    yield from with_mod(io, K.mod_ctrl, click(io, centre(app, "outliner.row1")))
    r["ctrl_click_off"] = st.selected_indices
    # the viewport: a click on the sky selects nothing, on a shape picks it, Ctrl-click and
    # Shift-click add another (the group's gizmo sat on the middle sphere)
    x, y, _w, _h = app.viewport_rect
    yield from click(io, (x + 30, y + 40))
    r["sky"] = st.selected_indices
    yield from click(io, screen(app, (X[1], 0.0, 0.0)))
    r["pick"] = st.selected_indices
    yield from with_mod(io, K.mod_ctrl, click(io, screen(app, (X[0], 0.0, 0.0))))
    r["pick_ctrl"] = st.selected_indices
    yield from with_mod(io, K.mod_shift, click(io, screen(app, (X[2], 0.0, 0.0))))
    r["pick_shift"] = st.selected_indices
    yield from with_mod(io, K.mod_shift, click(io, screen(app, (X[2], 0.0, 0.0))))
    r["pick_shift_off"] = st.selected_indices
    yield from settle(app)
    np.save(Path(out) / "group.npy", app.read_window())
    r["screen"] = [list(screen(app, (x, 0.0, 0.0))) for x in X]
    # the gizmo at the group's centre moves both, as one undo step
    before = [list(s.position) for s in st.scene.shapes]
    mid = tuple(np.mean([before[0], before[1]], axis=0))
    handle, d = yield from find_handle(app, io, mid)
    r["handle"] = handle is not None
    steps = len(st.history.undo_stack)
    if handle:
        yield from drag(io, handle, (handle[0] + d[0] * 80, handle[1] + d[1] * 80), steps=8)
    r["moved"] = [list(s.position) for s in st.scene.shapes]
    r["move_steps"] = len(st.history.undo_stack) - steps
    r["before"] = before
    yield from key(io, K.z, ctrl=True)
    r["after_undo"] = [list(s.position) for s in st.scene.shapes]
    # Ctrl while dragging snaps the move to 0.25 units
    handle, d = yield from find_handle(app, io, mid)
    if handle:
        yield from with_mod(io, K.mod_ctrl,
                            drag(io, handle, (handle[0] + d[0] * 70, handle[1] + d[1] * 70), steps=8))
    r["snapped"] = [list(s.position) for s in st.scene.shapes]
    yield from key(io, K.z, ctrl=True)
    # S: the scale gizmo; dragging its x handle outward scales the radius, not the place
    st.select(1)
    yield from move(io, screen(app, (X[1], 2.5, 0.0)))
    yield from key(io, K.s)
    r["gizmo_after_s"] = st.view.gizmo_op
    yield from frames(2)
    handle, d = yield from find_handle(app, io, (X[1], 0.0, 0.0))
    r["scale_handle"] = handle is not None
    if handle:
        yield from drag(io, handle, (handle[0] + d[0] * 60, handle[1] + d[1] * 60), steps=8)
    s1 = st.scene.shapes[1]
    r["scaled"] = [s1.dims[0], list(s1.position)]
    # a click on the radius field (no drag) leaves the value; a slider jumped to the click
    yield from key(io, K.w)
    radius = st.scene.shapes[1].dims[0]
    (x0, y0), (x1, y1) = app.rects["inspector.dim.a"]
    yield from click(io, (x1 - 12, (y0 + y1) / 2))
    r["field_click"] = [radius, st.scene.shapes[1].dims[0]]
    save(out, r)


def test_multiselect_group_move_scale_snap_and_field_click(display, tmp_path):
    r, out = run_scenario("scenario_multiselect", display, tmp_path, module=THIS)
    assert r["click"] == [0] and r["ctrl_click"] == [0, 2]
    assert r["shift_click"] == [0, 1, 2] and r["ctrl_click_off"] == [0, 2]
    assert r["sky"] == [] and r["pick"] == [1] and r["pick_ctrl"] == [0, 1]
    assert r["pick_shift"] == [0, 1, 2] and r["pick_shift_off"] == [0, 1]
    # the move: both selected spheres by the same step along x, the third not at all
    assert r["handle"]
    before, moved = np.array(r["before"]), np.array(r["moved"])
    step = moved - before
    assert step[0, 0] > 0.3 and step[0] == pytest.approx(step[1], abs=1e-5)
    assert step[0, 1:] == pytest.approx([0.0, 0.0], abs=1e-5)
    assert step[2] == pytest.approx([0.0, 0.0, 0.0])
    assert r["move_steps"] == 1 and np.allclose(r["after_undo"], before)
    # snapped: a whole number of 0.25 steps, and a real move
    snap = np.array(r["snapped"])[0, 0] - before[0, 0]
    assert abs(snap) >= 0.25 and snap / 0.25 == pytest.approx(round(snap / 0.25), abs=1e-4), snap
    assert r["gizmo_after_s"] == "scale" and r["scale_handle"]
    radius, position = r["scaled"]
    assert radius > 0.6 * 1.1 and position == [X[1], 0.0, 0.0]
    assert r["field_click"][1] == r["field_click"][0]
    # both selected spheres are outlined (orange), the third is not
    img = np.load(out / "group.npy").astype(int)
    orange = (img[..., 0] > 200) & (img[..., 1] > 110) & (img[..., 1] < 190) & (img[..., 2] < 100)
    near = []
    for px, py in r["screen"]:
        px, py = int(px), int(py)
        near.append(int(orange[py - 60:py + 60, px - 60:px + 60].sum()))
    assert near[0] > 100 and near[1] > 100 and near[2] == 0, near


def test_selection_modes_and_group_edit_without_a_window(tmp_path):
    """The state layer: toggle and range, a group edit is one undo step and keeps the group,
    commands that insert or remove shapes leave one selection, Del removes the group."""
    from app.panels.gizmo import scaled
    from app.state import EditorState
    from sdfcore import primitives as prims
    from sdfcore.scene import Scene, Shape
    shapes = [Shape.of(2, slots={"a": 0.5}, position=(float(k), 0.0, 0.0)) for k in range(4)]
    st = EditorState(Scene(shapes=shapes, name="four.png"), state_dir=tmp_path)
    st.select(1)
    st.select(3, "toggle")
    assert st.selected_indices == [1, 3] and st.selection == 3
    st.select(3, "toggle")
    assert st.selected_indices == [1] and st.selection == 1
    st.select(3, "range")
    assert st.selected_indices == [1, 2, 3]
    st.select(None, "toggle")                     # a Ctrl-click on the sky keeps the group
    assert st.selected_indices == [1, 2, 3]
    moved = {i: st.scene.shapes[i].copy(position=(i + 0.5, 1.0, 0.0)) for i in (1, 2, 3)}
    st.edit_shapes(moved, key="gizmo", continuous=True)
    st.edit_shapes({i: s.copy(position=(i + 0.75, 1.0, 0.0)) for i, s in moved.items()},
                   key="gizmo", continuous=True)
    st.end_drag()
    assert len(st.history.undo_stack) == 1 and st.selected_indices == [1, 2, 3]
    assert [s.position[0] for s in st.scene.shapes] == [0.0, 1.75, 2.75, 3.75]
    st.undo()
    assert [s.position[0] for s in st.scene.shapes] == [0.0, 1.0, 2.0, 3.0]
    assert st.selected_indices == [1, 2, 3]
    # Dup and Copy/Paste take the group and select the copies
    st.select(1)
    st.select(3, "toggle")
    st.duplicate_selected()
    assert [s.position[0] for s in st.scene.shapes] == [0.0, 1.0, 2.0, 3.0, 1.5, 3.5]
    assert st.selected_indices == [4, 5]
    st.copy_selected()
    st.paste()
    assert len(st.scene.shapes) == 8 and st.selected_indices == [6, 7]
    st.undo()
    st.undo()
    st.select(1)
    st.select(3, "range")
    # a group edit the file would refuse changes nothing
    st.edit_shapes({1: st.scene.shapes[1].copy(blend=float("nan"))})
    assert st.status.startswith("not applied: shape 1:") and len(st.history.undo_stack) == 0
    assert len(st.scene.shapes) == 4
    st.delete_selected()
    assert len(st.scene.shapes) == 1 and st.selected_indices == [0]
    st.undo()
    assert len(st.scene.shapes) == 4
    # the scale gizmo's factor applies to lengths only, within each slot's range
    torus = prims.BY_NAME.get("capped torus") or next(p for p in prims.PRIMITIVES if p.name == "CappedTorus")
    s = Shape.of(torus.index)
    big = scaled(s, 2.0)
    for slot in torus.slots:
        want = s.dims[slot.index] * (2.0 if slot.hi >= prims.BIG else 1.0)
        assert big.dims[slot.index] == pytest.approx(min(want, slot.hi)), slot.label
