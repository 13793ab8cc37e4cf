"""Atomic file writes: a save either lands whole or leaves the old file untouched."""
from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(path: str | os.PathLike, label: str | None = None):
    """Yield a temporary path beside `path`; on success it replaces `path` in one rename.

    A full disk or any exception leaves the destination as it was and removes the temporary.
    With a label the temporary says what it is and whose: ``.NAME.LABEL-PID-XXXX.partial``
    (a process killed mid-write leaves it; the writer that owns the label can find and remove
    it, see mesh.writers.remove_stale_temporaries).
    """
    path = Path(path)
    if not path.parent.exists():
        raise FileNotFoundError(f"folder {path.parent} does not exist")
    if label:
        prefix, suffix = f".{path.name}.{label}-{os.getpid()}-", ".partial"
    else:
        prefix, suffix = f".{path.name}.", ".tmp" + path.suffix
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=path.parent)
    os.close(fd)
    # mkstemp makes the file private; a saved file should get the permissions a plain open() gives
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        yield Path(tmp)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write_text(path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def atomic_write_bytes(path, data: bytes) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def save_png(path, rgb, format: str = "PNG") -> None:
    """An image array saved whole (`format`: a PIL format name, the one the name's extension
    says: sdfcore.outputs.image_format)."""
    from PIL import Image
    with atomic_path(path) as tmp:
        Image.fromarray(rgb).save(tmp, format=format)
