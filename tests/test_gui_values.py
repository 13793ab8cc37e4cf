"""GUI tests of what the inspector and the gizmo store, in the real window under Xvfb (issue 13,
items 18-20 and the status line of 21): a typed nan is refused with the file's own message, a
typed 0.45 is saved as 0.45, a gizmo turn keeps the user's Euler angles, and the status line
follows the newest action. Helpers and the Xvfb fixture: test_gui_editor.
"""
from pathlib import Path

import numpy as np
import pytest

from test_gui_editor import (centre, click, display, drag, frames, key, move,  # noqa: F401
                             run_scenario, save)

THIS = Path(__file__).resolve()


def type_into(io, pos, text):
    """Ctrl+click a slider or drag field (ImGui's 'type a value'), type `text`, press Enter."""
    from imgui_bundle import imgui
    yield from move(io, pos)
    io.add_key_event(imgui.Key.mod_ctrl, True)
    yield from frames(1)
    io.add_mouse_button_event(0, True)
    yield from frames(2)
    io.add_mouse_button_event(0, False)
    io.add_key_event(imgui.Key.mod_ctrl, False)
    yield from frames(2)
    yield from key(io, imgui.Key.a, ctrl=True)          # replace whatever the field shows
    for ch in text:
        io.add_input_character(ord(ch))
    yield from frames(2)
    yield from key(io, imgui.Key.enter)
    yield from frames(2)


def _left_field(app, name):
    """A point inside the first component of a multi-field widget (position x)."""
    (x0, y0), (_x1, y1) = app.rects[name]
    return x0 + 12, (y0 + y1) / 2


def scenario_typed_values(app, out):
    from imgui_bundle import imgui
    io, st, r = imgui.get_io(), app.state, {}
    st.select(1)                                   # the default scene's sphere
    yield from frames(4)
    s0 = st.selected
    r["blend_before"], r["radius_before"] = s0.blend, s0.dims[0]
    r["position_before"] = list(s0.position)
    yield from type_into(io, centre(app, "inspector.blend"), "nan")
    r["blend_after_nan"], r["status_blend"] = st.selected.blend, st.status
    yield from type_into(io, centre(app, "inspector.dim.a"), "nan")
    r["radius_after_nan"], r["status_radius"] = st.selected.dims[0], st.status
    yield from type_into(io, _left_field(app, "inspector.position"), "nan")
    r["position_after_nan"], r["status_position"] = list(st.selected.position), st.status
    r["history_after_nans"] = len(st.history.undo_stack)
    # a value the file accepts is taken, as typed
    yield from type_into(io, centre(app, "inspector.dim.a"), "0.45")
    r["radius_typed"] = st.selected.dims[0]
    yield from type_into(io, centre(app, "inspector.blend"), "0.3")
    r["blend_typed"] = st.selected.blend
    saved = Path(out) / "typed.csv"
    app.dialogs.inject(str(saved))
    yield from key(io, imgui.Key.s, ctrl=True)
    r["saved"] = saved.read_text() if saved.exists() else ""
    # autosave writes the same scene: no 'not a finite number'
    st.AUTOSAVE_SECONDS = 0.0
    st.edit_shape(1, position=(0.0, 1.5, 0.0))
    yield from frames(2)
    r["autosave_status"] = st.status
    # the status line follows the newest action
    yield from key(io, imgui.Key.z, ctrl=True)
    r["status_after_undo"] = st.status
    yield from click(io, centre(app, "outliner.add"))
    yield from click(io, centre(app, "add.Exact distance"))
    yield from click(io, centre(app, "add.Sphere"))
    r["status_after_add"] = st.status
    save(out, r)


def test_typed_nan_refused_and_typed_decimal_saved_as_typed(display, tmp_path):
    r, out = run_scenario("scenario_typed_values", display, tmp_path, module=THIS)
    # nan never reaches the scene; the status line says why in the file's words
    assert r["blend_after_nan"] == r["blend_before"]
    assert r["radius_after_nan"] == r["radius_before"]
    assert r["position_after_nan"] == r["position_before"]
    for k in ("status_blend", "status_radius", "status_position"):
        assert r[k].startswith("not applied:") and "not a finite number" in r[k], r[k]
    assert "'blend'" in r["status_blend"] and "'a'" in r["status_radius"]
    assert "'pos_x'" in r["status_position"]
    assert r["history_after_nans"] == 0                 # no command was pushed
    # 0.45 typed is 0.45 stored and saved (not 0.44999998807907104)
    assert r["radius_typed"] == 0.45 and r["blend_typed"] == 0.3
    header, row = r["saved"].splitlines()[0].split(","), r["saved"].splitlines()[2].split(",")
    cells = dict(zip(header, row))
    assert cells["a"] == "0.45" and cells["blend"] == "0.3", cells
    assert "0.4499" not in r["saved"] and "0.2999" not in r["saved"]
    assert not r["autosave_status"].startswith("autosave failed"), r["autosave_status"]
    assert r["status_after_undo"] == "undo edit position"
    assert r["status_after_add"] == "add Sphere"


def scenario_gizmo_keeps_euler(app, out):
    """A shape turned 120 degrees about x, turned a little more with the rotate ring."""
    from imgui_bundle import imgui
    from app import camera as cm
    io, st, r = imgui.get_io(), app.state, {}
    st.select(1)
    st.edit_shape(1, rotation=(120.0, 0.0, 0.0))
    st.view.gizmo_op = "rotate"
    yield from frames(3)
    x, y, w, h = app.viewport_rect
    s0 = st.scene.shapes[1]
    r["rotation_before"] = list(s0.rotation)
    c = cm.project(st.view.camera, s0.position, w, h)
    ring = None
    for dist in range(10, 220, 3):
        p = (x + c[0] + dist * 0.7071, y + c[1] - dist * 0.7071)
        yield from move(io, p)
        if app.nav.gizmo_over:
            ring = p
            break
    r["ring_found"] = ring is not None
    if ring:
        yield from drag(io, ring, (ring[0] + 25, ring[1] + 25), steps=6)
    r["rotation_after"] = list(st.scene.shapes[1].rotation)
    save(out, r)


def test_gizmo_turn_keeps_the_users_euler_angles(display, tmp_path):
    from sdfcore.scene import euler_matrix
    r, _ = run_scenario("scenario_gizmo_keeps_euler", display, tmp_path, module=THIS)
    assert r["ring_found"]
    before, after = np.array(r["rotation_before"]), np.array(r["rotation_after"])
    turned = np.degrees(np.arccos(np.clip(
        (np.trace(euler_matrix(tuple(before)).T @ euler_matrix(tuple(after))) - 1) / 2, -1, 1)))
    assert turned > 3.0                                # the ring turned it
    # the user's form of the angles, changed by the turn: x stays past 90 (the [-90, 90]
    # form read back (60, 180, 180) plus the turn), and the other form of the same
    # rotation is farther from what the user had
    other = np.array([180.0 - after[0], after[1] + 180.0, after[2] + 180.0])
    other += 360.0 * np.round((before - other) / 360.0)
    assert np.allclose(euler_matrix(tuple(other)), euler_matrix(tuple(after)), atol=1e-6)
    assert after[0] > 90.0, after
    assert np.abs(after - before).sum() < np.abs(other - before).sum(), (after, other)


def test_euler_near_keeps_the_reference_form():
    from app.camera import euler_from_matrix, euler_near
    from sdfcore.scene import euler_matrix
    for ref in [(123, 0, 0), (90, 30, 10), (-170, 45, 200), (300, 10, -20), (-90, 0, 45)]:
        m = euler_matrix(ref)
        assert euler_near(m, ref) == pytest.approx(ref, abs=1e-5)
    # a small step from the reference gives the nearby angles, not the [-90, 90] form
    m = euler_matrix((125.0, 0.0, 0.0))
    assert euler_from_matrix(m) == pytest.approx((55.0, 180.0, 180.0))
    assert euler_near(m, (123.0, 0.0, 0.0)) == pytest.approx((125.0, 0.0, 0.0))


def test_values_rule_is_the_csv_readers():
    """The inspector's checks and the CSV reader agree: what one refuses the other does."""
    from app.values import camera_problem, settings_problem, shape_problem, short
    from sdfcore import csvio
    from sdfcore.scene import Camera, Light, RenderSettings, Scene, SceneError, Shape
    assert short(0.44999998807907104) == 0.45 and short(np.float32(1e-5)) == 1e-5
    for bad in (Shape(blend=float("nan")), Shape(blend=1.5), Shape(position=(0.0, float("inf"), 0.0)),
                Shape.of(2, slots={"a": -1.0}), Shape(position=(2e4, 0.0, 0.0))):
        assert shape_problem(bad)
        text = csvio.format_scenes({"x.png": Scene(shapes=[bad])})
        with pytest.raises(SceneError):
            csvio.parse(text)
    assert shape_problem(Shape.of(2, slots={"a": 0.45})) is None
    for cam in (Camera(fov_y=float("nan")), Camera(fov_y=500.0), Camera(fov_y=0.5),
                Camera(position=(0.0, 0.0, 0.0))):
        assert camera_problem(cam)
    assert camera_problem(Camera(fov_y=60.0)) is None
    assert settings_problem("settings", RenderSettings(hit_epsilon=float("nan")))
    assert settings_problem("settings", RenderSettings(max_distance=-1.0))
    assert settings_problem("light", Light(direction=(float("nan"), 0.0, 1.0)))
    assert settings_problem("light", Light(direction=(0.0, 0.0, 0.0)))
    assert settings_problem("settings", RenderSettings()) is None
    assert settings_problem("light", Light()) is None
