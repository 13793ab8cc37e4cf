"""The viewport: the raymarched image, navigation, picking, the gizmo, grid, axes and overlay.

Navigation (Blender-like): left drag orbits, middle drag or Shift+left drag pans, the wheel
zooms, a click without a drag picks the shape under the cursor, F frames the selection. The
gizmo gets the mouse first: a press on it never starts an orbit, and while it is in use the
camera does not move.
"""
from __future__ import annotations

import time

import numpy as np
from imgui_bundle import imgui, implot

from .. import camera as cam_math
from . import gizmo

CLICK_PIXELS = 3.0
RECENT = 60                      # frames the frame-time plot shows (about 1-2 s while drawing)
AXES = (((1, 0, 0), "X", 0xFF4040E0), ((0, 1, 0), "Y", 0xFF40D040), ((0, 0, 1), "Z", 0xFFE08040))


class Navigation:
    def __init__(self):
        self.mode = None                 # 'orbit' | 'pan' while a drag is in progress
        self.press_pos = (0.0, 0.0)
        self.travel = 0.0
        self.hovered = False
        self.gizmo_using = False
        self.gizmo_over = False
        self.gizmo_drags = 0
        self.gizmo_start: dict = {}      # the selected shapes when the gizmo drag began

    @property
    def active(self) -> bool:
        return self.mode is not None

    def frame_selection(self, state) -> None:
        s = state.selected
        if s is None:
            self.frame_all(state)
            return
        centre, radius = s.bounding_sphere()
        state.view.camera = cam_math.frame(state.view.camera, centre, radius)

    def frame_all(self, state) -> None:
        """Look at the box around every visible shape (a new image-to-model result)."""
        try:
            lo, hi = state.scene.world_bounds()
        except Exception:  # noqa: BLE001 - an empty scene: nothing to frame
            return
        if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
            return                       # an unbounded shape (a plane): no centre to look at
        centre, radius = (lo + hi) / 2, float(np.linalg.norm(hi - lo) / 2)
        state.view.camera = cam_math.frame(state.view.camera, centre, radius)

    def apply_preset(self, state, name) -> None:
        state.view.camera = cam_math.preset(state.view.camera, name, state.scene)

    def use_scene_camera(self, state) -> None:
        state.view.camera = cam_math.copy_camera(state.scene.camera)


def _interacting(state, app) -> bool:
    return (app.nav.active or app.nav.gizmo_using or imgui.is_any_item_active()
            or time.monotonic() < state.view.interacting_until)


def _sample_for(tex, w, h) -> None:
    """Nearest texels when the image is shown at its own size (the same pixels as bilinear
    there, at about 60% of its cost on llvmpipe), bilinear when a drag's smaller image is
    upscaled."""
    if tex is None:
        return
    import moderngl
    want = ((moderngl.NEAREST, moderngl.NEAREST) if tex.size == (int(round(w)), int(round(h)))
            else (moderngl.LINEAR, moderngl.LINEAR))
    if tex.filter != want:
        tex.filter = want


def draw(state, app, rect) -> None:
    x, y, w, h = rect
    nav = app.nav
    flags = (imgui.WindowFlags_.no_title_bar | imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_resize
             | imgui.WindowFlags_.no_scrollbar | imgui.WindowFlags_.no_scroll_with_mouse
             | imgui.WindowFlags_.no_saved_settings | imgui.WindowFlags_.no_bring_to_front_on_focus
             | imgui.WindowFlags_.no_collapse
             # the image covers the window: a background under it was 0.5 Mpx of blended fill,
             # about 2 ms a frame on llvmpipe, drawn and then hidden
             | imgui.WindowFlags_.no_background)
    imgui.set_next_window_pos((x, y))
    imgui.set_next_window_size((w, h))
    imgui.push_style_var(imgui.StyleVar_.window_padding, (0, 0))
    imgui.begin("Viewport", None, flags)
    imgui.pop_style_var()
    view_cam = state.view.camera
    vp = app.viewport
    if vp.update(state.scene, view_cam, state.revision, w, h, _interacting(state, app), state.view.adaptive,
                 selected=state.selected_indices):
        app.viewport_times.append(vp.stats.seconds)
    _sample_for(vp.shown, w, h)
    tex_id = app.ui.register_texture(vp.shown)
    imgui.image(imgui.ImTextureRef(tex_id), (w, h), (0, 1), (1, 0))
    nav.hovered = imgui.is_item_hovered()
    dl = imgui.get_window_draw_list()
    if state.view.show_grid:
        _grid(dl, view_cam, vp, x, y, w, h)
    _axes(dl, view_cam, x + 45, y + h - 45)
    gizmo.draw(state, app, x, y, w, h)
    _navigate(state, app, x, y, w, h)
    if state.view.show_overlay:
        _overlay(state, app, x, y, w, h)
    from . import image_to_model
    image_to_model.draw_overlay(state, app, x, y, w, h)
    imgui.end()


def _navigate(state, app, x, y, w, h) -> None:
    nav, io = app.nav, imgui.get_io()
    free = nav.hovered and not nav.gizmo_over and not nav.gizmo_using
    if free and nav.mode is None:
        if imgui.is_mouse_clicked(imgui.MouseButton_.left):
            nav.mode = "pan" if io.key_shift else "orbit"
            nav.press_pos, nav.travel, nav.button = tuple(io.mouse_pos), 0.0, 0
        elif imgui.is_mouse_clicked(imgui.MouseButton_.middle):
            nav.mode = "pan"
            nav.press_pos, nav.travel, nav.button = tuple(io.mouse_pos), 0.0, 2
        if io.mouse_wheel:
            state.view.camera = cam_math.zoom(state.view.camera, io.mouse_wheel)
            state.view.interacting_until = time.monotonic() + 0.25
    if nav.mode is None:
        return
    dx, dy = io.mouse_delta
    if dx or dy:
        nav.travel += abs(dx) + abs(dy)
        if nav.travel > CLICK_PIXELS:
            if nav.mode == "orbit":
                state.view.camera = cam_math.orbit(state.view.camera, -dx, dy)
            else:
                state.view.camera = cam_math.pan(state.view.camera, dx, dy, h)
            state.view.interacting_until = time.monotonic() + 0.2
    if not imgui.is_mouse_down(nav.button):
        if nav.travel <= CLICK_PIXELS and nav.button == 0:
            px, py = nav.press_pos
            hit = app.viewport.pick(state.scene, (px - x) / w, (py - y) / h)
            # Ctrl- or Shift-click adds or removes a shape (a click on the sky keeps the group)
            state.select(hit, "toggle" if io.key_ctrl or io.key_shift else None)
        nav.mode = None


def _depth(vp):
    if getattr(vp, "depth", None) is None and vp.data is not None:
        w, h = vp.data.size
        vp.depth = np.frombuffer(vp.data.read(), np.float32).reshape(h, w, 4)[::-1]
    return vp.depth


def _grid(dl, cam, vp, x, y, w, h) -> None:
    """A 20 x 20 unit grid on y = 0, hidden where a surface is in front of it."""
    depth = _depth(vp)
    ticks = np.arange(-10, 11, dtype=float)
    t = np.linspace(-10, 10, 21)
    # segment end points: lines along z at each x, then lines along x at each z
    along_z = np.stack(np.broadcast_arrays(ticks[:, None], 0.0, t[None, :]), -1)
    along_x = np.stack(np.broadcast_arrays(t[None, :], 0.0, ticks[:, None]), -1)
    lines = np.concatenate([along_z, along_x])              # (42, 21, 3)
    a, b = lines[:, :-1].reshape(-1, 3), lines[:, 1:].reshape(-1, 3)
    sa, fa = cam_math.project_many(cam, a, w, h)
    sb, fb = cam_math.project_many(cam, b, w, h)
    mid_px = (sa + sb) / 2
    mid = (a + b) / 2
    f = np.asarray(cam.basis()[0])
    grid_depth = (mid - np.asarray(cam.position, float)) @ f
    keep = fa & fb
    inside = (mid_px[:, 0] >= 0) & (mid_px[:, 0] < w) & (mid_px[:, 1] >= 0) & (mid_px[:, 1] < h)
    if depth is not None:
        dh, dw = depth.shape[:2]
        iy = np.clip((mid_px[:, 1] / h * dh).astype(int), 0, dh - 1)
        ix = np.clip((mid_px[:, 0] / w * dw).astype(int), 0, dw - 1)
        d = depth[iy, ix]
        keep &= ~(inside & (d[:, 2] > 0.5) & (d[:, 3] < grid_depth))
    # a grid line's kept segments in a row are one straight line on screen: one add_line per
    # run (840 calls a frame, 1.7 ms of Python and 5,000 indices, had been one per segment)
    edges = np.diff(np.pad(keep.reshape(42, 20).astype(np.int8), ((0, 0), (1, 1))), axis=1)
    lines, first = np.nonzero(edges == 1)          # runs in line order, so starts and ends pair
    last = np.nonzero(edges == -1)[1] - 1
    p0 = sa[lines * 20 + first] + (x, y)
    p1 = sb[lines * 20 + last] + (x, y)
    centre = ticks[lines % 21] == 0
    for a0, b1, c in zip(p0.tolist(), p1.tolist(), centre.tolist()):
        dl.add_line(a0, b1, 0x66FFFFFF if c else 0x30FFFFFF, 1.0)


def _axes(dl, cam, cx, cy) -> None:
    _f, r, u = cam.basis()
    dl.add_circle_filled((cx, cy), 34, 0x60000000)
    for vec, name, colour in AXES:
        e = np.asarray(vec, float)
        sx, sy = float(np.dot(e, r)) * 28, -float(np.dot(e, u)) * 28
        dl.add_line((cx, cy), (cx + sx, cy + sy), colour, 2.0)
        dl.add_text((cx + sx * 1.15 - 3, cy + sy * 1.15 - 6), colour, name)


def _overlay(state, app, x, y, w, h) -> None:
    imgui.set_cursor_screen_pos((x + w - 250, y + 8))
    times = np.asarray(app.frame_times, np.float64) * 1000
    vtimes = np.asarray(app.viewport_times, np.float64) * 1000
    imgui.push_style_color(imgui.Col_.child_bg, (0.0, 0.0, 0.0, 0.45))
    imgui.begin_child("##overlay", (240, 120), imgui.ChildFlags_.none, imgui.WindowFlags_.no_inputs)
    last = app.viewport.stats
    imgui.text(f"UI {times[-1] if len(times) else 0:.1f} ms  render {last.seconds * 1000:.0f} ms"
               f" @ {last.scale:.0%}")
    flags = (implot.Flags_.no_title | implot.Flags_.no_inputs
             | implot.Flags_.no_frame | implot.Flags_.no_menus)
    # The last RECENT frames only, on an axis fitted to them: fitted to all 240 kept samples,
    # one old spike (a shader compile, 350-1000 ms) flattened every current time to a line.
    times, vtimes = times[-RECENT:], vtimes[-RECENT:]
    top = max([*times, *vtimes, 1.0]) * 1.2
    app.frametime_axis = (0.0, top)
    if implot.begin_plot("##frametime", (235, 95), flags):
        implot.setup_axes("", "ms", implot.AxisFlags_.no_tick_labels, 0)
        implot.setup_axis_limits(implot.ImAxis_.x1, 0, max(len(times), len(vtimes), 2) - 1,
                                 implot.Cond_.always)
        implot.setup_axis_limits(implot.ImAxis_.y1, 0.0, top, implot.Cond_.always)
        implot.setup_legend(implot.Location_.north_west)
        if len(times) > 1:
            implot.plot_line("ui", np.ascontiguousarray(times))
        if len(vtimes) > 1:
            implot.plot_line("render", np.ascontiguousarray(vtimes))
        implot.end_plot()
    imgui.end_child()
    imgui.pop_style_color()
