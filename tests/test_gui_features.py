"""GUI tests of the editor's file safety and integrations, in the real window under Xvfb:
crash recovery, file drop, F12, the close guard, mesh export and dataset as jobs (image to
model: test_gui_predict_flow), and the scripted mode without a display. Helpers and the Xvfb
fixture: test_gui_editor.
"""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from test_gui_editor import (ROOT, centre, click, display, frames, key, run_scenario,  # noqa: F401
                             save)

THIS = Path(__file__).resolve()


def test_scripted_mode_without_display_and_without_torch(tmp_path):
    """`sdfnet edit --screenshot` works headless (EGL) and never imports torch."""
    out = tmp_path / "shot.png"
    code = (f"import sys; sys.path.insert(0, {str(ROOT)!r})\n"
            "from sdfcore.cli import main\n"
            f"rc = main(['edit', {str(ROOT / 'examples' / 'bottle.csv')!r}, '--screenshot', "
            f"{str(out)!r}, '--frames', '2', '--select', '1'])\n"
            "assert rc == 0, rc\n"
            "heavy = [m for m in ('torch', 'skimage', 'trimesh') if m in sys.modules]\n"
            "assert not heavy, heavy\n")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["SDFNET_STATE_DIR"] = str(tmp_path / "state")
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    from PIL import Image
    img = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert img.shape == (800, 1280, 3)
    # the bottle's body fills the lower middle of the viewport: green, not sky
    from app.panels import LEFT_WIDTH, RIGHT_WIDTH
    cx = (LEFT_WIDTH + 1280 - RIGHT_WIDTH) // 2
    body = img[500:560, cx - 40:cx + 40]
    green = (body[..., 1] > body[..., 0] + 10) & (body[..., 1] > body[..., 2] + 5)   # lit or shaded
    assert green.mean() > 0.9
    sky = img[100:140, LEFT_WIDTH + 20:LEFT_WIDTH + 80]
    assert (sky.min(-1) > 200).mean() > 0.9


def test_edit_without_display_explains(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run([sys.executable, "-m", "sdfcore.cli", "edit"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "no display" in proc.stderr and "--screenshot" in proc.stderr


def _wait_job(app, seconds=90):
    import time as _t
    job = app.state.jobs.jobs[-1]
    end = _t.monotonic() + seconds
    while job.active and _t.monotonic() < end:
        yield
    yield from frames(2)                      # the callback runs on the UI thread


def scenario_integrations(app, out):
    import dataclasses
    from imgui_bundle import imgui
    from app.panels import integrations
    io, st, r = imgui.get_io(), app.state, {}
    yield from frames(3)
    r["features"] = [app.features.mesh, app.features.dataset, app.features.predict]
    # mesh export through the job runner
    d = integrations._dialogs(app)["mesh"]
    d.path, d.resolution = str(Path(out) / "bottle.obj"), 48
    integrations.start_export(st, app, d)
    yield from _wait_job(app)
    job = st.jobs.jobs[-1]
    r["mesh"] = [job.status, job.error, Path(d.path).exists(), getattr(job, "summary", "")]
    # the dataset tab: options, live preview, generate
    app.select_tab = "Dataset"
    yield from frames(3)
    panel = app.dataset_panel
    r["previews"] = len(panel.previews)
    r["preview_error"] = panel.error
    panel.options = dataclasses.replace(panel.options, size=4, resolution=(32, 32), seed=7)
    panel.out_dir = str(Path(out) / "ds")
    yield from frames(2)
    yield from click(io, centre(app, "dataset.generate"))
    yield from _wait_job(app)
    job = st.jobs.jobs[-1]
    r["dataset"] = [job.status, job.error, len(list(Path(out, "ds").rglob("*.png")))]
    # image to model: tests/test_gui_predict_flow.py
    np.save(Path(out) / "window.npy", app.read_window())
    save(out, r)


def test_integrations_run_as_jobs(display, tmp_path):
    r, out = run_scenario("scenario_integrations", display, tmp_path,
                          scene=ROOT / "examples" / "bottle.csv", timeout=240, module=THIS)
    assert r["features"] == [True, True, True]
    assert r["mesh"][0] == "done" and r["mesh"][2], r["mesh"]
    assert r["previews"] == 8 and not r["preview_error"]
    assert r["dataset"][0] == "done" and r["dataset"][2] >= 4, r["dataset"]


def scenario_crash_after_autosave(app, out):
    """Edit, let the autosave write the recovery file, then die without any clean-up."""
    st = app.state
    yield from frames(2)
    st.edit_shape(0, position=(3.0, 0.5, -1.0))
    st.AUTOSAVE_SECONDS = 0.0
    yield from frames(2)
    save(out, {"recovery_written": (Path(out) / "state" / "recovery.csv").exists()})
    os._exit(0)                                   # like a kill: no shutdown, no save


def scenario_restore_drop_f12_quit_guard(app, out):
    from imgui_bundle import imgui
    io, st, r = imgui.get_io(), app.state, {}
    st.check_recovery()                           # what a normal start does
    yield from frames(3)
    r["offer"] = st.recovery_offer is not None
    yield from click(io, centre(app, "modal.restore"))
    r["restored_position"] = list(st.scene.shapes[0].position)
    r["dirty_after_restore"] = st.dirty
    # F12 saves a screenshot of the window beside the scene file the recovery belongs to
    yield from key(io, imgui.Key.f12)
    yield from frames(2)
    r["screenshots"] = [str(p) for p in st.path.parent.glob("sdfnet_*.png")]
    r["in_working_folder"] = [p.name for p in Path(out).glob("sdfnet_*.png")]
    # dropping a CSV on the window opens it (after the unsaved-changes question)
    app.drop_files([str(ROOT / "examples" / "csg_union.csv")])
    yield from frames(3)
    r["guard_before_drop"] = st.confirm_quit
    yield from click(io, centre(app, "modal.dont_save"))
    r["after_drop"] = [st.path.name if st.path else None, len(st.scene.shapes)]
    # closing the window with unsaved changes asks first
    st.edit_shape(0, position=(0.0, 1.0, 0.0))
    app.window.wnd.close()
    yield from frames(3)
    r["still_open"] = not app.window.wnd.is_closing and not st.quit_requested
    r["guard_on_close"] = st.confirm_quit
    save(out, r)
    yield from click(io, centre(app, "modal.dont_save"))
    yield from frames(50)                         # the loop ends by itself once quitting
    save(out, dict(r, loop_did_not_end=True))


def test_crash_recovery_drop_screenshot_and_quit_guard(display, tmp_path):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    shutil.copy(ROOT / "examples" / "bottle.csv", scenes / "bottle.csv")
    r, out = run_scenario("scenario_crash_after_autosave", display, tmp_path,
                          scene=scenes / "bottle.csv", module=THIS)
    assert r["recovery_written"]
    # the next start, same state folder
    state = out / "state"
    shutil.copytree(state, tmp_path / "state_copy")
    r, out2 = run_scenario("scenario_restore_drop_f12_quit_guard", display, tmp_path,
                           scene=None, state_from=tmp_path / "state_copy", module=THIS)
    assert r["offer"] and r["restored_position"] == [3.0, 0.5, -1.0] and r["dirty_after_restore"]
    assert len(r["screenshots"]) == 1 and Path(r["screenshots"][0]).parent == scenes
    assert r["in_working_folder"] == []
    assert r["guard_before_drop"] and r["after_drop"] == ["csg_union.csv", 2]
    assert r["still_open"] and r["guard_on_close"]
    assert "loop_did_not_end" not in r
    assert not (out2 / "state" / "recovery.csv").exists()   # a deliberate quit leaves none
