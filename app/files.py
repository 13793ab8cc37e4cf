"""Scene files, recent files and the autosave recovery file.

The per-user state (recent files, recovery) lives in ``$SDFNET_STATE_DIR`` or
``~/.local/state/sdfnet``; tests point it at a temporary folder. Every write is atomic.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Optional

from sdfcore.io_utils import atomic_write_text
from sdfcore.scene import Scene, SceneError

RECENT_LIMIT = 10


def state_dir() -> Path:
    base = os.environ.get("SDFNET_STATE_DIR")
    path = Path(base) if base else Path.home() / ".local" / "state" / "sdfnet"
    return path


def load(path) -> Scene:
    return load_document(path)[0]


def load_document(path, image=None) -> tuple[Scene, list[str]]:
    """One image's scene and the names of every image the file holds (a dataset CSV holds many).

    `image` is a name from the CSV's filename column, a position, or None for the first."""
    from sdfcore import csvio
    scenes = csvio.read_scenes(path)
    if not scenes:
        raise SceneError(f"{path} holds no shapes")
    names = list(scenes)
    scene = csvio.pick(scenes, image, path)
    return scene.validate(), names


def save(path, scene: Scene, replace_image: Optional[str] = None) -> None:
    """Write `scene`; with `replace_image`, the file keeps its other images and only that one
    (a row group of a multi-image CSV) is replaced, in place and in order, atomically."""
    from sdfcore import csvio
    path = Path(path)
    if path.suffix.lower() != ".csv":
        raise SceneError(f"{path}: scenes are saved as .csv")
    name = scene.name or path.with_suffix(".png").name
    if replace_image is not None and path.exists():
        scenes = csvio.read_scenes(path)
        if replace_image in scenes and len(scenes) > 1:
            merged = {}
            for key, other in scenes.items():
                if key == replace_image:
                    merged[name] = scene
                elif key != name:
                    merged[key] = other
            csvio.write_scenes(path, merged)
            return
    csvio.write_scene(path, scene, filename=name)


def _ensure(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    return folder


# --- recent files --------------------------------------------------------------------------
def recent(folder: Path) -> list[Path]:
    try:
        items = json.loads((folder / "recent.json").read_text())
    except (OSError, ValueError):
        return []
    return [Path(p) for p in items if isinstance(p, str)]


def add_recent(folder: Path, path: Path) -> None:
    items = [str(Path(path).resolve())]
    items += [str(p) for p in recent(folder) if str(p) != items[0]]
    try:
        atomic_write_text(_ensure(folder) / "recent.json", json.dumps(items[:RECENT_LIMIT], indent=1))
    except OSError:
        pass                                  # a read-only home must not stop a save


# --- recovery ------------------------------------------------------------------------------
def recovery_path(folder: Path) -> Path:
    return folder / "recovery.csv"


def write_recovery(folder: Path, scene: Scene, original: Optional[Path]) -> None:
    save(_ensure(folder) / "recovery.csv", scene)
    atomic_write_text(folder / "recovery.json",
                      json.dumps({"original": str(original) if original else None, "pid": os.getpid()}))


def read_recovery(folder: Path) -> tuple[Scene, Optional[Path]]:
    scene = load(recovery_path(folder))
    try:
        meta = json.loads((folder / "recovery.json").read_text())
        original = Path(meta["original"]) if meta.get("original") else None
    except (OSError, ValueError, KeyError):
        original = None
    return scene, original


def clear_recovery(folder: Path) -> None:
    for name in ("recovery.csv", "recovery.json"):
        try:
            (folder / name).unlink()
        except FileNotFoundError:
            pass
