"""Panels: plain functions of the editor state (and the app's services), one file per panel.

``draw_all`` lays them out like Blender or Unity: a menu bar, the outliner on the left, the
viewport in the middle, the inspector (with Render, Jobs, Dataset and Latent tabs) on the
right and a status bar along the bottom.
"""
from __future__ import annotations

from imgui_bundle import imgui


def mark(app, key: str) -> None:
    """Remember where the last widget was drawn (tests click there; costs a dict write)."""
    app.rects[key] = (tuple(imgui.get_item_rect_min()), tuple(imgui.get_item_rect_max()))


# mark() comes first: the panels import it
from . import (image_to_model, inspector, integrations, jobs_panel, latent_panel,  # noqa: E402
               menu, modals, outliner, render_panel, shortcuts, viewport_panel)

LEFT_WIDTH = 250
RIGHT_WIDTH = 360
STATUS_HEIGHT = 24

FIXED = (imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_resize | imgui.WindowFlags_.no_collapse
         | imgui.WindowFlags_.no_saved_settings | imgui.WindowFlags_.no_bring_to_front_on_focus)


def draw_all(state, app) -> None:
    shortcuts.handle(state, app)
    menu_height = menu.draw(state, app)
    w, h = app.size
    body_h = h - menu_height - STATUS_HEIGHT
    imgui.set_next_window_pos((0, menu_height))
    imgui.set_next_window_size((LEFT_WIDTH, body_h))
    if imgui.begin("Outliner", None, FIXED)[0]:
        outliner.draw(state, app)
    imgui.end()

    imgui.set_next_window_pos((w - RIGHT_WIDTH, menu_height))
    imgui.set_next_window_size((RIGHT_WIDTH, body_h))
    if imgui.begin("Properties", None, FIXED)[0]:
        imgui.push_item_width(-135)          # leave room for the labels on the right
        if imgui.begin_tab_bar("tabs"):
            def tab(name):
                flags = imgui.TabItemFlags_.set_selected if app.select_tab == name else 0
                return imgui.begin_tab_item(name, None, flags)[0]
            if tab("Inspector"):
                inspector.draw(state, app)
                imgui.end_tab_item()
            if tab("Render"):
                render_panel.draw(state, app)
                imgui.end_tab_item()
            jobs_flags = imgui.TabItemFlags_.set_selected if app.select_tab == "Jobs" else 0
            jobs_label = f"Jobs ({sum(j.active for j in state.jobs.jobs)})###Jobs"
            if imgui.begin_tab_item(jobs_label, None, jobs_flags)[0]:
                jobs_panel.draw(state, app)
                imgui.end_tab_item()
            if tab("Dataset"):
                integrations.draw_dataset(state, app)
                imgui.end_tab_item()
            if tab("Latent"):
                latent_panel.draw(state, app)
                imgui.end_tab_item()
            imgui.end_tab_bar()
        app.select_tab = None
        imgui.pop_item_width()
    imgui.end()

    app.viewport_rect = (LEFT_WIDTH, menu_height, w - LEFT_WIDTH - RIGHT_WIDTH, body_h)
    viewport_panel.draw(state, app, app.viewport_rect)
    _status_bar(state, app, h)
    modals.draw(state, app)
    integrations.draw_dialogs(state, app)
    image_to_model.draw_options(state, app)


def _status_bar(state, app, h) -> None:
    w = app.size[0]
    imgui.set_next_window_pos((0, h - STATUS_HEIGHT))
    imgui.set_next_window_size((w, STATUS_HEIGHT))
    flags = FIXED | imgui.WindowFlags_.no_title_bar | imgui.WindowFlags_.no_scrollbar
    imgui.push_style_var(imgui.StyleVar_.window_padding, (8, 4))
    if imgui.begin("##status", None, flags)[0]:
        st = app.viewport.stats
        running = [j for j in state.jobs.jobs if j.active]
        if running:
            imgui.text(f"{running[0].name}: {running[0].fraction:.0%}   |")
            imgui.same_line()
        imgui.text(f"{state.title}   |   {len(state.scene.shapes)} shapes   |   "
                   f"viewport {st.width}x{st.height} ({st.scale:.0%}) {st.seconds * 1000:.0f} ms"
                   f"{' (refining)' if app.viewport.refining else ''}   |   "
                   f"{state.status}")
    imgui.end()
    imgui.pop_style_var()
