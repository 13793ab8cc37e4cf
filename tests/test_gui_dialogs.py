"""Native file dialogs end to end: the editor asks portable_file_dialogs, which runs zenity in the
Xvfb display; xdotool types into that real dialog like a user would.

The other GUI tests inject answers so that no dialog shows; this one proves the native path
(Ctrl+O opens a scene, Ctrl+Shift+S saves it elsewhere, Escape cancels and changes nothing).
scripts/setup.sh installs zenity and xdotool (Debian packages).
"""
import os
import shutil
import subprocess
import time
from pathlib import Path

from sdfcore import csvio
from test_gui_editor import ROOT, display, frames, key, run_scenario, save  # noqa: F401

MODULE = Path(__file__).resolve()


def _visible_window(title):
    found = subprocess.run(["xdotool", "search", "--onlyvisible", "--name", title],
                           capture_output=True, text=True, timeout=10)
    ids = found.stdout.split()
    return ids[0] if ids else None


def _xdotool(*args):
    subprocess.run(["xdotool", *args], check=True, timeout=10)


def _send(wid, keys):
    """Focus the dialog and press/type ``keys`` (("key", ...) or ("type", text) steps)."""
    _xdotool("windowfocus", wid)       # no --sync: without a window manager it can wait forever
    time.sleep(0.3)
    for kind, arg in keys:
        if kind == "key":
            _xdotool("key", "--window", wid, arg)
        else:
            _xdotool("type", "--delay", "5", arg)
        time.sleep(0.25)


def _answer(app, title, keys, done, r, step, limit_s=45.0, retry_s=5.0):
    """Answers the native dialog ``title`` like a user, until ``done()``; a GTK dialog that was
    mapped but not yet ready drops keys, so the keys are sent again every ``retry_s``.
    Frames keep coming meanwhile (the editor polls the dialog each frame)."""
    start = time.monotonic()
    sent_at = None
    while time.monotonic() - start < limit_s:
        app.dialogs.poll()
        if done():
            r[step] = round(time.monotonic() - start, 2)
            return True
        if sent_at is None or time.monotonic() - sent_at > retry_s:
            wid = _visible_window(title)
            if wid:
                sent_at = time.monotonic()
                r[step + "_tries"] = r.get(step + "_tries", 0) + 1
                try:
                    _send(wid, keys)
                except subprocess.CalledProcessError as e:
                    # a window still being mapped or unmapped answers BadWindow/BadMatch
                    r.setdefault(step + "_x_errors", []).append(str(e)[-200:])
        yield
        time.sleep(0.02)
    r[step] = None
    return False


def scenario_native_dialogs(app, out):
    from imgui_bundle import imgui
    io, st, r = imgui.get_io(), app.state, {}
    # GTK would first look for an accessibility bus over D-Bus, which Xvfb sessions lack
    os.environ["NO_AT_BRIDGE"] = "1"
    app.dialogs.native = True
    yield from frames(3)
    target = str(ROOT / "examples" / "bottle.csv")
    try:
        yield from key(io, imgui.Key.o, ctrl=True)
        r["opened"] = yield from _answer(
            app, "Open scene", [("key", "ctrl+l"), ("key", "ctrl+a"), ("type", target),
                                ("key", "Return")],
            lambda: st.path is not None and str(st.path) == target, r, "open_s")
        r["shapes_opened"] = len(st.scene.shapes)
        save(out, r)

        saved = str(Path(out) / "saved_natively.csv")
        yield from key(io, imgui.Key.s, ctrl=True, shift=True)
        r["saved"] = yield from _answer(
            app, "Save scene as", [("key", "ctrl+a"), ("type", saved), ("key", "Return")],
            lambda: Path(saved).exists(), r, "save_s")
        r["path_after_save"] = str(st.path)
        save(out, r)

        # cancelling a dialog changes nothing and leaves no pending dialog behind
        yield from key(io, imgui.Key.o, ctrl=True)
        r["cancel_settled"] = yield from _answer(
            app, "Open scene", [("key", "Escape")], lambda: app.dialogs._pending is None,
            r, "cancel_s")
        r["path_after_cancel"] = str(st.path)
    finally:
        save(out, r)


def test_native_dialogs_open_save_cancel(display, tmp_path):
    for tool in ("zenity", "xdotool"):
        assert shutil.which(tool), f"{tool} missing: run scripts/setup.sh (Debian package {tool})"
    r, out = run_scenario("scenario_native_dialogs", display, tmp_path, module=MODULE, timeout=200)
    bottle = csvio.read_scene(ROOT / "examples" / "bottle.csv")
    assert r["opened"], r
    assert r["shapes_opened"] == len(bottle.shapes) == 3
    assert r["saved"], r
    saved = out / "saved_natively.csv"
    assert r["path_after_save"] == str(saved)
    assert csvio.read_scene(saved).shapes == bottle.shapes
    assert r["cancel_settled"] and r["path_after_cancel"] == str(saved)
