"""Every edit of the scene is a command object: undo, redo, autosave and tests build on them.

A command changes ``state.scene`` in ``apply`` and puts it back in ``revert``. ``History``
keeps the undo and redo stacks. A continuous edit (a slider or gizmo drag) pushes one command
per frame with the same ``merge_key``; while the drag is open those fold into the first one,
so the whole drag is one undo step. ``History.seal()`` (called when no widget is active)
closes the open step.
"""
from __future__ import annotations

import itertools
from dataclasses import replace
from typing import TYPE_CHECKING, Optional, Sequence

from sdfcore.scene import Shape

if TYPE_CHECKING:                       # pragma: no cover
    from .state import EditorState

_serial = itertools.count(1)


class Command:
    label = "edit"
    merge_key: Optional[str] = None

    def __init__(self):
        self.serial = next(_serial)       # identifies the history position for "saved?" checks

    def apply(self, state: "EditorState") -> None:
        raise NotImplementedError

    def revert(self, state: "EditorState") -> None:
        raise NotImplementedError

    def absorb(self, later: "Command") -> bool:
        """Fold a later command of the same drag into this one; False when they do not merge."""
        return False


class AddShapes(Command):
    """Insert shapes at a position (add, duplicate, paste); selects the last one inserted."""

    def __init__(self, shapes: Sequence[Shape], at: int, label: str = "add shape"):
        super().__init__()
        self.shapes, self.at, self.label = [s.copy() for s in shapes], at, label
        self._selection_before: Optional[int] = None

    def apply(self, state):
        self._selection_before = state.selection
        for k, s in enumerate(self.shapes):
            state.scene.shapes.insert(self.at + k, s.copy())
        state.selection = self.at + len(self.shapes) - 1

    def revert(self, state):
        del state.scene.shapes[self.at:self.at + len(self.shapes)]
        state.selection = self._selection_before


class DeleteShapes(Command):
    label = "delete"

    def __init__(self, indices: Sequence[int]):
        super().__init__()
        self.indices = sorted(set(indices))
        self._removed: list[tuple[int, Shape]] = []
        self._selection_before: Optional[int] = None

    def apply(self, state):
        self._selection_before = state.selection
        self._removed = [(i, state.scene.shapes[i]) for i in self.indices]
        for i in reversed(self.indices):
            del state.scene.shapes[i]
        n = len(state.scene.shapes)
        state.selection = min(self.indices[0], n - 1) if n else None

    def revert(self, state):
        for i, s in self._removed:
            state.scene.shapes.insert(i, s)
        state.selection = self._selection_before


class MoveShape(Command):
    """Reorder: order is the combination order, so this changes the result."""
    label = "reorder"

    def __init__(self, src: int, dst: int):
        super().__init__()
        self.src, self.dst = src, dst

    def apply(self, state):
        s = state.scene.shapes.pop(self.src)
        state.scene.shapes.insert(self.dst, s)
        state.selection = self.dst

    def revert(self, state):
        s = state.scene.shapes.pop(self.dst)
        state.scene.shapes.insert(self.src, s)
        state.selection = self.src


class ReplaceShapes(Command):
    """All shapes at once (image to model); undo brings the previous scene back."""

    def __init__(self, shapes: Sequence[Shape], label: str = "replace shapes"):
        super().__init__()
        self.shapes, self.label = [s.copy() for s in shapes], label
        self._before: list[Shape] = []
        self._selection_before: Optional[int] = None

    def apply(self, state):
        self._before, self._selection_before = list(state.scene.shapes), state.selection
        state.scene.shapes[:] = [s.copy() for s in self.shapes]
        state.selection = 0 if self.shapes else None

    def revert(self, state):
        state.scene.shapes[:] = self._before
        state.selection = self._selection_before


class EditShape(Command):
    """Replace one shape by an edited copy; same-key edits during one drag merge."""

    def __init__(self, index: int, after: Shape, key: str = "", label: str = "edit shape"):
        super().__init__()
        self.index, self.after, self.label = index, after.copy(), label
        self.merge_key = f"shape{index}:{key}" if key else None
        self.before: Optional[Shape] = None

    def apply(self, state):
        if self.before is None:
            self.before = state.scene.shapes[self.index]
        state.scene.shapes[self.index] = self.after.copy()

    def revert(self, state):
        state.scene.shapes[self.index] = self.before

    def absorb(self, later):
        if isinstance(later, EditShape) and later.merge_key == self.merge_key:
            self.after = later.after
            return True
        return False


class EditShapes(Command):
    """Replace several shapes at once (a group transform); same-key edits during one drag merge."""

    def __init__(self, after: dict[int, Shape], key: str = "", label: str = "edit shapes"):
        super().__init__()
        self.after, self.label = {i: s.copy() for i, s in after.items()}, label
        self.merge_key = f"shapes{sorted(after)}:{key}" if key else None
        self.before: Optional[dict[int, Shape]] = None

    def apply(self, state):
        if self.before is None:
            self.before = {i: state.scene.shapes[i] for i in self.after}
        for i, s in self.after.items():
            state.scene.shapes[i] = s.copy()

    def revert(self, state):
        for i, s in self.before.items():
            state.scene.shapes[i] = s

    def absorb(self, later):
        if isinstance(later, EditShapes) and later.merge_key == self.merge_key:
            self.after = later.after
            return True
        return False


class EditSettings(Command):
    """Render settings, light or the scene's camera; dataclass snapshots before and after."""

    def __init__(self, field: str, after, key: str = "", label: str = "render settings"):
        super().__init__()
        if field not in ("settings", "light", "camera"):
            raise ValueError(f"EditSettings: unknown field {field!r}")
        self.field, self.after, self.label = field, replace(after), label
        self.merge_key = f"{field}:{key}" if key else None
        self.before = None

    def apply(self, state):
        if self.before is None:
            self.before = replace(getattr(state.scene, self.field))
        setattr(state.scene, self.field, replace(self.after))

    def revert(self, state):
        setattr(state.scene, self.field, replace(self.before))

    def absorb(self, later):
        if isinstance(later, EditSettings) and later.merge_key == self.merge_key:
            self.after = later.after
            return True
        return False


class History:
    def __init__(self, limit: int = 500):
        self.undo_stack: list[Command] = []
        self.redo_stack: list[Command] = []
        self.limit = limit
        self._open = False              # the top command may still absorb same-key edits

    def push(self, state: "EditorState", cmd: Command, continuous: bool = False) -> None:
        top = self.undo_stack[-1] if self.undo_stack else None
        if (continuous and self._open and top is not None and cmd.merge_key is not None
                and top.merge_key == cmd.merge_key and top.absorb(cmd)):
            top.apply(state)
        else:
            cmd.apply(state)
            self.undo_stack.append(cmd)
            del self.undo_stack[:-self.limit]
        self.redo_stack.clear()
        self._open = continuous

    def seal(self) -> None:
        self._open = False

    def undo(self, state: "EditorState") -> Optional[Command]:
        self.seal()
        if not self.undo_stack:
            return None
        cmd = self.undo_stack.pop()
        cmd.revert(state)
        self.redo_stack.append(cmd)
        return cmd

    def redo(self, state: "EditorState") -> Optional[Command]:
        self.seal()
        if not self.redo_stack:
            return None
        cmd = self.redo_stack.pop()
        cmd.apply(state)
        self.undo_stack.append(cmd)
        return cmd

    def position(self) -> int:
        """The serial of the newest applied command (0 when none): equal positions, equal scenes."""
        return self.undo_stack[-1].serial if self.undo_stack else 0

    def clear(self) -> None:
        self.undo_stack.clear()
        self.redo_stack.clear()
        self._open = False
