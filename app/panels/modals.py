"""Modal questions: unsaved changes, crash recovery, errors."""
from __future__ import annotations

from imgui_bundle import imgui

from . import menu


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
        imgui.text(f"Recovery file: {state.recovery_offer}")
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


def _error(state, app) -> None:
    title = "Error"
    if state.error and not imgui.is_popup_open(title):
        imgui.open_popup(title)
    if imgui.begin_popup_modal(title, None, imgui.WindowFlags_.always_auto_resize)[0]:
        imgui.text(state.error or "")
        if imgui.button("OK"):
            state.error = None
            imgui.close_current_popup()
        imgui.end_popup()
