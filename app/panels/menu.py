"""The main menu bar: File, Edit, Add, View, Jobs."""
from __future__ import annotations

import os
from pathlib import Path

from imgui_bundle import imgui

from sdfcore import primitives as prims

from . import integrations

KIND_GROUPS = (("exact", "Exact distance"), ("bound", "Distance bound"), ("unsigned", "Unsigned distance"))


def guarded(state, action, app=None) -> None:
    """Run `action` now, or after the unsaved-changes question when there are unsaved edits."""
    if state.dirty:
        state.pending_action = action
        state.confirm_quit = True
    else:
        action()


def save(state, app, then=None) -> None:
    if state.path is None:
        save_as(state, app, then)
    elif state.save() and then:
        then()


def save_as(state, app, then=None) -> None:
    default = str(state.path or Path(os.getcwd()) / "scene.csv")

    def chosen(path):
        if not path.lower().endswith(".csv"):
            path += ".csv"
        if state.save(path) and then:
            then()
    app.dialogs.ask("save", "Save scene as", "scene", chosen, default)


def open_dialog(state, app) -> None:
    def chosen(path):
        guarded(state, lambda: app.open_file(path), app)
    app.dialogs.ask("open", "Open scene", "scene", chosen, str(state.path.parent if state.path else os.getcwd()))


IMAGES_LISTED = 400      # a dataset CSV can hold 100,000 images; the menu shows a window of them


def images_menu(state, app) -> None:
    """File > Image k of n: switch between the images of a multi-image CSV (a dataset's)."""
    names = state.images
    if len(names) < 2:
        return
    k = names.index(state.image) if state.image in names else 0
    if imgui.begin_menu(f"Image {k + 1} of {len(names)}"):
        for step, label in ((-1, "Previous image"), (1, "Next image")):
            j = k + step
            if imgui.menu_item(label, "", False, 0 <= j < len(names))[0]:
                guarded(state, lambda j=j: app.open_image(j), app)
        imgui.separator()
        lo = max(0, min(k - IMAGES_LISTED // 2, len(names) - IMAGES_LISTED))
        for j in range(lo, min(len(names), lo + IMAGES_LISTED)):
            if imgui.menu_item(names[j], "", j == k)[0] and j != k:
                guarded(state, lambda j=j: app.open_image(j), app)
        imgui.end_menu()


def primitive_groups():
    """Every primitive of the table grouped by kind, then ordered by index."""
    groups = []
    for kind, title in KIND_GROUPS:
        items = sorted((p for p in prims.PRIMITIVES if p.kind == kind), key=lambda p: p.index)
        if items:
            groups.append((title, items))
    return groups


def add_menu(state, app) -> None:
    from . import mark
    for title, items in primitive_groups():
        opened = imgui.begin_menu(title)
        mark(app, f"add.{title}")
        if opened:
            for p in items:
                label = f"{p.name}  ({p.index})" + ("  *" if p.dataset else "")
                if imgui.menu_item(label, "", False)[0]:
                    state.add_primitive(p.index)
                mark(app, f"add.{p.name}")
                if p.note and imgui.is_item_hovered():
                    imgui.set_tooltip(p.note)
            imgui.end_menu()
    imgui.text_disabled("* = one of the original dataset shapes")


def draw(state, app) -> float:
    height = 0.0
    if imgui.begin_main_menu_bar():
        height = imgui.get_window_size().y
        file_open = imgui.begin_menu("File")
        from . import mark
        mark(app, "menu.file")
        if file_open:
            if imgui.menu_item("New", "Ctrl+N", False)[0]:
                guarded(state, state.new, app)
            if imgui.menu_item("Open...", "Ctrl+O", False)[0]:
                open_dialog(state, app)
            if imgui.begin_menu("Open recent", bool(state.recent())):
                for p in state.recent():
                    if imgui.menu_item(str(p), "", False)[0]:
                        guarded(state, lambda p=p: app.open_file(p), app)
                imgui.end_menu()
            images_menu(state, app)
            if imgui.menu_item("Save", "Ctrl+S", False)[0]:
                save(state, app)
            if imgui.menu_item("Save as...", "Ctrl+Shift+S", False)[0]:
                save_as(state, app)
            imgui.separator()
            integrations.file_menu_items(state, app)
            imgui.separator()
            if imgui.menu_item("Screenshot", "F12", False)[0]:
                app.screenshot()
            if imgui.menu_item("Render image (job)...", "", False)[0]:
                integrations.open_render_dialog(state, app)
            imgui.separator()
            if imgui.menu_item("Quit", "", False)[0]:
                state.request_quit()
            imgui.end_menu()
        if imgui.begin_menu("Edit"):
            if imgui.menu_item("Undo", "Ctrl+Z", False, bool(state.history.undo_stack))[0]:
                state.undo()
            if imgui.menu_item("Redo", "Ctrl+Shift+Z", False, bool(state.history.redo_stack))[0]:
                state.redo()
            imgui.separator()
            has = state.selected is not None
            if imgui.menu_item("Copy", "Ctrl+C", False, has)[0]:
                state.copy_selected()
            if imgui.menu_item("Paste", "Ctrl+V", False, bool(state.clipboard))[0]:
                state.paste()
            if imgui.menu_item("Duplicate", "Ctrl+D", False, has)[0]:
                state.duplicate_selected()
            if imgui.menu_item("Delete", "Del", False, has)[0]:
                state.delete_selected()
            imgui.end_menu()
        if imgui.begin_menu("Add"):
            add_menu(state, app)
            imgui.end_menu()
        if imgui.begin_menu("View"):
            from ..camera import PRESETS
            for name in PRESETS:
                if imgui.menu_item(name, "", False)[0]:
                    app.nav.apply_preset(state, name)
            if imgui.menu_item("Scene camera (from the file)", "", False)[0]:
                app.nav.use_scene_camera(state)
            if imgui.menu_item("Frame selection", "F", False, state.selected is not None)[0]:
                app.nav.frame_selection(state)
            imgui.separator()
            v = state.view
            v.show_grid = imgui.menu_item("Grid", "", v.show_grid)[1]
            v.show_overlay = imgui.menu_item("Frame-time overlay", "", v.show_overlay)[1]
            v.adaptive = imgui.menu_item("Adaptive resolution", "", v.adaptive)[1]
            imgui.separator()
            if imgui.menu_item("Move gizmo", "W / G", v.gizmo_op == "translate")[0]:
                v.gizmo_op = "translate"
            if imgui.menu_item("Rotate gizmo", "E / R", v.gizmo_op == "rotate")[0]:
                v.gizmo_op = "rotate"
            if imgui.menu_item("Scale gizmo", "S", v.gizmo_op == "scale")[0]:
                v.gizmo_op = "scale"
            imgui.end_menu()
        imgui.end_main_menu_bar()
    return height
