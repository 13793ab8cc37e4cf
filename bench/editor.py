"""The real editor's frame (issue 14): scripted drags in the editor window under Xvfb.

    .venv/bin/python bench/editor.py [--rounds 3] [--drag-frames 30] [--seeds 1 2] [--json OUT]
                                     [--scenes examples/showcase.csv ...] [--no-renderer-rows]

For each scene (every ``examples/*.csv``; for a file of several images the one with the
largest blend; a 4-shape hard-union lattice and 64-shape scenes of mixed operations and blends
generated from a seed) this starts ``sdfnet edit``'s own loop (``app.window.run_editor``, a glfw
window of 1280x800 on Xvfb; the bench starts its own Xvfb when DISPLAY is unset) and, in rounds,
drags the camera (left-drag orbit on the viewport), waits for the still full-resolution image,
drags the gizmo's move handle of the shape nearest the view's centre, and waits again. The
pointer is moved and pressed with XTest, the X extension xdotool uses, so each event travels the
user's path: X server -> glfw -> moderngl-window -> EditorWindow -> ImGui IO -> panels.

Numbers are the editor's own: ``app.frame_times`` (one ``EditorApp.frame``: UI and viewport
together), the viewport's ``FrameStats`` (render seconds, the scale and size drawn, bands) and
``Renderer.last_pipeline``; the frame interval (1 / fps) is the wall time between the script's
steps, i.e. a whole loop iteration including the buffer swap and event polling. Medians over the
frames of a drag (its first ``--warm`` frames skipped while the adaptive scale settles) and over
the rounds' still images. The renderer-only rows draw the same scenes through ``Viewport`` on
an EGL context at the editor's viewport size, as bench/viewport.py does, but as medians.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.editor_scenes import NoDisplay, machine, scene_files, xvfb  # noqa: E402


# --- inside the editor process -------------------------------------------------------------------
class XPointer:
    """Fake pointer events through XTest (ctypes: no python-xlib here), in screen pixels offset
    by the window's position. XSync after each so the event is queued before glfw polls."""

    def __init__(self, origin):
        import ctypes as C
        self.C = C
        self.x11, self.xtst = C.CDLL("libX11.so.6"), C.CDLL("libXtst.so.6")
        self.x11.XOpenDisplay.restype = C.c_void_p
        self.x11.XOpenDisplay.argtypes = [C.c_char_p]
        self.x11.XSync.argtypes = [C.c_void_p, C.c_int]
        self.x11.XCloseDisplay.argtypes = [C.c_void_p]
        self.xtst.XTestFakeMotionEvent.argtypes = [C.c_void_p, C.c_int, C.c_int, C.c_int, C.c_ulong]
        self.xtst.XTestFakeButtonEvent.argtypes = [C.c_void_p, C.c_uint, C.c_int, C.c_ulong]
        self.dpy = self.x11.XOpenDisplay(None)
        if not self.dpy:
            raise RuntimeError("XTest: cannot open the X display")
        self.origin = origin

    def move(self, x, y) -> None:
        self.xtst.XTestFakeMotionEvent(self.dpy, -1, int(round(self.origin[0] + x)),
                                       int(round(self.origin[1] + y)), 0)
        self.x11.XSync(self.dpy, 0)

    def button(self, down: bool) -> None:
        self.xtst.XTestFakeButtonEvent(self.dpy, 1, int(down), 0)
        self.x11.XSync(self.dpy, 0)

    def close(self) -> None:
        self.x11.XCloseDisplay(self.dpy)


class Recorder:
    """One record per editor frame, taken in the script step that follows it."""

    def __init__(self, app):
        self.app, self.frames = app, []
        self.t = time.perf_counter()
        self.drawn = app.viewport.frames_drawn

    def step(self, phase: str) -> dict:
        now, app, vp = time.perf_counter(), self.app, self.app.viewport
        st = vp.stats
        drew = vp.frames_drawn != self.drawn
        self.drawn = vp.frames_drawn
        rec = {"phase": phase, "interval": now - self.t, "frame": app.frame_times[-1] if app.frame_times else 0.0,
               "drew": drew, "render": st.seconds if drew else 0.0, "scale": st.scale,
               "size": [st.width, st.height], "bands": st.bands, "refining": vp.refining,
               "pipeline": getattr(app.renderer, "last_pipeline", None)}
        self.frames.append(rec)
        self.t = now
        return rec


def _frames(rec: Recorder, phase: str, n: int = 1):
    for _ in range(n):
        yield
        rec.step(phase)


def _settle(app, rec: Recorder, phase: str, limit_s: float = 60.0):
    """Frames until the editor would stop drawing: the full-resolution image is shown."""
    end = time.monotonic() + limit_s
    while time.monotonic() < end:
        yield
        rec.step(phase)
        if not app.wants_frame() and app.viewport.scale == 1.0 and not app.viewport.refining:
            return


def _drag(app, rec, pointer, start, step, frames, phase):
    """Press at `start`, move by `step` each frame for `frames` frames, release."""
    pointer.move(*start)
    yield from _frames(rec, "press", 2)
    pointer.button(True)
    yield from _frames(rec, "press", 2)
    engaged = app.nav.mode == "orbit" if phase == "orbit" else app.nav.gizmo_using
    x, y = start
    for _ in range(frames):
        x, y = x + step[0], y + step[1]
        pointer.move(x, y)
        yield from _frames(rec, phase)
        engaged = engaged or (app.nav.gizmo_using if phase == "gizmo" else app.nav.mode == "orbit")
    pointer.button(False)
    yield from _frames(rec, "release", 2)
    return engaged


def _gizmo_handle(app, rec, pointer):
    """Select the visible shape nearest the view's centre and find a move handle on screen:
    scan outwards along each axis's projection until ImGuizmo says the pointer is over it."""
    import numpy as np
    from app import camera as cm
    st = app.state
    x, y, w, h = app.viewport_rect
    cam = st.view.camera
    best = None
    for i, s in enumerate(st.scene.shapes):
        c = cm.project(cam, s.position, w, h) if s.visible else None
        if c is not None and 0.1 * w < c[0] < 0.9 * w and 0.1 * h < c[1] < 0.9 * h:
            d = (c[0] - w / 2) ** 2 + (c[1] - h / 2) ** 2
            best = min(best or (d, i, c), (d, i, c))
    if best is None:
        return None
    _d, i, c = best
    st.select(i)
    yield from _frames(rec, "select", 3)
    pos = st.scene.shapes[i].position
    for axis in np.eye(3):
        e = cm.project(st.view.camera, np.add(pos, axis), w, h)
        if e is None:
            continue
        d = np.subtract(e, c)
        if np.linalg.norm(d) < 25:                  # the axis points at the camera: too short
            continue
        d /= np.linalg.norm(d)
        for dist in range(16, 200, 4):
            p = (x + c[0] + d[0] * dist, y + c[1] + d[1] * dist)
            pointer.move(*p)
            yield from _frames(rec, "seek", 2)
            if app.nav.gizmo_over:
                return i, (p[0] + d[0] * 4, p[1] + d[1] * 4), (float(d[0]), float(d[1]))
    return None


def scenario(app, out: str, rounds: int, drag_frames: int):
    """The bench's script, run one step per editor frame by run_editor; writes results.json."""
    import glfw
    rec = Recorder(app)
    yield from _frames(rec, "start", 3)
    yield from _settle(app, rec, "first")            # the first full-resolution image (compiles)
    pointer = XPointer(glfw.get_window_pos(app.window.wnd._window))
    x, y, w, h = app.viewport_rect
    result = {"window": list(app.window.wnd.size), "viewport": [w, h], "engaged": {"orbit": [], "gizmo": []},
              "gl": {k: app.ctx.info.get(k) for k in ("GL_RENDERER", "GL_VERSION", "GL_VENDOR")},
              "shapes": len(app.state.scene.shapes), "load": [os.getloadavg()[0]]}
    try:
        for r in range(rounds):
            sign = 1 if r % 2 == 0 else -1           # back and forth: every round sees a like view
            start = (x + w * (0.25 if sign > 0 else 0.75), y + h * 0.12)
            ok = yield from _drag(app, rec, pointer, start, (6 * sign, 0), drag_frames, "orbit")
            result["engaged"]["orbit"].append(bool(ok))
            yield from _settle(app, rec, "still orbit")
            found = yield from _gizmo_handle(app, rec, pointer)
            ok = False
            if found:
                _i, p, d = found
                ok = yield from _drag(app, rec, pointer, p, (3 * d[0] * sign, 3 * d[1] * sign),
                                      drag_frames, "gizmo")
            result["engaged"]["gizmo"].append(bool(ok))
            yield from _settle(app, rec, "still gizmo")
            app.state.select(None)
    finally:
        pointer.close()
    result["frames"] = rec.frames
    result["load"].append(os.getloadavg()[0])
    Path(out, "results.json").write_text(json.dumps(result))


# --- the bench process ---------------------------------------------------------------------------
def run_editor_scene(path, display: str, rounds: int = 3, drag_frames: int = 30, image=None,
                     timeout: float = 900) -> dict:
    """One scene in a fresh editor process (its GL context meets no other); the raw records."""
    with tempfile.TemporaryDirectory(prefix="sdfnet_bench_") as out:
        code = ("import sys\n"
                f"sys.path.insert(0, {str(ROOT)!r})\n"
                "from app.window import run_editor\n"
                "from bench.editor import scenario\n"
                f"sys.exit(run_editor({str(path)!r}, image={image!r}, headless=False, "
                f"state_dir={out!r} + '/state', script=lambda app: scenario(app, {out!r}, "
                f"{rounds}, {drag_frames})))\n")
        env = dict(os.environ, DISPLAY=display, SDFNET_STATE_DIR=out + "/state")
        proc = subprocess.run([sys.executable, "-c", code], cwd=out, env=env, capture_output=True,
                              text=True, timeout=timeout)
        results = Path(out, "results.json")
        if proc.returncode != 0 or not results.exists():
            raise RuntimeError(f"editor run of {path} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
        return json.loads(results.read_text())


def summarise(raw: dict, warm: int = 5) -> dict:
    """Medians per drag kind and still: fps, scale and size drawn, UI / render / frame ms."""
    med = statistics.median
    out = {"viewport": raw["viewport"], "gl": raw["gl"], "shapes": raw["shapes"], "load": raw["load"]}
    frames = raw["frames"]
    for kind in ("orbit", "gizmo"):
        # frames of each drag after its first `warm`: runs of the phase, counted per run
        runs, run = [], []
        for f in frames + [{"phase": None}]:
            if f["phase"] == kind:
                run.append(f)
            elif run:
                runs.append(run[warm:] if len(run) > warm else run)
                run = []
        drag = [f for run in runs for f in run]
        drawn = [f for f in drag if f["drew"]]
        stills = [f for f in frames if f["phase"] == f"still {kind}" and f["drew"] and f["scale"] == 1.0
                  and not f["refining"]]
        refine = [f["frame"] for f in frames if f["phase"] == f"still {kind}"]
        row = {"frames": len(drag), "drawn": len(drawn), "engaged": all(raw["engaged"][kind]) and bool(drag)}
        if drag:
            row["fps"] = 1.0 / med([f["interval"] for f in drag])
            row["frame_ms"] = 1000 * med([f["frame"] for f in drag])
            row["ui_ms"] = 1000 * med([f["frame"] - f["render"] for f in drag])
            # the rest of a loop iteration: the buffer swap (llvmpipe copies the window to the
            # X server), glfw's event poll and this script's step
            row["loop_ms"] = 1000 * med([f["interval"] - f["frame"] for f in drag])
        if drawn:
            row["render_ms"] = 1000 * med([f["render"] for f in drawn])
            row["scale"] = med([f["scale"] for f in drawn])
            sizes = sorted(tuple(f["size"]) for f in drawn)
            row["size"] = list(sizes[len(sizes) // 2])
            row["pipeline"] = drawn[-1]["pipeline"]
        if stills:
            row["still_ms"] = 1000 * med([f["render"] for f in stills])
            row["still_bands"] = max(f["bands"] for f in stills)
            row["stills"] = len(stills)
            row["still_pipeline"] = stills[-1]["pipeline"]
            row["refine_frame_ms"] = 1000 * max(refine)      # the longest UI frame while it settled
        out[kind] = row
    return out


def renderer_rows(scene, size, frames: int = 12, stills: int = 4, ctx=None) -> dict:
    """Renderer-only, as bench/viewport.py: the editor's Viewport on EGL, no UI, medians."""
    from app import camera as cm
    from app.viewport import Viewport
    from sdfcore.render import Renderer, gl_context
    ctx = ctx or gl_context()
    vp = Viewport(ctx, Renderer(ctx))
    w, h = size
    med = statistics.median
    vp.update(scene, scene.camera, 1, 64, 36)               # compile
    vp.progressive = False
    vp.update(scene, scene.camera, 2, w, h)                  # teaches the cost per pixel
    out, cam, rev = {}, scene.camera, 10
    for mode in ("drag camera", "drag shape", "still"):
        times, scales = [], []
        for f in range(frames if mode != "still" else stills):
            if mode == "drag shape":
                s = scene.shapes[0]
                scene.shapes[0] = s.copy(position=(s.position[0] + 0.02, *s.position[1:]))
                rev += 1
            else:
                cam = cm.orbit(cam, 2.0 if mode == "drag camera" else 0.5, 0.3 if mode == "drag camera" else 0)
            t0 = time.perf_counter()
            vp.update(scene, cam, rev, w, h, interacting=mode != "still", adaptive=True)
            times.append(time.perf_counter() - t0)
            scales.append(vp.stats.scale)
        skip = 3 if mode != "still" else 0                     # the adaptive scale settles
        out[mode] = {"ms": 1000 * med(times[skip:]), "scale": med(scales[skip:]),
                     "pipeline": getattr(vp.renderer, "last_pipeline", None)}
    vp.release()
    return out


def _pct(v):
    return f"{v:.0%}" if v is not None else "-"


def _ms(v):
    return f"{v:.1f}" if v is not None else "-"


def format_table(results: list[tuple[str, dict]], renderer: dict | None = None) -> str:
    """The editor rows (two per scene: orbit, gizmo) and the renderer-only rows."""
    lines = [f"{'scene':28s} {'pipeline':9s} {'drag':6s} {'fps':>6s} {'scale drawn':>24s} "
             f"{'UI ms':>6s} {'render ms':>9s} {'frame ms':>8s} {'loop ms':>7s} {'still ms':>9s} {'bands':>5s}"]
    for name, s in results:
        vw, vh = s["viewport"]
        for kind in ("orbit", "gizmo"):
            r = s[kind]
            pipe = {"single": "single", "deferred": "deferred"}.get(r.get("pipeline") or r.get("still_pipeline"), "?")
            drawn = (f"{r['size'][0]}x{r['size'][1]} of {vw:.0f}x{vh:.0f} = {_pct(r['scale'])}"
                     if "size" in r else "-")
            fps = f"{r['fps']:.1f}" if "fps" in r else "-"
            mark = "" if r["engaged"] else " (drag did not engage)"
            lines.append(f"{name:28s} {pipe:9s} {kind:6s} {fps:>6s} {drawn:>24s} {_ms(r.get('ui_ms')):>6s} "
                         f"{_ms(r.get('render_ms')):>9s} {_ms(r.get('frame_ms')):>8s} {_ms(r.get('loop_ms')):>7s} "
                         f"{_ms(r.get('still_ms')):>9s} {r.get('still_bands', '-'):>5}{mark}")
    if renderer:
        lines += ["", "renderer only (Viewport on EGL at the editor's viewport size, no UI; medians):",
                  f"{'scene':28s} {'pipeline':9s} {'drag camera ms':>15s} {'scale':>6s} "
                  f"{'drag shape ms':>14s} {'scale':>6s} {'still ms':>9s}"]
        for name, r in renderer.items():
            dc, ds, still = r["drag camera"], r["drag shape"], r["still"]
            lines.append(f"{name:28s} {still['pipeline'] or '?':9s} {dc['ms']:15.1f} {_pct(dc['scale']):>6s} "
                         f"{ds['ms']:14.1f} {_pct(ds['scale']):>6s} {still['ms']:9.1f}")
    return "\n".join(lines)


# issue 14's goals: (row name prefix, fps, linear scale while dragging, still ms or None)
GOALS = (("showcase.csv", 30, 0.6, 40.0), ("blend.csv", 30, 0.6, 40.0), ("bottle.csv", 30, 1.0, 20.0),
         ("4 unions", 30, 1.0, 20.0), ("64 mixed", 20, 0.5, None))


def goals(results: list[tuple[str, dict]]) -> list[str]:
    """Each goal row against the measured medians, for both drags; the 64-shape still against 3x
    the showcase's measured still (the issue's "<= 3x the 4-shape CSG figure")."""
    by_name = dict(results)
    showcase = by_name.get("showcase.csv", {}).get("orbit", {}).get("still_ms")
    lines = []
    for prefix, fps, scale, still in GOALS:
        for name, s in results:
            if not name.startswith(prefix):
                continue
            limit = still if still is not None else (3 * showcase if showcase else None)
            for kind in ("orbit", "gizmo"):
                r = s[kind]
                drag_ok = r.get("fps", 0) >= fps and r.get("scale", 0) >= scale - 1e-9
                still_ok = limit is not None and r.get("still_ms", float("inf")) <= limit
                lines.append(f"{name:28s} {kind:6s} dragging {r.get('fps', 0):5.1f} fps at {_pct(r.get('scale'))} "
                             f"(goal >= {fps} at >= {scale:.0%}): {'met' if drag_ok else 'NOT met'}; still "
                             f"{_ms(r.get('still_ms'))} ms (goal <= {_ms(limit)}): {'met' if still_ok else 'NOT met'}")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=3, help="orbit + gizmo drag rounds per scene (default 3)")
    ap.add_argument("--drag-frames", type=int, default=30, help="frames per drag (default 30)")
    ap.add_argument("--warm", type=int, default=5, help="first frames of each drag not counted (default 5)")
    ap.add_argument("--seeds", type=int, nargs="*", default=[1, 2], help="64-shape scenes' seeds")
    ap.add_argument("--scenes", nargs="*", help="only these CSV files (default: every example)")
    ap.add_argument("--no-renderer-rows", action="store_true")
    ap.add_argument("--json", help="write the raw per-frame records and summaries here")
    args = ap.parse_args(argv)
    try:
        return _run(args)
    except NoDisplay as e:
        raise SystemExit(f"bench/editor.py {e}") from None


def _run(args) -> int:
    with tempfile.TemporaryDirectory(prefix="sdfnet_scenes_") as tmp, xvfb() as display:
        plan = scene_files(Path(tmp), args.scenes, args.seeds)
        load_before = os.getloadavg()
        results, raws = [], {}
        for name, path, image in plan:
            t0 = time.perf_counter()
            raw = raws[name] = run_editor_scene(path, display, args.rounds, args.drag_frames, image)
            results.append((name, summarise(raw, args.warm)))
            print(f"  {name}: {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
        renderer = None
        if not args.no_renderer_rows:
            from sdfcore import csvio
            renderer = {name: renderer_rows(csvio.read_scene(path, image), results[0][1]["viewport"])
                        for name, path, image in plan}
        load_after = os.getloadavg()
    print(machine(results[0][1]["gl"]))
    print(f"load average (1 min) {load_before[0]:.2f} before, {load_after[0]:.2f} after; "
          f"{args.rounds} rounds of {args.drag_frames}-frame drags per scene, first {args.warm} of each "
          f"not counted; medians; {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}\n")
    print(format_table(results, renderer))
    print("\ngoals (issue 14):\n" + "\n".join(goals(results)))
    print("\nfps: 1 / median wall time of a loop iteration while dragging; scale drawn: the viewport image's "
          "size (linear scale) while dragging; UI ms: EditorApp.frame minus the viewport's render; "
          "render ms: the viewport's draw (FrameStats.seconds); frame ms: EditorApp.frame; loop ms: the rest "
          "of the iteration (buffer swap, event poll); still ms: the "
          "full-resolution image after the drag (bands > 1: drawn progressively, the bands' sum)")
    if args.json:
        Path(args.json).write_text(json.dumps({"results": dict(results), "renderer": renderer,
                                               "raw": raws, "host": platform.node()}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
