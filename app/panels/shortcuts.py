"""Keyboard shortcuts (Blender/Unity habits), read from ImGui's IO so tests can press them."""
from __future__ import annotations

from imgui_bundle import imgui

from . import menu


def _pressed(key) -> bool:
    return imgui.is_key_pressed(key, False)


def handle(state, app) -> None:
    io = imgui.get_io()
    if io.want_text_input:
        return                           # typing into a field: letters are text, not commands
    ctrl, shift = io.key_ctrl, io.key_shift
    K = imgui.Key
    if ctrl:
        if _pressed(K.z):
            state.redo() if shift else state.undo()
        elif _pressed(K.y):
            state.redo()
        elif _pressed(K.s):
            menu.save_as(state, app) if shift else menu.save(state, app)
        elif _pressed(K.o):
            menu.open_dialog(state, app)
        elif _pressed(K.n):
            menu.guarded(state, state.new, app)
        elif _pressed(K.c):
            state.copy_selected()
        elif _pressed(K.v):
            state.paste()
        elif _pressed(K.d):
            state.duplicate_selected()
        return
    if _pressed(K.f12):
        app.screenshot()
    if _pressed(K.delete) or _pressed(K.x):
        state.delete_selected()
    elif _pressed(K.f):
        app.nav.frame_selection(state)
    elif _pressed(K.w) or _pressed(K.g):
        state.view.gizmo_op = "translate"
    elif _pressed(K.e) or _pressed(K.r):
        state.view.gizmo_op = "rotate"
    elif _pressed(K.s):
        state.view.gizmo_op = "scale"
    elif _pressed(K.h) and state.selection is not None:
        state.toggle_visible(state.selection)
