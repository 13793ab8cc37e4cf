"""The editor's window: a moderngl-window ``WindowConfig`` that only forwards events to ImGui.

The loop draws only when something asks for a frame (input, a running job, a camera or shape
in motion, the full-resolution frame after a drag); otherwise it sleeps in
``glfw.wait_events_timeout``, so an idle editor uses no CPU. The scripted mode (``frames``
and ``screenshot``) and tests (``script``: a generator run one step per frame) use the same
loop; with no display the scripted mode falls back to moderngl-window's headless (EGL) window.
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Callable, Iterator, Optional

import moderngl_window as mglw
from imgui_bundle import imgui

from .editor import EditorApp
from .state import EditorState


def _glfw_key_map():
    import glfw
    K = imgui.Key
    m = {glfw.KEY_TAB: K.tab, glfw.KEY_LEFT: K.left_arrow, glfw.KEY_RIGHT: K.right_arrow,
         glfw.KEY_UP: K.up_arrow, glfw.KEY_DOWN: K.down_arrow, glfw.KEY_PAGE_UP: K.page_up,
         glfw.KEY_PAGE_DOWN: K.page_down, glfw.KEY_HOME: K.home, glfw.KEY_END: K.end,
         glfw.KEY_INSERT: K.insert, glfw.KEY_DELETE: K.delete, glfw.KEY_BACKSPACE: K.backspace,
         glfw.KEY_SPACE: K.space, glfw.KEY_ENTER: K.enter, glfw.KEY_ESCAPE: K.escape,
         glfw.KEY_KP_ENTER: K.keypad_enter, glfw.KEY_LEFT_CONTROL: K.left_ctrl,
         glfw.KEY_RIGHT_CONTROL: K.right_ctrl, glfw.KEY_LEFT_SHIFT: K.left_shift,
         glfw.KEY_RIGHT_SHIFT: K.right_shift, glfw.KEY_LEFT_ALT: K.left_alt,
         glfw.KEY_RIGHT_ALT: K.right_alt, glfw.KEY_MINUS: K.minus, glfw.KEY_PERIOD: K.period}
    for c in "ABCDEFGHIJKLMNOPQRSTUVWXYZ":
        m[getattr(glfw, f"KEY_{c}")] = getattr(K, c.lower())
    for d in range(10):
        m[getattr(glfw, f"KEY_{d}")] = getattr(K, f"_{d}")
    for f in range(1, 13):
        m[getattr(glfw, f"KEY_F{f}")] = getattr(K, f"f{f}")
    return m


MODIFIERS = {imgui.Key.left_ctrl: imgui.Key.mod_ctrl, imgui.Key.right_ctrl: imgui.Key.mod_ctrl,
             imgui.Key.left_shift: imgui.Key.mod_shift, imgui.Key.right_shift: imgui.Key.mod_shift,
             imgui.Key.left_alt: imgui.Key.mod_alt, imgui.Key.right_alt: imgui.Key.mod_alt}


class EditorWindow(mglw.WindowConfig):
    """Forwards window events to ImGui's IO; all behaviour lives in EditorApp and the panels."""
    gl_version = (3, 3)
    title = "SDFNet Studio"
    window_size = (1280, 800)
    aspect_ratio = None
    resizable = True
    vsync = False

    def __init__(self, app: EditorApp, **kwargs):
        super().__init__(**kwargs)
        self.app = app
        self.io = imgui.get_io()
        self.keys = _glfw_key_map() if self.wnd.name == "glfw" else {}
        self._pressed_in_frame = -1      # frame count when a non-modifier key last went down

    def on_key_event(self, key, action, modifiers):
        k = self.keys.get(key)
        if k is None:
            return
        if self.app.after_frame:         # a held-back release: what follows keeps its order
            self.app.after_frame.append(lambda: self.on_key_event(key, action, modifiers))
            return
        down = action != self.wnd.keys.ACTION_RELEASE
        mod = MODIFIERS.get(k)
        if mod is None and down:
            self._pressed_in_frame = self.app.frame_count
        elif mod is not None and not down and self._pressed_in_frame == self.app.frame_count:
            # A chord typed quickly (or while the loop slept) arrives in one batch: Ctrl down
            # in one frame, then S down and Ctrl up together. ImGui's input queue applies a
            # key and another key's release in the same frame, so S was seen without Ctrl and
            # Ctrl+S / Ctrl+Z were lost. The release waits until the frame that sees S ran.
            self.app.after_frame.append(lambda: self._key(k, mod, False))
            return
        self._key(k, mod, down)
        self.app.poke()

    def _key(self, k, mod, down) -> None:
        self.io.add_key_event(k, down)
        if mod is not None:
            self.io.add_key_event(mod, down)
        self.app.poke()

    def on_mouse_position_event(self, x, y, dx, dy):
        self.io.add_mouse_pos_event(x, y)
        self.app.poke()

    on_mouse_drag_event = on_mouse_position_event

    def _button(self, button) -> int:
        return {1: 0, 2: 1, 3: 2}.get(button, 0)      # moderngl-window: 1 left, 2 right, 3 middle

    def on_mouse_press_event(self, x, y, button):
        self.io.add_mouse_pos_event(x, y)
        self.io.add_mouse_button_event(self._button(button), True)
        self.app.poke()

    def on_mouse_release_event(self, x, y, button):
        self.io.add_mouse_pos_event(x, y)
        self.io.add_mouse_button_event(self._button(button), False)
        self.app.poke()

    def on_mouse_scroll_event(self, x_offset, y_offset):
        self.io.add_mouse_wheel_event(x_offset, y_offset)
        self.app.poke()

    def on_unicode_char_entered(self, char):
        if self.app.after_frame:         # typed after a held-back Ctrl release: after it
            self.app.after_frame.append(lambda: self.on_unicode_char_entered(char))
            return
        self.io.add_input_character(ord(char))
        self.app.poke()

    def on_resize(self, width, height):
        self.app.size = self.wnd.size
        self.app.poke()

    def on_files_dropped_event(self, x, y, paths):
        self.app.drop_files([str(p) for p in paths])

    def on_close(self):
        # the window's close button: ask first when there are unsaved changes
        if not self.app.state.request_quit():
            self.wnd.is_closing = False
        self.app.poke()


def create_window(size, headless: bool):
    kind = "headless" if headless else "glfw"
    cls = mglw.get_local_window_cls(kind)
    kw = dict(title=EditorWindow.title, size=tuple(size), resizable=not headless, vsync=False,
              gl_version=(3, 3), aspect_ratio=None, visible=True)
    if headless:
        kw["backend"] = "egl"
    wnd = cls(**kw)
    mglw.activate_context(window=wnd)
    wnd.exit_key = None                  # Escape closes popups, not the editor
    if not headless:
        import glfw
        glfw.set_drop_callback(wnd._window, lambda _w, paths: wnd.files_dropped_event_func(0, 0, paths))
    return wnd


def have_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def run_editor(path: Optional[str] = None, *, frames: Optional[int] = None,
               screenshot: Optional[str] = None, size=(1280, 800),
               script: Optional[Callable[[EditorApp], Iterator]] = None,
               state_dir: Optional[str] = None, headless: Optional[bool] = None,
               setup: Optional[Callable[[EditorApp], None]] = None,
               image=None) -> int:
    t0 = time.perf_counter()
    scripted = frames is not None or screenshot is not None or script is not None
    if headless is None:
        headless = not have_display()
        if headless and not scripted:
            print("sdfnet edit: no display (DISPLAY is unset). Run it under a desktop or "
                  "`xvfb-run`, use `--screenshot OUT.png` for a headless capture, or "
                  "`sdfnet render` for a plain render.", file=sys.stderr)
            return 2
    try:
        wnd = create_window(size, headless)
    except (ValueError, RuntimeError, Exception) as e:  # noqa: BLE001 - glfw/EGL say why
        where = "EGL (headless)" if headless else f"DISPLAY={os.environ.get('DISPLAY')}"
        print(f"sdfnet edit: could not open an OpenGL 3.3 window on {where}: {e}", file=sys.stderr)
        return 1
    state = EditorState(state_dir=Path(state_dir) if state_dir else None)
    app = EditorApp(wnd.ctx, state, wnd.size)
    if frames is not None or screenshot is not None:
        app.viewport.progressive = False     # every scripted frame is a whole image
    config = EditorWindow(app, ctx=wnd.ctx, wnd=wnd)
    wnd.config = config
    app.window = config
    if path:
        if not state.open(path, image):
            print(f"sdfnet edit: {state.error}", file=sys.stderr)
            if scripted:
                return 2
    if not scripted:
        state.check_recovery()
    if setup:
        setup(app)
    steps = script(app) if script else None
    first_frame = None
    try:
        n = 0
        title = None
        while not wnd.is_closing and not state.quit_requested:
            if state.title != title:
                # only on change: setting a title is an X event that would wake the wait below
                title = wnd.title = state.title
            if steps is not None:
                try:
                    next(steps)
                except StopIteration:
                    break
            if scripted or app.wants_frame():
                app.size = wnd.size
                bw, bh = wnd.buffer_size
                imgui.get_io().display_framebuffer_scale = (bw / max(wnd.size[0], 1), bh / max(wnd.size[1], 1))
                wnd.use()
                app.frame(wnd.fbo)
                n += 1
                if first_frame is None:
                    first_frame = time.perf_counter() - t0
                if frames is not None and n >= frames and steps is None:
                    break
                wnd.swap_buffers()
            else:
                import glfw
                glfw.wait_events_timeout(0.5)
                app.idle_tick()
        if screenshot:
            state.screenshot_request = str(screenshot)
            # the capture is of a finished full-resolution frame
            state.view.interacting_until = 0.0
            app.frame(wnd.fbo)
        app.first_frame_seconds = first_frame
        if os.environ.get("SDFNET_EDIT_TIMING"):
            print(f"first frame {first_frame:.3f} s after run_editor (wall clock {time.time() - time.perf_counter() + t0 + first_frame:.3f}); "
                  f"{n} frames", file=sys.stderr)
    finally:
        for job in app.state.jobs.jobs:
            job.cancel()                 # jobs stop between steps and leave nothing partial
        app.state.jobs.wait(5.0)
        app.shutdown()
        wnd.destroy()
    return 0
