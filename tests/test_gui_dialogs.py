"""Native file dialogs end to end: the editor asks portable_file_dialogs, which runs zenity in the
Xvfb display; xdotool types into that real dialog like a user would.

The other GUI tests inject answers so that no dialog shows; this one proves the native path
(Ctrl+O opens a scene, Ctrl+Shift+S saves it elsewhere, Escape cancels and changes nothing).
scripts/setup.sh installs zenity and xdotool (Debian packages).
"""
import shutil
import subprocess
import time
from pathlib import Path

from sdfcore import csvio
from test_gui_editor import display, frames, key, run_scenario, save  # noqa: F401

ROOT = Path(__file__).resolve().parents[1]
MODULE = Path(__file__).resolve()


def _window(title, timeout=20.0):
    """Waits (in frames, so the editor keeps drawing) for an X window named ``title``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = subprocess.run(["xdotool", "search", "--name", title], capture_output=True,
                               text=True, timeout=10)
        ids = found.stdout.split()
        if ids:
            return ids[0]
        yield
        time.sleep(0.05)
    raise AssertionError(f"no native dialog titled {title!r} appeared")


def _xdotool(*args):
    subprocess.run(["xdotool", *args], check=True, timeout=10)


def _type_into(wid, text, select_all):
    """Focus the dialog, put ``text`` in its location/name field and press Return."""
    _xdotool("windowfocus", wid)       # no --sync: without a window manager it can wait forever
    time.sleep(0.3)
    _xdotool("key", "--window", wid, select_all)
    time.sleep(0.3)
    _xdotool("type", "--delay", "5", text)
    time.sleep(0.2)
    _xdotool("key", "Return")


def _until(cond, app, limit=400):
    for _ in range(limit):
        app.dialogs.poll()
        if cond():
            return True
        yield
        time.sleep(0.02)
    return False


def scenario_native_dialogs(app, out):
    from imgui_bundle import imgui
    io, st, r = imgui.get_io(), app.state, {}
    app.dialogs.native = True
    yield from frames(3)
    target = str(ROOT / "examples" / "bottle.csv")
    r["before"] = len(st.scene.shapes)

    yield from key(io, imgui.Key.o, ctrl=True)
    wid = yield from _window("Open scene")
    _type_into(wid, target, "ctrl+l")
    r["opened"] = yield from _until(lambda: st.path is not None and str(st.path) == target, app)
    r["shapes_opened"] = len(st.scene.shapes)

    saved = str(Path(out) / "saved_natively.csv")
    yield from key(io, imgui.Key.s, ctrl=True, shift=True)
    wid = yield from _window("Save scene as")
    _type_into(wid, saved, "ctrl+a")
    r["saved"] = yield from _until(lambda: Path(saved).exists(), app)
    r["path_after_save"] = str(st.path)

    # cancelling a dialog changes nothing and leaves no pending dialog behind
    yield from key(io, imgui.Key.o, ctrl=True)
    wid = yield from _window("Open scene")
    _xdotool("windowfocus", wid)
    time.sleep(0.3)
    _xdotool("key", "--window", wid, "Escape")
    r["cancel_settled"] = yield from _until(lambda: app.dialogs._pending is None, app)
    r["path_after_cancel"] = str(st.path)
    save(out, r)


def test_native_dialogs_open_save_cancel(display, tmp_path):
    for tool in ("zenity", "xdotool"):
        assert shutil.which(tool), f"{tool} missing: run scripts/setup.sh (Debian package {tool})"
    r, out = run_scenario("scenario_native_dialogs", display, tmp_path, module=MODULE, timeout=120)
    bottle = csvio.read_scene(ROOT / "examples" / "bottle.csv")
    assert r["opened"], r
    assert r["shapes_opened"] == len(bottle.shapes) == 3
    assert r["saved"], r
    saved = out / "saved_natively.csv"
    assert r["path_after_save"] == str(saved)
    assert csvio.read_scene(saved).shapes == bottle.shapes
    assert r["cancel_settled"] and r["path_after_cancel"] == str(saved)
