"""GUI tests of the editor's feedback and small conveniences (issue 13 item 21), in the real
window under Xvfb: the frame-time plot's axis follows the recent frames, a long error modal
stays inside the window, keyboard chords delivered in one batch of window events (as glfw
hands them over after the loop slept, or right after a job) are not lost, Ctrl+A works in the
export dialog's path field, and export, render and F12 default beside the scene file with the
full path shown. Helpers and the Xvfb fixture: test_gui_editor.
"""
import shutil
from pathlib import Path

import numpy as np

from test_gui_editor import (ROOT, centre, click, display, frames, run_scenario,  # noqa: F401
                             save, settle)

THIS = Path(__file__).resolve()


def press(app, chord, text=""):
    """`chord` ("ctrl+z") through the window's own key callback, all in one batch after the
    modifier's own frame, as glfw delivers a chord typed while the loop slept."""
    import glfw
    w = app.window
    act = w.wnd.keys
    mods = [getattr(glfw, f"KEY_LEFT_{ {'ctrl': 'CONTROL'}.get(m, m.upper())}")
            for m in chord.split("+")[:-1]]
    last = chord.split("+")[-1]
    k = getattr(glfw, f"KEY_{last.upper()}")
    for m in mods:
        w.on_key_event(m, act.ACTION_PRESS, None)
    yield                                            # the frame that sees Ctrl alone
    w.on_key_event(k, act.ACTION_PRESS, None)
    for m in mods:
        w.on_key_event(m, act.ACTION_RELEASE, None)
    w.on_key_event(k, act.ACTION_RELEASE, None)
    for ch in text:
        w.on_unicode_char_entered(ch)
    yield from frames(4)


def scenario_feedback(app, out):
    import time
    from imgui_bundle import imgui
    from app.panels import integrations
    io, st, r = imgui.get_io(), app.state, {}
    st.view.show_grid = False
    yield from settle(app)
    # the frame-time plot: old spikes of 900 ms, then the recent frames at 5 ms
    app.frame_times.clear()
    app.viewport_times.clear()
    app.frame_times.extend([0.9] * 180 + [0.005] * 60)
    app.viewport_times.extend([0.9] * 180 + [0.005] * 60)
    yield from frames(2)
    r["plot_axis"] = list(app.frametime_axis)
    # defaults beside the scene file, in full
    d = integrations._dialogs(app)
    r["mesh_default"], r["render_default"] = d["mesh"].path, d["render"].path
    # F12 through the window's key callback
    w = app.window
    import glfw
    w.on_key_event(glfw.KEY_F12, w.wnd.keys.ACTION_PRESS, None)
    w.on_key_event(glfw.KEY_F12, w.wnd.keys.ACTION_RELEASE, None)
    yield from frames(4)
    r["status_f12"] = st.status
    r["screenshots"] = sorted(str(p) for p in st.path.parent.glob("sdfnet_*.png"))
    # chords in one batch: Ctrl+Z undoes, Ctrl+S saves
    r["pos0"] = list(st.scene.shapes[0].position)
    st.edit_shape(0, position=(0.5, 0.25, 0.0))
    yield from frames(2)
    yield from press(app, "ctrl+z")
    r["after_undo"] = list(st.scene.shapes[0].position)
    st.edit_shape(0, position=(0.75, 0.25, 0.0))
    yield from press(app, "ctrl+s")
    r["dirty_after_ctrl_s"] = st.dirty
    # ... and right after a job finishes
    rd = d["render"]
    rd.width, rd.height, rd.views, rd.path = 64, 48, 1, "job.png"      # relative: beside the scene
    integrations.start_render(st, app, rd)
    job = st.jobs.jobs[-1]
    end = time.monotonic() + 60
    while job.active and time.monotonic() < end:
        yield
    yield from frames(2)
    r["job"] = [job.status, job.result]
    r["status_job"] = st.status
    st.edit_shape(0, position=(1.0, 0.25, 0.0))
    yield from frames(1)
    yield from press(app, "ctrl+z")
    r["after_job_undo"] = list(st.scene.shapes[0].position)
    # Ctrl+A in the export dialog's path field selects all: typing replaces the whole path
    d["mesh"].open = True
    yield from frames(3)
    yield from click(io, centre(app, "export.path"))
    yield from press(app, "ctrl+a", text="mine.obj")
    r["export_path_typed"] = d["mesh"].path
    d["mesh"].open = False
    yield from frames(2)
    # a long error stays inside the window
    words = " ".join(f"word{k}" for k in range(400))
    st.error = "Could not save /" + "x" * 300 + "/scene.csv:\n" + words
    yield from frames(4)
    r["modal"] = app.rects.get("modal.error")
    r["size"] = list(app.size)
    np.save(Path(out) / "modal.npy", app.read_window())
    save(out, r)


def test_feedback_plot_modal_chords_paths(display, tmp_path):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    scene = scenes / "bottle.csv"
    shutil.copy(ROOT / "examples" / "bottle.csv", scene)
    r, out = run_scenario("scenario_feedback", display, tmp_path, scene=scene, timeout=200,
                          module=THIS)
    # the axis is fitted to the recent 5 ms frames (plus the real frames just drawn), not
    # to the 900 ms spikes further back
    lo, hi = r["plot_axis"]
    assert lo == 0.0 and 5.0 < hi < 200.0, r["plot_axis"]
    assert r["mesh_default"] == str(scenes / "bottle.obj")
    assert r["render_default"] == str(scenes / "bottle_render.png")
    assert len(r["screenshots"]) == 1 and r["status_f12"] == f"screenshot saved to {r['screenshots'][0]}"
    assert r["after_undo"] == r["pos0"] != [0.5, 0.25, 0.0]
    assert not r["dirty_after_ctrl_s"]
    assert r["job"] == ["done", [str(scenes / "job.png")]]
    assert r["status_job"] == f"rendered {scenes / 'job.png'}"
    assert r["after_job_undo"] == [0.75, 0.25, 0.0]
    assert r["export_path_typed"] == "mine.obj"
    (x0, y0), (x1, y1) = r["modal"]
    w, h = r["size"]
    assert 0 <= x0 and x1 <= w and 0 <= y0 and y1 <= h, r["modal"]
    assert x1 - x0 > 300                                 # wrapped, not squeezed to nothing
