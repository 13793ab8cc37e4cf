"""Modal questions: unsaved changes, crash recovery, errors."""
from __future__ import annotations

from imgui_bundle import imgui

from . import menu

MODAL_TEXT_WIDTH = 560.0         # px: a message wider than this wraps


def draw(state, app) -> None:
    _unsaved(state, app)
    _recovery(state, app)
    _error(state, app)


def _run_pending(state):
    action, state.pending_action = state.pending_action, None
    if action is None:
        state.quit_requested = True
    else:
        action()


def _unsaved(state, app) -> None:
    title = "Unsaved changes"
    if state.confirm_quit and not imgui.is_popup_open(title):
        imgui.open_popup(title)
    if imgui.begin_popup_modal(title, None, imgui.WindowFlags_.always_auto_resize)[0]:
        imgui.text(f"{state.path.name if state.path else 'The scene'} has unsaved changes.")
        if imgui.button("Save"):
            state.confirm_quit = False
            imgui.close_current_popup()
            menu.save(state, app, then=lambda: _run_pending(state))
        from . import mark
        imgui.same_line()
        if imgui.button("Don't save"):
            state.confirm_quit = False
            imgui.close_current_popup()
            if state.pending_action is None:
                state.quit_without_saving()
            else:
                _run_pending(state)
        mark(app, "modal.dont_save")
        imgui.same_line()
        if imgui.button("Cancel"):
            state.confirm_quit = False
            state.pending_action = None
            imgui.close_current_popup()
        imgui.end_popup()


def _recovery(state, app) -> None:
    title = "Restore unsaved work?"
    if state.recovery_offer is not None and not imgui.is_popup_open(title):
        imgui.open_popup(title)
    if imgui.begin_popup_modal(title, None, imgui.WindowFlags_.always_auto_resize)[0]:
        imgui.text("The editor did not close normally last time.")
        _wrapped(app, f"Recovery file: {state.recovery_offer}")
        if imgui.button("Restore"):
            state.restore_recovery()
            app.viewport.invalidate()
            imgui.close_current_popup()
        from . import mark
        mark(app, "modal.restore")
        imgui.same_line()
        if imgui.button("Discard"):
            state.discard_recovery()
            imgui.close_current_popup()
        imgui.end_popup()


def _wrapped(app, text: str) -> None:
    """`text` wrapped to fit the window (a long error ran past its edge), scrolling when it
    is taller than the window leaves room for."""
    w, h = app.size
    width = max(200.0, min(MODAL_TEXT_WIDTH, w - 80.0))
    size = imgui.calc_text_size(text, False, width)
    height = min(size.y, max(80.0, h - 180.0))
    imgui.begin_child("##text", (width, height), imgui.ChildFlags_.none,
                      imgui.WindowFlags_.none if size.y > height else imgui.WindowFlags_.no_scrollbar)
    imgui.push_text_wrap_pos(width)
    imgui.text_unformatted(text)
    imgui.pop_text_wrap_pos()
    imgui.end_child()


def _error(state, app) -> None:
    title = "Error"
    if state.error and not imgui.is_popup_open(title):
        imgui.open_popup(title)
    if imgui.begin_popup_modal(title, None, imgui.WindowFlags_.always_auto_resize)[0]:
        _wrapped(app, state.error or "")
        (x, y), (w, h) = tuple(imgui.get_window_pos()), tuple(imgui.get_window_size())
        app.rects["modal.error"] = ((x, y), (x + w, y + h))
        if imgui.button("OK"):
            state.error = None
            imgui.close_current_popup()
        imgui.end_popup()
