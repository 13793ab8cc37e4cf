"""The editor's state: the scene being edited, selection, history, clipboard, file and jobs.

Everything here works without a window, so tests drive the editor through these methods just
as the panels do. Scene edits go through ``push`` (a command object, see ``commands``); the
view camera, selection and panel flags are not scene data and change directly.
"""
from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Optional

from sdfcore import primitives as prims
from sdfcore.scene import Camera, Op, Scene, SceneError, Shape

from . import files, values
from .commands import (AddShapes, Command, DeleteShapes, EditSettings, EditShape, EditShapes,
                       History, MoveShape)
from .jobs import JobRunner


@dataclass
class ViewState:
    """What the viewport shows and how it is driven; not saved with the scene."""
    camera: Camera = field(default_factory=Camera)
    gizmo_op: str = "translate"             # 'translate' | 'rotate' | 'scale'
    show_grid: bool = True
    show_overlay: bool = True
    adaptive: bool = True                   # reduced resolution while something moves
    interacting_until: float = 0.0          # monotonic time until which we count as "moving"


class EditorState:
    AUTOSAVE_SECONDS = 20.0

    def __init__(self, scene: Optional[Scene] = None, path: Optional[Path] = None,
                 state_dir: Optional[Path] = None):
        self.scene = scene if scene is not None else default_scene()
        self.path: Optional[Path] = Path(path) if path else None
        self.selection: Optional[int] = 0 if self.scene.shapes else None
        self.extra: set[int] = set()         # the other selected shapes (Ctrl/Shift-click)
        self.history = History()
        self.clipboard: list[Shape] = []
        self.view = ViewState(camera=copy.deepcopy(self.scene.camera))
        self.revision = 0                    # bumps on every scene change (lazy redraw key)
        self.saved_position = 0
        self.autosaved_position = 0
        self.last_autosave = time.monotonic()
        self.status = ""                     # one line for the status bar
        self.error: Optional[str] = None     # shown in a modal / banner
        self.state_dir = Path(state_dir) if state_dir else files.state_dir()
        self.jobs = JobRunner()
        self.quit_requested = False
        self.confirm_quit = False            # the unsaved-changes guard is showing
        self.pending_action = None           # what runs after the guard (None: quit)
        self.recovery_offer: Optional[Path] = None
        self.screenshot_request: Optional[str] = None
        self.image_overlay = None            # the input picture and confidence of image to model
        self.image_run = None                # the image-to-model run in flight (its .job), if any
        # (document shapes, selection) while a live preview's shapes are shown instead
        self.preview_before: Optional[tuple[list[Shape], Optional[int]]] = None
        self.images: list[str] = []          # every image the open file holds (a dataset CSV: many)
        self.image: Optional[str] = None     # which of them is being edited

    # --- scene edits ------------------------------------------------------------------------
    def push(self, cmd: Command, continuous: bool = False) -> None:
        self.end_preview()                   # a command edits the document, never a preview
        try:
            self.history.push(self, cmd, continuous)
        except (IndexError, SceneError, ValueError) as e:
            self.status = f"{cmd.label}: {e}"
            return
        self._keep_group(cmd)
        self.revision += 1
        # the status line tells what the newest action did: "undo edit dims" must not stay
        # through an Add, a Dup and a Del
        self.status = cmd.label

    def undo(self) -> None:
        self.end_preview()
        cmd = self.history.undo(self)
        if cmd:
            self._keep_group(cmd)
            self.revision += 1
            self.status = f"undo {cmd.label}"

    def redo(self) -> None:
        self.end_preview()
        cmd = self.history.redo(self)
        if cmd:
            self._keep_group(cmd)
            self.revision += 1
            self.status = f"redo {cmd.label}"

    @property
    def selected(self) -> Optional[Shape]:
        if self.selection is None or not 0 <= self.selection < len(self.scene.shapes):
            return None
        return self.scene.shapes[self.selection]

    def _keep_group(self, cmd) -> None:
        # edits keep a multi-selection; commands that insert, remove or reorder shapes set
        # the one selection they mean, and other indices would point at other shapes
        if not isinstance(cmd, (EditShape, EditShapes, EditSettings)):
            self.extra.clear()

    @property
    def selected_indices(self) -> list[int]:
        """Every selected shape, in combination order (the active one, ``selection``, too)."""
        if self.selection is None:
            return []
        n = len(self.scene.shapes)
        return sorted(i for i in self.extra | {self.selection} if 0 <= i < n)

    def select(self, index: Optional[int], mode: Optional[str] = None) -> None:
        """mode None: only `index`; 'toggle' (Ctrl/Shift-click): add or remove it; 'range'
        (Shift-click in the outliner): everything from the active shape to it."""
        if self.preview_before is not None and index is not None:
            # a preview's shapes are not the document's: editing one would edit another shape
            self.status = "live preview: Stop the image-to-model job (or wait) to edit its shapes"
            return
        if index is not None and not 0 <= index < len(self.scene.shapes):
            index = None
        before = (self.selection, frozenset(self.extra))
        if mode is None or index is None or self.selection is None:
            if mode is None or index is not None:
                self.selection, self.extra = index, set()
        elif mode == "range":
            lo, hi = sorted((self.selection, index))
            self.extra |= set(range(lo, hi + 1))
            self.selection = index
        elif index in self.selected_indices:
            group = [i for i in self.selected_indices if i != index]
            self.extra = set(group)
            if self.selection == index:
                self.selection = group[-1] if group else None
        else:
            self.extra.add(self.selection)
            self.selection = index
        self.extra.discard(self.selection)
        if (self.selection, frozenset(self.extra)) != before:
            self.revision += 1               # the outline / gizmo changes

    def add_primitive(self, index: int, position=(0.0, 0.0, 0.0)) -> None:
        p = prims.get(index)
        at = (self.selection + 1) if self.selection is not None else len(self.scene.shapes)
        shape = Shape.of(index, position=tuple(position), hsv=(len(self.scene.shapes) * 0.13 % 1.0, 0.6, 0.9))
        self.push(AddShapes([shape], at, label=f"add {p.name}"))

    def delete_selected(self) -> None:
        if self.selected is not None:
            self.push(DeleteShapes(self.selected_indices))

    def _add_block(self, shapes, at: int, label: str) -> None:
        """Insert `shapes` at `at` and select them all (a duplicated or pasted group)."""
        self.push(AddShapes(shapes, at, label))
        if len(shapes) > 1 and self.selection == at + len(shapes) - 1:
            self.extra = set(range(at, at + len(shapes) - 1))

    def duplicate_selected(self) -> None:
        group = self.selected_indices
        if group:
            copies = [self.scene.shapes[i].copy(position=(self.scene.shapes[i].position[0] + 0.5,
                                                          *self.scene.shapes[i].position[1:]))
                      for i in group]
            self._add_block(copies, group[-1] + 1, "duplicate")

    def copy_selected(self) -> None:
        group = self.selected_indices
        if group:
            self.clipboard = [self.scene.shapes[i].copy() for i in group]
            self.status = (f"copied {self.selected.primitive.name}" if len(group) == 1
                           else f"copied {len(group)} shapes")

    def paste(self) -> None:
        if not self.clipboard:
            return
        at = (self.selected_indices[-1] + 1) if self.selection is not None else len(self.scene.shapes)
        self._add_block(self.clipboard, at, "paste")

    def move_selected(self, delta: int) -> None:
        if self.selection is None:
            return
        dst = self.selection + delta
        if 0 <= dst < len(self.scene.shapes):
            self.push(MoveShape(self.selection, dst))

    def edit_shape(self, i: int, /, key: str = "", continuous: bool = False, **changes) -> None:
        """Change fields of shape `i` (position, rotation, dims, hsv, op, blend, index...)."""
        self.end_preview()                   # `i` and `before` are the document's shape
        before = self.scene.shapes[i]
        after = before.copy(**changes)
        if after == before:
            return
        problem = values.shape_problem(after)
        if problem:
            # the file's rule: what the inspector keeps, Save and autosave can write
            self.status = f"not applied: {problem}"
            return
        self.push(EditShape(i, after, key=key or ",".join(sorted(changes)),
                            label=f"edit {','.join(sorted(changes))}"), continuous)

    def edit_shapes(self, after: dict, key: str = "", continuous: bool = False) -> None:
        """Replace several shapes in one undo step (a group transform); all or none."""
        self.end_preview()
        if all(s == self.scene.shapes[i] for i, s in after.items()):
            return
        for i, s in after.items():
            problem = values.shape_problem(s)
            if problem:
                self.status = f"not applied: shape {i}: {problem}"
                return
        # the whole group, changed or not: a drag's steps merge under one key and one before
        self.push(EditShapes(after, key=key, label=f"edit {len(after)} shapes"), continuous)

    def set_dim(self, index: int, slot: int, value: float, continuous: bool = False) -> None:
        dims = list(self.scene.shapes[index].dims)
        dims[slot] = float(value)
        self.edit_shape(index, key=f"dim{slot}", continuous=continuous, dims=tuple(dims))

    def change_primitive(self, index: int, new_index: int) -> None:
        """Switch shape `index` to another primitive, keeping dimensions whose labels match."""
        s = self.scene.shapes[index]
        self.edit_shape(index, key="index", index=new_index,
                        dims=tuple(carry_dims(s.index, s.dims, new_index)))

    def toggle_visible(self, index: int) -> None:
        self.edit_shape(index, key="visible", visible=not self.scene.shapes[index].visible)

    def edit_settings(self, field_name: str, key: str = "", continuous: bool = False, **changes) -> None:
        before = getattr(self.scene, field_name)
        after = replace(before, **changes)
        problem = values.settings_problem(field_name, after)
        if problem:
            self.status = f"not applied: {problem}"
            return
        if after != before:
            self.push(EditSettings(field_name, after, key=key or ",".join(sorted(changes))), continuous)

    def end_drag(self) -> None:
        self.history.seal()

    # --- live preview (image to model) -------------------------------------------------------
    def show_preview(self, shapes) -> None:
        """Show `shapes` in place of the document's, outside the history: a running fit's best
        so far. Undo, save and autosave keep seeing the document (``document``)."""
        if self.preview_before is None:
            self.preview_before = (list(self.scene.shapes), self.selection)
        self.scene.shapes[:] = [s.copy() for s in shapes]
        self.selection = None
        self.extra = set()
        self.revision += 1

    def end_preview(self) -> None:
        """Put the document's own shapes back (no-op without a preview)."""
        if self.preview_before is None:
            return
        self.scene.shapes[:], self.selection = self.preview_before
        self.preview_before = None
        self.revision += 1

    @property
    def document(self) -> Scene:
        """The scene as its file holds it: without a live preview's shapes."""
        if self.preview_before is None:
            return self.scene
        return replace(self.scene, shapes=list(self.preview_before[0]))

    # --- files ------------------------------------------------------------------------------
    @property
    def dirty(self) -> bool:
        return self.history.position() != self.saved_position

    @property
    def title(self) -> str:
        name = self.path.name if self.path else "untitled"
        return f"{'*' if self.dirty else ''}{name} - SDFNet Studio"

    def replace_scene(self, scene: Scene, path: Optional[Path]) -> None:
        """New or open: a fresh document; history starts over. What belonged to the previous
        document goes with it: a running image-to-model job (its result would land in this
        one), its preview, and the input picture and confidence banner beside the viewport."""
        if self.image_run is not None:
            self.image_run.job.cancel()
            self.image_run = None
        self.preview_before = None
        self.image_overlay = None
        self.scene = scene
        self.path = Path(path) if path else None
        self.history.clear()
        self.saved_position = self.autosaved_position = 0
        self.selection = 0 if scene.shapes else None
        self.extra = set()
        self.view.camera = copy.deepcopy(scene.camera)
        self.images, self.image = [], None
        self.revision += 1

    def new(self) -> None:
        self.replace_scene(default_scene(), None)
        self.status = "new scene"

    def open(self, path, image=None) -> bool:
        """Open a CSV; for a file of many images, `image` (name or position) picks one."""
        try:
            scene, names = files.load_document(path, image)
        except (SceneError, OSError) as e:
            self.error = f"Could not open {path}:\n{e}"
            return False
        self.replace_scene(scene, Path(path))
        self.images = names
        self.image = scene.name if scene.name in names else names[0]
        files.add_recent(self.state_dir, Path(path))
        where = f" (image {self.image}, {names.index(self.image) + 1} of {len(names)})" \
            if len(names) > 1 else ""
        self.status = f"opened {path}{where}"
        return True

    def open_image(self, image) -> bool:
        """Switch to another image of the open multi-image file (the caller guards unsaved edits)."""
        if self.path is None:
            return False
        return self.open(self.path, image)

    def save(self, path=None) -> bool:
        target = Path(path) if path else self.path
        if target is None:
            self.error = "No file name: use Save as"
            return False
        same_file = self.path is not None and target.resolve() == self.path.resolve()
        # Saving back into the file it came from keeps that file's other images (a dataset CSV,
        # also after a crash recovery, which knows the path but not the image list).
        keep_others = (self.image or self.scene.name) if same_file else None
        try:
            files.save(target, self.document, replace_image=keep_others)
        except (SceneError, OSError) as e:
            self.error = f"Could not save {target}:\n{e}"
            return False
        if not same_file:
            self.images, self.image = [], None
        elif self.image is not None and self.scene.name:
            self.images = [self.scene.name if n == self.image else n for n in self.images]
            self.image = self.scene.name
        self.path = target
        self.saved_position = self.history.position()
        files.add_recent(self.state_dir, target)
        files.clear_recovery(self.state_dir)
        self.status = f"saved {target}"
        return True

    def recent(self) -> list[Path]:
        return files.recent(self.state_dir)

    # --- autosave and recovery -------------------------------------------------------------
    def autosave_due(self, now: Optional[float] = None) -> bool:
        now = time.monotonic() if now is None else now
        return (self.history.position() != self.autosaved_position
                and now - self.last_autosave >= self.AUTOSAVE_SECONDS)

    def autosave(self, now: Optional[float] = None) -> None:
        """Write the recovery file (the scene as CSV plus which file it belongs to)."""
        self.last_autosave = time.monotonic() if now is None else now
        try:
            if self.dirty:
                files.write_recovery(self.state_dir, self.document, self.path)
            else:
                files.clear_recovery(self.state_dir)
        except (SceneError, OSError) as e:
            self.status = f"autosave failed: {e}"
            return
        self.autosaved_position = self.history.position()

    def check_recovery(self) -> None:
        if files.recovery_path(self.state_dir).exists():
            self.recovery_offer = files.recovery_path(self.state_dir)

    def restore_recovery(self) -> None:
        try:
            scene, original = files.read_recovery(self.state_dir)
        except (SceneError, OSError) as e:
            self.error = f"Could not restore the recovery file: {e}"
            self.recovery_offer = None
            return
        self.replace_scene(scene, original)
        # restored work is unsaved work: mark dirty until the user saves it
        self.saved_position = -1
        self.recovery_offer = None
        self.status = "restored unsaved work from the recovery file"

    def discard_recovery(self) -> None:
        files.clear_recovery(self.state_dir)
        self.recovery_offer = None

    # --- quitting ---------------------------------------------------------------------------
    def request_quit(self) -> bool:
        """True when the window may close now; otherwise the unsaved-changes guard shows."""
        if self.dirty:
            self.confirm_quit = True
            self.pending_action = None
            return False
        self.quit_requested = True
        return True

    def quit_without_saving(self) -> None:
        files.clear_recovery(self.state_dir)
        self.quit_requested = True


def carry_dims(old_index: int, old_dims, new_index: int) -> list[float]:
    """Dimensions for a primitive switch: same-label slots keep their value (clamped)."""
    old = {s.label: old_dims[s.index] for s in prims.get(old_index).slots}
    dims = [0.0] * 12
    for s in prims.get(new_index).slots:
        v = old.get(s.label, s.default)
        dims[s.index] = min(max(float(v), s.lo), s.hi)
    return dims


def default_scene() -> Scene:
    """What File > New shows: a sphere on a box, so there is something to click."""
    box = prims.BY_NAME.get("box")
    shapes = [Shape.of(2, slots={"a": 1.5}, position=(0.0, 1.0, 0.0), hsv=(0.58, 0.6, 0.9))]
    if box is not None:
        shapes.insert(0, Shape.of(box.index, position=(0.0, -1.0, 0.0), hsv=(0.08, 0.5, 0.9)))
    return Scene(shapes=shapes, name="untitled.png")


OP_CHOICES = (Op.UNION, Op.INTERSECT, Op.SUBTRACT)
