"""One editor frame: ImGui input to panels, panels to commands, the viewport and the UI drawn.

``EditorApp`` owns what needs a GL context (the SDF renderer, the viewport framebuffer, the
ImGui renderer) and the services panels call (dialogs, jobs, screenshots). It reads input only
from ImGui's IO, so the window forwards raw events there and tests feed the same IO events.
"""
from __future__ import annotations

import time
from collections import deque
from pathlib import Path
from typing import Optional

import numpy as np
from imgui_bundle import imgui, implot

from sdfcore.render import Renderer

from . import panels
from .dialogs import Dialogs
from .imgui_renderer import ImguiRenderer
from .state import EditorState
from .viewport import Viewport

INPUT_SETTLE_FRAMES = 4          # ImGui needs a few frames after an event for hover/active to settle


class EditorApp:
    def __init__(self, ctx, state: EditorState, size=(1280, 800), dialogs: Optional[Dialogs] = None):
        self.ctx, self.state = ctx, state
        self.size = tuple(size)
        self.imgui_ctx = imgui.create_context()
        self.implot_ctx = implot.create_context()
        io = imgui.get_io()
        io.set_ini_filename("")      # layout is fixed; never write imgui.ini into the user's folder
        io.config_flags |= imgui.ConfigFlags_.nav_enable_keyboard
        io.display_size = self.size
        imgui.style_colors_dark()
        self.ui = ImguiRenderer(ctx)
        self.renderer = Renderer(ctx)
        self.viewport = Viewport(ctx, self.renderer)
        self.dialogs = dialogs or Dialogs()
        self.frame_times: deque[float] = deque(maxlen=240)
        self.viewport_times: deque[float] = deque(maxlen=240)
        self.pending_frames = 8
        self.frame_count = 0
        self._last = time.perf_counter()
        self.viewport_rect = (0.0, 0.0, 1.0, 1.0)     # x, y, w, h in window pixels
        self.nav = panels.viewport_panel.Navigation()
        self.last_screenshot: Optional[np.ndarray] = None
        self.features = panels.integrations.Features()
        self.rects: dict[str, tuple] = {}        # widget rectangles by name, see panels.mark
        self.select_tab: Optional[str] = None     # a Properties tab to bring to front next frame
        self.predict_image = None     # None: sdfcore's predict_image; tests put a fake core here
        self.after_frame: list = []   # input events held back until this frame has run

    # --- the loop's questions ---------------------------------------------------------------
    def poke(self) -> None:
        """An input event arrived: draw a few frames so ImGui settles."""
        self.pending_frames = max(self.pending_frames, INPUT_SETTLE_FRAMES)

    def wants_frame(self) -> bool:
        s = self.state
        return (self.pending_frames > 0 or s.jobs.busy or self.nav.active
                or time.monotonic() < s.view.interacting_until + 0.05
                or self.viewport.scale < 1.0 or self.viewport.refining
                or s.screenshot_request is not None
                or self.dialogs._pending is not None)

    def idle_tick(self) -> None:
        """Between frames, when nothing is drawn: autosave and job results."""
        if self.state.autosave_due():
            self.state.autosave()
        if self.state.jobs.poll():
            self.poke()

    # --- one frame --------------------------------------------------------------------------
    def frame(self, fbo=None) -> None:
        now = time.perf_counter()
        io = imgui.get_io()
        io.delta_time = max(now - self._last, 1e-4)
        io.display_size = self.size
        self._last = now
        self.dialogs.poll()
        panels.image_to_model.poll(self.state, self)      # a running fit's newest scene, if any
        imgui.new_frame()
        panels.draw_all(self.state, self)
        self.dialogs.draw()
        imgui.render()
        fbo = fbo or self.ctx.screen
        fbo.use()
        fbo.clear(0.1, 0.1, 0.11, 1.0)
        self.ui.render(imgui.get_draw_data(), fbo)
        if self.state.screenshot_request is not None:
            self._save_window(fbo, self.state.screenshot_request)
            self.state.screenshot_request = None
        self.state.jobs.poll()
        if self.state.autosave_due():
            self.state.autosave()
        if not imgui.is_any_item_active() and not self.nav.gizmo_using:
            self.state.end_drag()
        self.frame_times.append(time.perf_counter() - now)
        self.frame_count += 1
        self.pending_frames = max(0, self.pending_frames - 1)
        held, self.after_frame = self.after_frame, []
        for deliver in held:
            deliver()

    # --- services for panels ----------------------------------------------------------------
    def read_window(self, fbo=None) -> np.ndarray:
        fbo = fbo or self.ctx.screen
        w, h = int(self.size[0]), int(self.size[1])
        raw = fbo.read(viewport=(0, 0, w, h), components=3)
        return np.frombuffer(raw, np.uint8).reshape(h, w, 3)[::-1].copy()

    def _save_window(self, fbo, path: str) -> None:
        from sdfcore.io_utils import save_png
        img = self.read_window(fbo)
        self.last_screenshot = img
        try:
            save_png(path, img)
            self.state.status = f"screenshot saved to {path}"
        except OSError as e:
            self.state.error = f"Could not save the screenshot {path}: {e}"

    def screenshot(self, path: Optional[str] = None) -> None:
        if path is None:
            # beside the scene file (the working folder only for an unsaved scene), by its
            # full path so the status line says where it went
            path = self.output_folder() / time.strftime("sdfnet_%Y%m%d_%H%M%S.png")
        self.state.screenshot_request = str(path)
        self.poke()

    def output_folder(self) -> Path:
        """Where files the editor writes go by default: the scene file's folder."""
        return (self.state.path.parent if self.state.path else Path.cwd()).resolve()

    def output_path(self, text: str) -> Path:
        """A typed output path in full: a bare or relative name is beside the scene file."""
        p = Path(text.strip()).expanduser()
        return p if p.is_absolute() else self.output_folder() / p

    def open_file(self, path, image=None) -> None:
        if self.state.open(path, image):
            self.viewport.invalidate()

    def open_image(self, image) -> None:
        if self.state.open_image(image):
            self.viewport.invalidate()

    def drop_files(self, paths) -> None:
        for p in paths:
            suffix = Path(p).suffix.lower()
            if suffix == ".csv":
                panels.menu.guarded(self.state, lambda p=p: self.open_file(p))
                break
            if suffix in (".png", ".jpg", ".jpeg") and self.features.predict:
                panels.image_to_model.start_predict(self.state, self, p)
                break
        self.poke()

    def shutdown(self) -> None:
        self.viewport.release()
        self.ui.shutdown()
        implot.destroy_context(self.implot_ctx)
        imgui.destroy_context(self.imgui_ctx)
