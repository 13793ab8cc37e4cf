"""Where a command's products go, checked before the work starts.

A render, a prediction or a mesh that fails only when it is written wastes the work and used to
name a temporary file in its message (issue 13 item 16); a product written under the wrong
extension misleads whoever opens it (item 12); names from a CSV can clash or point outside the
output folder (item 1). As everywhere in the CLI, a wrong argument (an extension, clashing names)
is a SceneError (exit 2) and a place that cannot be written an OSError (exit 1), each with a
one-line message that names the path the user gave.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path, PurePosixPath

from .scene import SceneError

# extension -> PIL format of a colour picture; what a name ends with is what its bytes are
IMAGE_FORMATS = {".png": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG", ".bmp": "BMP",
                 ".tif": "TIFF", ".tiff": "TIFF"}


def check_output(path, what: str = "output", suffixes: tuple[str, ...] | None = None) -> Path:
    """`path` as a Path if a file can be written there: not a folder, its folder existing and
    writable (tried by creating and removing a file, so /proc or a read-only mount is caught),
    its extension one of `suffixes` when given (case-insensitive)."""
    text = str(path)
    p = Path(path)
    if text.endswith(("/", os.sep)) or p.is_dir():
        raise IsADirectoryError(f"{what} {text} is a folder; give a file name")
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise SceneError(f"{what} {text}: the name must end in {' or '.join(suffixes)} "
                         f"(the extension says what the file holds)")
    check_folder(p.parent, what, create=False)
    return p


def check_folder(folder, what: str = "output", create: bool = True) -> Path:
    """`folder` (made when `create`) if files can be written in it, else an OSError."""
    folder = Path(folder) if str(folder) else Path(".")
    if create:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise type(e)(f"cannot make the {what} folder {folder}: {e.strerror}") from None
    if not folder.is_dir():
        if not folder.exists():
            raise FileNotFoundError(f"{what} folder {folder} does not exist")
        raise NotADirectoryError(f"{what} folder {folder} is not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=".sdfnet-write-check.", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise PermissionError(f"cannot write in the {what} folder {folder}: {e.strerror}") from None
    return folder


def check_future_folder(folder, what: str = "output") -> Path:
    """`folder` if it exists and can be written, or if it can be made later: its nearest
    existing ancestor is a writable folder. Nothing is created, so a command refused after
    this check (a bad row of its CSV) leaves no empty folder behind."""
    folder = Path(folder) if str(folder) else Path(".")
    if folder.exists():
        return check_folder(folder, what, create=False)
    ancestor = folder.absolute().parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise NotADirectoryError(f"cannot make the {what} folder {folder}: {ancestor} is a file")
    check_folder(ancestor, what, create=False)
    return folder


def image_format(path, what: str = "output") -> str:
    """The PIL format the name's extension asks for (checked as check_output does)."""
    check_output(path, what, tuple(IMAGE_FORMATS))
    return IMAGE_FORMATS[Path(path).suffix.lower()]


def image_outputs(names, folder, suffix: str = ".png") -> dict[str, Path]:
    """One output path per image name, under `folder`, the CSV's folders kept ('a/x.png' and
    'b/x.png' stay two files) and the extension replaced by `suffix`. Refused at once: a name
    that leaves the folder ('..', an absolute path), a hidden or empty one ('.', '.x'), and two
    names that would land on one file (also when they differ only in case, which folds together
    on macOS and Windows disks)."""
    out, taken, bad = {}, {}, []
    for name in names:
        parts = PurePosixPath(name).parts
        if not parts:
            bad.append(f"'{name}' (not a file name)")
            continue
        if PurePosixPath(name).is_absolute() or ".." in parts:
            bad.append(f"'{name}' (outside the output folder)")
            continue
        if any(part.startswith(".") for part in parts):
            bad.append(f"'{name}' (would be hidden)")
            continue
        rel = PurePosixPath(*parts).with_suffix(suffix) if PurePosixPath(name).suffix \
            else PurePosixPath(*parts[:-1], parts[-1] + suffix)
        key = str(rel).casefold()
        if key in taken:
            bad.append(f"'{taken[key]}' and '{name}' (both {rel})")
            continue
        taken[key] = name
        out[name] = Path(folder, *rel.parts)
    if bad:
        shown = "; ".join(bad[:4]) + (f"; and {len(bad) - 4} more" if len(bad) > 4 else "")
        raise SceneError(f"cannot name the output of every image: {shown}. Rename them in the CSV")
    return out
