"""GUI tests: the real editor window (glfw under Xvfb), driven by feeding ImGui IO events.

Each scenario is a generator run by ``app.window.run_editor`` one step per frame, in a
subprocess (the window's GL context must not meet the test session's EGL context in one
process). A scenario writes what it saw to ``results.json``; the test asserts on it here.
"""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
THIS = Path(__file__).resolve()


@pytest.fixture(scope="session")
def display():
    """An X display: the session's own, or an Xvfb started here and killed at the end."""
    sys.path.insert(0, str(ROOT))
    from bench.editor_scenes import xvfb
    with xvfb() as d:
        yield d


def run_scenario(name, display, tmp_path, scene=None, timeout=150, state_from=None, module=THIS):
    out = tmp_path / name
    out.mkdir()
    if state_from is not None:
        shutil.copytree(state_from, out / "state")
    code = (
        "import importlib.util, sys\n"
        f"sys.path[:0] = [{str(ROOT)!r}, {str(THIS.parent)!r}]\n"
        f"spec = importlib.util.spec_from_file_location('gui_scenarios', {str(module)!r})\n"
        "mod = importlib.util.module_from_spec(spec); spec.loader.exec_module(mod)\n"
        "from app.window import run_editor\n"
        f"out = {str(out)!r}\n"
        f"sys.exit(run_editor({str(scene) if scene else None!r}, headless=False, "
        f"state_dir=out + '/state', script=lambda app: mod.{name}(app, out)))\n")
    env = dict(os.environ, DISPLAY=display, SDFNET_STATE_DIR=str(out / "state"))
    proc = subprocess.run([sys.executable, "-c", code], cwd=out, env=env, capture_output=True,
                          text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stderr[-3000:]
    results = out / "results.json"
    assert results.exists(), "scenario ended early:\n" + proc.stderr[-3000:]
    return json.loads(results.read_text()), out


# --- input helpers (used inside the editor process) -------------------------------------------
def frames(n=1):
    for _ in range(n):
        yield


def move(io, pos):
    io.add_mouse_pos_event(float(pos[0]), float(pos[1]))
    yield from frames(2)


def click(io, pos):
    yield from move(io, pos)
    io.add_mouse_button_event(0, True)
    yield from frames(2)
    io.add_mouse_button_event(0, False)
    yield from frames(2)


def drag(io, start, end, steps=6, button=0):
    yield from move(io, start)
    io.add_mouse_button_event(button, True)
    yield from frames(2)
    for k in range(1, steps + 1):
        t = k / steps
        yield from move(io, (start[0] + (end[0] - start[0]) * t, start[1] + (end[1] - start[1]) * t))
    io.add_mouse_button_event(button, False)
    yield from frames(3)


def key(io, k, ctrl=False, shift=False):
    from imgui_bundle import imgui
    if ctrl:
        io.add_key_event(imgui.Key.mod_ctrl, True)
    if shift:
        io.add_key_event(imgui.Key.mod_shift, True)
    io.add_key_event(k, True)
    yield from frames(2)
    io.add_key_event(k, False)
    if ctrl:
        io.add_key_event(imgui.Key.mod_ctrl, False)
    if shift:
        io.add_key_event(imgui.Key.mod_shift, False)
    yield from frames(2)


def centre(app, name):
    (x0, y0), (x1, y1) = app.rects[name]
    return (x0 + x1) / 2, (y0 + y1) / 2


def settle(app, limit=120):
    """Frames until the editor would stop drawing (lazy redraw reached)."""
    import time as _t
    for _ in range(limit):
        app.state.view.interacting_until = min(app.state.view.interacting_until, _t.monotonic())
        yield
        if not app.wants_frame():
            return


def save(out, results):
    Path(out, "results.json").write_text(json.dumps(results, indent=1))


# --- scenarios (run inside the editor process) -------------------------------------------------
def scenario_edit_save_reload(app, out):
    from imgui_bundle import imgui
    from sdfcore import csvio
    io, st, r = imgui.get_io(), app.state, {}
    yield from frames(3)
    r["shapes_before"] = len(st.scene.shapes)
    yield from click(io, centre(app, "outliner.add"))
    yield from click(io, centre(app, "add.Exact distance"))
    yield from click(io, centre(app, "add.Sphere"))
    yield from frames(2)
    r["shapes_after_add"] = len(st.scene.shapes)
    r["selected_index"] = st.selected.index if st.selected else None
    r["radius_default"] = st.selected.dims[0]
    steps_before = len(st.history.undo_stack)
    (x0, y0), (x1, y1) = app.rects["inspector.dim.a"]
    mid = ((x0 + x1) / 2, (y0 + y1) / 2)
    yield from drag(io, mid, (mid[0] + 60, mid[1]), steps=8)
    r["radius_dragged"] = st.selected.dims[0]
    r["drag_steps"] = len(st.history.undo_stack) - steps_before
    yield from key(io, imgui.Key.z, ctrl=True)
    r["radius_after_undo"] = st.selected.dims[0]
    yield from key(io, imgui.Key.z, ctrl=True, shift=True)
    r["radius_after_redo"] = st.selected.dims[0]
    saved = Path(out) / "edited.csv"
    app.dialogs.inject(str(saved))
    yield from key(io, imgui.Key.s, ctrl=True)
    r["saved_exists"] = saved.exists()
    r["dirty_after_save"] = st.dirty
    shapes_saved = [s.copy() for s in st.scene.shapes]
    st.new()
    yield from frames(2)
    app.dialogs.inject(str(saved))
    yield from key(io, imgui.Key.o, ctrl=True)
    yield from frames(2)
    r["reloaded_equal"] = st.scene.shapes == shapes_saved
    r["reloaded_csv_equal"] = csvio.format_scenes({st.scene.name: st.scene}) == saved.read_text()
    r["title"] = st.title
    # the background job runner: a render to file while the UI keeps drawing
    from app.panels import integrations
    d = integrations._dialogs(app)["render"]
    d.width, d.height, d.views, d.path = 160, 120, 2, str(Path(out) / "job.png")
    integrations.start_render(st, app, d)
    job = st.jobs.jobs[-1]
    frames_during = 0
    import time as _t
    end = _t.monotonic() + 60
    while job.active and _t.monotonic() < end:
        frames_during += 1
        yield
    r["job_status"], r["job_frames_during"] = job.status, frames_during
    r["job_files"] = sorted(p.name for p in Path(out).glob("job_*.png"))
    save(out, r)


def scenario_gizmo_drag(app, out):
    from imgui_bundle import imgui
    from app import camera as cm
    io, st, r = imgui.get_io(), app.state, {}
    st.select(0)
    yield from frames(3)
    x, y, w, h = app.viewport_rect
    s = st.selected
    cam = st.view.camera
    c = cm.project(cam, s.position, w, h)
    e = cm.project(cam, np.add(s.position, (1.0, 0.0, 0.0)), w, h)
    d = np.subtract(e, c)
    d /= np.linalg.norm(d)
    r["position_before"] = list(s.position)
    r["camera_before"] = list(cam.position)
    found = None
    for dist in range(20, 200, 4):
        p = (x + c[0] + d[0] * dist, y + c[1] + d[1] * dist)
        yield from move(io, p)
        if app.nav.gizmo_over:
            found = (p, dist)
            break
    r["handle_found"] = found is not None
    if found:
        p, dist = found
        steps_before = len(st.history.undo_stack)
        p_end = (p[0] + d[0] * 80, p[1] + d[1] * 80)
        yield from drag(io, (p[0] + d[0] * 6, p[1] + d[1] * 6), p_end, steps=8)
        r["position_after"] = list(st.scene.shapes[0].position)
        r["camera_after"] = list(st.view.camera.position)
        r["gizmo_steps"] = len(st.history.undo_stack) - steps_before
    # an orbit drag on empty sky moves the camera, not the shape
    yield from drag(io, (x + 30, y + 40), (x + 130, y + 40))
    r["camera_after_orbit"] = list(st.view.camera.position)
    r["position_after_orbit"] = list(st.scene.shapes[0].position)
    # E switches the gizmo to rotate, W back to move
    yield from move(io, (x + w / 2, y + h / 2))
    yield from key(io, imgui.Key.e)
    r["gizmo_after_e"] = st.view.gizmo_op
    # rotate: find a ring along the screen diagonal from the shape's centre, drag across it
    s0 = st.scene.shapes[0]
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
        steps_before = len(st.history.undo_stack)
        yield from drag(io, ring, (ring[0] + 50, ring[1] + 50), steps=8)
        s1 = st.scene.shapes[0]
        r["rotation_after"], r["position_after_rotate"] = list(s1.rotation), list(s1.position)
        r["position_before_rotate"] = list(s0.position)
        r["rotate_steps"] = len(st.history.undo_stack) - steps_before
    yield from key(io, imgui.Key.w)
    r["gizmo_after_w"] = st.view.gizmo_op
    # drag the first outliner row onto the third: the first shape goes last
    names = [s.primitive.name for s in st.scene.shapes]
    yield from drag(io, centre(app, "outliner.row0"), centre(app, "outliner.row2"), steps=8)
    r["order_before"], r["order_after"] = names, [s.primitive.name for s in st.scene.shapes]
    # no zenity/kdialog: Ctrl+O asks in-window; type a path, Enter opens it (after the guard)
    app.dialogs.native = False
    st.saved_position = st.history.position()          # nothing unsaved: no guard question
    yield from key(io, imgui.Key.o, ctrl=True)
    yield from frames(2)
    r["prompt_open"] = app.dialogs.prompt is not None
    yield from key(io, imgui.Key.a, ctrl=True)          # select the suggested folder ...
    for ch in str(ROOT / "examples" / "csg_union.csv"):  # ... and type over it
        io.add_input_character(ord(ch))
    yield from frames(2)
    yield from key(io, imgui.Key.enter)
    yield from frames(2)
    r["opened_by_prompt"] = st.path.name if st.path else None
    save(out, r)


def scenario_viewport_pixels(app, out):
    from imgui_bundle import imgui
    from app import camera as cm
    from sdfcore.scene import Scene, Shape
    io, st, r = imgui.get_io(), app.state, {}
    st.replace_scene(Scene(shapes=[Shape.of(2, slots={"a": 0.8}, position=(2.0, 1.0, 0.5),
                                            rgb=(0.9, 0.1, 0.1))], name="red.png"), None)
    st.select(None)
    st.view.show_grid = False
    st.view.show_overlay = False
    yield from settle(app)
    x, y, w, h = app.viewport_rect
    img = app.read_window()
    np.save(Path(out) / "window.npy", img)
    r["viewport_rect"] = [x, y, w, h]
    r["projected"] = list(cm.project(st.view.camera, (2.0, 1.0, 0.5), w, h))
    # lazy redraw: once still, frames stop and the viewport image is not redrawn
    drawn = app.viewport.frames_drawn
    r["wants_frame_when_still"] = app.wants_frame()
    yield from frames(3)
    r["redraws_while_still"] = app.viewport.frames_drawn - drawn
    # orbit: the sphere moves on screen to where the new camera projects it
    yield from drag(io, (x + w * 0.2, y + h * 0.85), (x + w * 0.2 + 120, y + h * 0.85), steps=6)
    yield from settle(app)
    r["full_scale_after_orbit"] = app.viewport.stats.scale
    np.save(Path(out) / "window2.npy", app.read_window())
    r["projected2"] = list(cm.project(st.view.camera, (2.0, 1.0, 0.5), w, h))
    # picking: clicking the sphere selects it
    px, py = r["projected2"]
    yield from click(io, (x + px, y + py))
    r["picked"] = st.selection
    yield from settle(app)
    np.save(Path(out) / "window3.npy", app.read_window())
    save(out, r)


OUTLINER_NAMES = ("oooo", "oooooooooo")       # ring glyphs: one hole each, six more in the second


def scenario_outliner_text(app, out):
    """The outliner with one shape named OUTLINER_NAMES[k], k = 0, 1: the left panel's pixels,
    its row's rectangle, label and text width as ImGui measures it."""
    from imgui_bundle import imgui
    from app.panels import LEFT_WIDTH
    from sdfcore.scene import Scene, Shape
    st, r = app.state, {"rows": [], "labels": [], "widths": [], "heights": []}
    for k, name in enumerate(OUTLINER_NAMES):
        shape = Shape.of(2, slots={"a": 0.8}, rgb=(0.9, 0.1, 0.1)).copy(name=name)
        st.replace_scene(Scene(shapes=[shape], name="text.csv"), None)
        st.select(None)
        yield from frames(2)
        yield from settle(app)
        np.save(Path(out) / f"panel{k}.npy", app.read_window()[:, :LEFT_WIDTH])
        label = f"{0:2d} + {name}"                 # as the outliner writes it
        r["rows"].append(app.rects["outliner.row0"])
        r["labels"].append(label)
        size = imgui.calc_text_size(label)
        r["widths"].append(size.x)
        r["heights"].append(size.y)
    save(out, r)


# --- the tests ------------------------------------------------------------------------------------
def test_add_sphere_drag_radius_undo_save_reload(display, tmp_path):
    r, out = run_scenario("scenario_edit_save_reload", display, tmp_path)
    assert r["shapes_after_add"] == r["shapes_before"] + 1
    assert r["selected_index"] == 2
    assert r["radius_dragged"] > r["radius_default"] + 0.1
    assert r["drag_steps"] == 1                    # a whole slider drag is one undo step
    assert r["radius_after_undo"] == pytest.approx(r["radius_default"])
    assert r["radius_after_redo"] == pytest.approx(r["radius_dragged"])
    assert r["saved_exists"] and not r["dirty_after_save"]
    assert r["reloaded_equal"] and r["reloaded_csv_equal"]
    assert r["title"].startswith("edited.csv")
    assert r["job_status"] == "done" and r["job_files"] == ["job_000.png", "job_001.png"]
    assert r["job_frames_during"] >= 2             # the UI kept drawing while the job ran
    from PIL import Image
    assert Image.open(out / "job_000.png").size == (160, 120)


def test_gizmo_drag_moves_shape_not_camera(display, tmp_path):
    r, _ = run_scenario("scenario_gizmo_drag", display, tmp_path, scene=ROOT / "examples" / "bottle.csv")
    assert r["handle_found"]
    before, after = np.array(r["position_before"]), np.array(r["position_after"])
    assert after[0] - before[0] > 0.3              # moved along +x, the dragged axis
    assert after[1:] == pytest.approx(before[1:], abs=1e-4)
    assert r["camera_after"] == pytest.approx(r["camera_before"])
    assert r["gizmo_steps"] == 1
    assert r["position_after_orbit"] == pytest.approx(r["position_after"])
    assert np.linalg.norm(np.subtract(r["camera_after_orbit"], r["camera_after"])) > 0.5
    assert r["gizmo_after_e"] == "rotate" and r["gizmo_after_w"] == "translate"
    assert r["ring_found"]
    assert max(abs(a) for a in r["rotation_after"]) > 5.0          # degrees: it turned
    assert r["position_after_rotate"] == pytest.approx(r["position_before_rotate"])
    assert r["rotate_steps"] == 1
    before = r["order_before"]
    assert r["order_after"] == [before[1], before[2], before[0]]
    assert r["prompt_open"] and r["opened_by_prompt"] == "csg_union.csv"


def _red(img, rect):
    x, y, w, h = (int(round(v)) for v in rect)
    view = img[y:y + h, x:x + w].astype(int)
    # red-dominant, lit or in shadow (the sky is blue-white, the panels grey)
    red = (view[..., 0] > view[..., 1] + 25) & (view[..., 0] > view[..., 2] + 25)
    return red


def test_viewport_shows_shape_where_camera_projects_it(display, tmp_path):
    r, out = run_scenario("scenario_viewport_pixels", display, tmp_path)
    for name, key in (("window.npy", "projected"), ("window2.npy", "projected2")):
        red = _red(np.load(out / name), r["viewport_rect"])
        px, py = r[key]
        assert red[int(py), int(px)]
        near = np.zeros_like(red)                 # the sphere, not the red x of the axis triad
        near[max(int(py) - 150, 0):int(py) + 150, max(int(px) - 150, 0):int(px) + 150] = True
        ys, xs = np.nonzero(red & near)
        assert len(xs) > 200, "the red sphere is not in the viewport"
        assert red.sum() - len(xs) < 100          # and nothing red elsewhere but the triad's x
        # the silhouette is centred on the projected centre; in y its unlit underside is dark,
        # so only the lit part counts as red there
        assert (xs.min() + xs.max()) / 2 == pytest.approx(px, abs=4)
        assert (ys.min() + ys.max()) / 2 == pytest.approx(py, abs=12)
    assert r["projected"] != pytest.approx(r["projected2"], abs=10)
    assert not r["wants_frame_when_still"] and r["redraws_while_still"] == 0
    assert r["full_scale_after_orbit"] == 1.0
    assert r["picked"] == 0
    # the selected sphere gets an orange outline, which was not there before
    def orange(img):
        x, y, w, h = (int(round(v)) for v in r["viewport_rect"])
        v = img[y:y + h, x:x + w].astype(int)
        return int(((v[..., 0] > 200) & (v[..., 1] > 110) & (v[..., 1] < 190) & (v[..., 2] < 100)).sum())
    assert orange(np.load(out / "window2.npy")) == 0
    assert orange(np.load(out / "window3.npy")) > 100


def _glyphs(panel, row):
    """(ink mask, 8-connected components, components with a hole) in the row's rectangle:
    ink is what differs from the row's background by > 150 (sum over RGB)."""
    from scipy import ndimage
    (x0, y0), (x1, y1) = row
    view = panel[int(y0):int(y1), int(x0):int(x1)].astype(int)
    ink = np.abs(view - np.median(view.reshape(-1, 3), axis=0)).sum(-1) > 150
    lab, n = ndimage.label(ink, structure=np.ones((3, 3)))
    rings = sum(int(ndimage.binary_fill_holes(lab == j).sum() > (lab == j).sum())
                for j in range(1, n + 1))
    return ink, n, rings


def test_imgui_panels_draw_text(display, tmp_path):
    """Text is drawn, not just widget frames: renaming the outliner's shape from 4 to 10 o's
    changes its row only, the row's ink widens by exactly ImGui's measure of the 6 added
    glyphs, and each added glyph is one more ring (a component with a hole; solid glyph
    boxes have none, invisible text has no ink)."""
    r, out = run_scenario("scenario_outliner_text", display, tmp_path)
    panels = [np.load(out / f"panel{k}.npy").astype(int) for k in (0, 1)]
    row = r["rows"][0]
    assert r["rows"][1] == row
    (x0, y0), (x1, y1) = row
    background = np.median(panels[0][60:400].reshape(-1, 3), axis=0)
    assert background.max() < 80                      # a dark panel ...
    changed = np.abs(panels[0] - panels[1]).sum(-1) > 0
    ys, xs = np.nonzero(changed)
    assert len(ys) > 20                               # ... whose row shows the new name ...
    assert x0 <= xs.min() and xs.max() < x1 and y0 <= ys.min() and ys.max() < y1   # ... only there
    found = [_glyphs(p, row) for p in panels]
    spans = []
    for (ink, n, rings), label, width, height in zip(found, r["labels"], r["widths"], r["heights"]):
        cols = np.nonzero(ink.any(0))[0]
        lines = np.nonzero(ink.any(1))[0]
        spans.append(cols.max() - cols.min() + 1)
        # light glyphs, one line of text, no wider than ImGui's measure of the label
        assert 0 < lines.max() - lines.min() + 1 <= height < y1 - y0, label
        assert width - 2 * width / len(label) < spans[-1] <= width, (label, spans[-1], width)
        assert rings >= label.count("o"), (label, n, rings)
    added = len(OUTLINER_NAMES[1]) - len(OUTLINER_NAMES[0])
    assert spans[1] - spans[0] == r["widths"][1] - r["widths"][0]          # 42 px measured
    assert found[1][1] - found[0][1] == added and found[1][2] - found[0][2] == added
