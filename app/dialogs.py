"""File choosers behind one interface: native dialogs, an in-window prompt, or injected answers.

``portable_file_dialogs`` is asynchronous and shells out to zenity or kdialog; without either
it returns an empty answer at once, so the editor then asks in-window (a path field and the
folder's matching files). Tests queue answers with ``inject`` and no dialog shows at all.
An empty answer always means "cancelled".
"""
from __future__ import annotations

import shutil
from collections import deque
from pathlib import Path
from typing import Callable, Optional

FILTERS = {
    "scene": ["Scene (CSV)", "*.csv"],
    "image": ["Image", "*.png *.jpg *.jpeg"],
    "mesh": ["Mesh", "*.obj *.stl *.ply *.glb"],
    "png": ["PNG image", "*.png"],
}


class PathPrompt:
    def __init__(self, mode: str, title: str, kind: str, default: str, callback):
        self.mode, self.title, self.kind, self.callback = mode, title, kind, callback
        self.text = default
        self.opened = False


class Dialogs:
    def __init__(self, native: Optional[bool] = None):
        if native is None:
            native = bool(shutil.which("zenity") or shutil.which("kdialog"))
        self.native = native
        self.injected: deque[str] = deque()
        self._pending = None                 # (pfd dialog, callback)
        self.prompt: Optional[PathPrompt] = None
        self.rects: dict[str, tuple] = {}    # where the prompt's widgets are (tests click there)

    def inject(self, *answers: str) -> None:
        self.injected.extend(str(a) for a in answers)

    def ask(self, mode: str, title: str, kind: str, callback: Callable[[str], None],
            default: str = "") -> None:
        """mode: 'open' | 'save' | 'folder'; callback(path) runs only for a non-empty answer."""
        if self.injected:
            answer = self.injected.popleft()
            if answer:
                callback(answer)
            return
        if self.native:
            from imgui_bundle import portable_file_dialogs as pfd
            filters = FILTERS.get(kind, ["All files", "*"])
            if mode == "open":
                dlg = pfd.open_file(title, default, filters)
            elif mode == "save":
                dlg = pfd.save_file(title, default, filters)
            else:
                dlg = pfd.select_folder(title, default)
            self._pending = (dlg, callback, mode)
            return
        self.prompt = PathPrompt(mode, title, kind, default, callback)

    def poll(self) -> None:
        if self._pending is None:
            return
        dlg, callback, mode = self._pending
        if not dlg.ready(0):
            return
        self._pending = None
        result = dlg.result()
        if isinstance(result, list):
            result = result[0] if result else ""
        if result:
            callback(result)

    def draw(self) -> None:
        """The in-window prompt (a modal), when one is open."""
        if self.prompt is None:
            return
        from imgui_bundle import imgui
        p = self.prompt
        if not p.opened:
            imgui.open_popup(p.title)
            p.opened = True
        imgui.set_next_window_size((520, 0))
        if imgui.begin_popup_modal(p.title, None, imgui.WindowFlags_.always_auto_resize)[0]:
            imgui.text("Path:")
            imgui.set_next_item_width(500)
            if imgui.is_window_appearing():
                imgui.set_keyboard_focus_here()
            entered, p.text = imgui.input_text("##path", p.text,
                                               imgui.InputTextFlags_.enter_returns_true)
            self.rects["path"] = (tuple(imgui.get_item_rect_min()), tuple(imgui.get_item_rect_max()))
            folder = Path(p.text).expanduser()
            folder = folder if folder.is_dir() else folder.parent
            pattern = FILTERS.get(p.kind, ["", "*"])[1].split()
            try:
                names = sorted({f.name for pat in pattern for f in folder.glob(pat)})[:12] \
                    if p.mode != "folder" else []
            except OSError:
                names = []
            for name in names:
                if imgui.selectable(name, False)[0]:
                    p.text = str(folder / name)
            ok = imgui.button("OK") or entered
            imgui.same_line()
            cancel = imgui.button("Cancel")
            if ok or cancel:
                self.prompt = None
                imgui.close_current_popup()
                if ok and p.text.strip():
                    p.callback(str(Path(p.text.strip()).expanduser()))
            imgui.end_popup()
