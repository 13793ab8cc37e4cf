"""The outliner: shapes in combination order (each folds onto everything above it)."""
from __future__ import annotations

from imgui_bundle import imgui

from sdfcore.scene import Op

from . import menu

OP_GLYPH = {Op.UNION: "+", Op.INTERSECT: "&", Op.SUBTRACT: "-", Op.SUBTRACT_REVERSED: "~"}


def draw(state, app) -> None:
    from . import mark
    if imgui.button("Add"):
        imgui.open_popup("add_popup")
    mark(app, "outliner.add")
    if imgui.begin_popup("add_popup"):
        menu.add_menu(state, app)
        imgui.end_popup()
    has = state.selected is not None
    for label, action, enabled, tip in (
            ("Dup", state.duplicate_selected, has, "Duplicate (Ctrl+D)"),
            ("Del", state.delete_selected, has, "Delete (Del)"),
            ("Up", lambda: state.move_selected(-1), has, "Move earlier in the combination order"),
            ("Down", lambda: state.move_selected(+1), has, "Move later in the combination order")):
        imgui.same_line()
        imgui.begin_disabled(not enabled)
        if imgui.button(label):
            action()
        imgui.end_disabled()
        if imgui.is_item_hovered(imgui.HoveredFlags_.allow_when_disabled):
            imgui.set_tooltip(tip)
    imgui.push_text_wrap_pos(0)
    imgui.text_disabled("Combination order, top to bottom: each shape folds onto those above it.")
    imgui.pop_text_wrap_pos()
    imgui.separator()
    imgui.begin_child("shapes")
    group = set(state.selected_indices)
    for i, s in enumerate(state.scene.shapes):
        imgui.push_id(i)
        changed, visible = imgui.checkbox("##vis", s.visible)
        if imgui.is_item_hovered():
            imgui.set_tooltip("visible (H)")
        if changed:
            state.toggle_visible(i)
        imgui.same_line()
        name = s.name or s.primitive.name
        label = f"{i:2d} {OP_GLYPH.get(Op(int(s.op)), '?')} {name}"
        if not s.visible:
            imgui.push_style_color(imgui.Col_.text, imgui.get_style_color_vec4(imgui.Col_.text_disabled))
        if imgui.selectable(label, i in group)[0]:
            io = imgui.get_io()
            # Unity's habits: Ctrl-click adds or removes one, Shift-click takes the range
            state.select(i, "toggle" if io.key_ctrl else "range" if io.key_shift else None)
        mark(app, f"outliner.row{i}")
        if not s.visible:
            imgui.pop_style_color()
        # drag a row onto another to reorder
        if imgui.begin_drag_drop_source():
            imgui.set_drag_drop_payload_py_id("shape_row", i)
            imgui.text(label)
            imgui.end_drag_drop_source()
        if imgui.begin_drag_drop_target():
            payload = imgui.accept_drag_drop_payload_py_id("shape_row")
            if payload is not None:
                src = payload.data_id
                if src != i:
                    from ..commands import MoveShape
                    state.push(MoveShape(src, i))
            imgui.end_drag_drop_target()
        imgui.pop_id()
    imgui.end_child()
