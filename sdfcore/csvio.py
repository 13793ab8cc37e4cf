"""The original SDFNet CSV (paper 2, Table 1), read and written exactly.

One row per shape; rows sharing a ``filename`` form one image's scene, in row order (order is
the combination order). Columns, in this order::

    filename,shape,operation,a,b,c,d,e,f,g,h,i,j,k,l,hue,sat,val,rot_x,rot_y,rot_z,pos_x,pos_y,pos_z

plus optional columns this project adds: ``blend`` (absent means 0), camera
``cam_x,cam_y,cam_z,cam_tx,cam_ty,cam_tz,cam_fov`` (absent means the default camera) and
``visible`` (absent means 1). Operation 2 is the usual subtract; ``legacy_subtract=True``
reads 2 as the original's reversed subtract (new shape minus everything before it), which
this format otherwise stores as operation 3. Numbers are written in Python's shortest
round-trip form, so read(write(x)) == x exactly.
"""
from __future__ import annotations

import csv
import io
import math
import re
import warnings
from contextlib import contextmanager
from pathlib import Path

from . import primitives as prims
from .io_utils import atomic_write_text
from .scene import Camera, Op, Scene, SceneError, Shape, validate_camera, validate_shape

COLUMNS = ("filename", "shape", "operation", *prims.SLOT_KEYS, "hue", "sat", "val",
           "rot_x", "rot_y", "rot_z", "pos_x", "pos_y", "pos_z")
CAMERA_COLUMNS = ("cam_x", "cam_y", "cam_z", "cam_tx", "cam_ty", "cam_tz", "cam_fov")
OPTIONAL_COLUMNS = ("blend", *CAMERA_COLUMNS, "visible")


def _fmt(v: float) -> str:
    v = float(v)
    if v.is_integer() and abs(v) < 1e15:
        return str(int(v))
    return repr(v)


# The format's numbers are ASCII decimals. float() alone also takes '1_0' (as 10), Arabic-Indic
# and full-width digits, 'infinity' and surrounding Unicode spaces (issue 13 item 15).
_DECIMAL = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)
_NON_FINITE = {"nan", "inf", "infinity"}


def _number(text: str, row: int, column: str) -> float:
    t = text.strip(" \t")
    if not _DECIMAL.fullmatch(t):
        if t.lstrip("+-").lower() in _NON_FINITE:
            raise SceneError(f"'{text}' is not a finite number", row, column)
        raise SceneError(f"'{text}' is not a number (ASCII decimals like 1.5 or -2e-3)", row, column)
    v = float(t)
    if not math.isfinite(v):
        raise SceneError(f"'{text}' is not a finite number", row, column)
    return v


def _integer(text: str, row: int, column: str) -> int:
    v = _number(text, row, column)
    if not v.is_integer():
        raise SceneError(f"'{text}' is not a whole number", row, column)
    return int(v)


def _reader(lines, source: str):
    """Non-blank rows as lists of strings, read lazily. `lines` must come from a universal-newline
    stream, so old Mac files (CR only) read like any other (issue 13 item 11)."""
    rows = csv.reader(lines, skipinitialspace=True, strict=True)
    try:
        for r in rows:
            if r:
                yield r
    except csv.Error as e:
        raise SceneError(f"{source} is malformed: {e}") from None
    except UnicodeDecodeError:
        raise SceneError(f"{source} is not UTF-8 text (is it a CSV file?)") from None


class _Layout:
    """Where each column sits in a row, from the header; checks what a header must hold."""

    def __init__(self, header: list[str], source: str):
        header = [c.strip() for c in header]
        doubled = sorted({c for c in header if header.count(c) > 1})
        if doubled:
            raise SceneError(f"{source} repeats column(s) {', '.join(doubled)}")
        missing = [c for c in COLUMNS if c not in header]
        if missing:
            raise SceneError(f"{source} lacks column(s) {', '.join(missing)}; expected the header "
                             f"{','.join(COLUMNS)}")
        unknown = [c for c in header if c not in COLUMNS and c not in OPTIONAL_COLUMNS]
        if unknown:
            warnings.warn(f"{source}: ignoring unknown column(s) {', '.join(unknown)}")
        has_cam = [c for c in CAMERA_COLUMNS if c in header]
        if has_cam and len(has_cam) != len(CAMERA_COLUMNS):
            raise SceneError(f"{source}: camera columns must all be present "
                             f"({','.join(CAMERA_COLUMNS)}), found only {','.join(has_cam)}")
        self.source, self.width = source, len(header)
        self.at = {c: k for k, c in enumerate(header)}
        self.has_cam = bool(has_cam)
        self.name_at = self.at["filename"]

    def fields(self, r: list[str], row: int) -> list[str]:
        """The row padded to the header's width (a short row's missing fields read as empty and
        are reported as 'not a number'); a long row is an error."""
        if len(r) > self.width:
            raise SceneError(f"{self.source} is malformed: row {row} has {len(r)} fields, "
                             f"the header {self.width}")
        return r + [""] * (self.width - len(r))

    def name(self, r: list[str], row: int) -> str:
        name = (r[self.name_at] if self.name_at < len(r) else "").strip()
        if not name:
            raise SceneError("filename is empty", row, "filename")
        bad = next((ch for ch in name if ord(ch) < 32 or ord(ch) == 127), None)
        if bad is not None:     # a NUL cannot be in a path; the rest break a terminal's line
            raise SceneError(f"filename holds the control character {bad!r}", row, "filename")
        return name

    def shape(self, r: list[str], row: int, legacy_subtract: bool) -> Shape:
        at = self.at
        index = _integer(r[at["shape"]], row, "shape")
        if index not in prims.BY_INDEX:
            raise SceneError(f"unknown shape index {index}; known indices are "
                             f"{min(prims.BY_INDEX)}..{max(prims.BY_INDEX)} "
                             "(see `sdfnet primitives`)", row, "shape")
        op = _integer(r[at["operation"]], row, "operation")
        if op not in (0, 1, 2, 3):
            raise SceneError(f"unknown operation {op}; allowed 0 (union), 1 (intersect), "
                             "2 (subtract), 3 (legacy reversed subtract)", row, "operation")
        if op == 2 and legacy_subtract:
            op = 3
        num = {c: _number(r[at[c]], row, c) for c in COLUMNS[3:]}
        text = r[at["blend"]] if "blend" in at else ""
        blend = _number(text, row, "blend") if text != "" else 0.0
        visible = True
        if "visible" in at and r[at["visible"]] != "":
            visible = bool(_integer(r[at["visible"]], row, "visible"))
        shape = Shape(index=index, op=Op(op), blend=blend,
                      position=(num["pos_x"], num["pos_y"], num["pos_z"]),
                      rotation=(num["rot_x"], num["rot_y"], num["rot_z"]),
                      dims=tuple(num[k] for k in prims.SLOT_KEYS),
                      hsv=(num["hue"], num["sat"], num["val"]), visible=visible)
        validate_shape(shape, row)
        return shape

    def camera(self, r: list[str], row: int) -> Camera | None:
        if not self.has_cam:
            return None
        c = [_number(r[self.at[k]], row, k) for k in CAMERA_COLUMNS]
        camera = Camera(position=tuple(c[0:3]), target=tuple(c[3:6]), fov_y=c[6])
        validate_camera(camera, row)
        return camera


def _open(lines, source: str):
    """(layout, numbered rows) of a table; rows are numbered from 1 (the header is row 0)."""
    rows = _reader(lines, source)
    header = next(rows, None)
    if header is None:
        raise SceneError(f"{source} is empty")
    layout = _Layout(header, source)
    return layout, enumerate(rows, start=1)


def _collect(lines, source: str, legacy_subtract: bool, wanted=None, max_rows=None):
    """(scenes, names): scenes by filename, in order of first appearance. `wanted(name, ordinal)` (ordinal: the
    image's 0-based position) says whether an image's rows become shapes: the others are only
    split into fields, so picking one image of a big file builds only its shapes (item 2)."""
    layout, rows = _open(lines, source)
    scenes: dict[str, Scene] = {}
    seen: dict[str, bool] = {}
    any_row = False
    for row, r in rows:
        any_row = True
        r = layout.fields(r, row)
        name = layout.name(r, row)
        keep = seen.get(name)
        if keep is None:
            keep = seen[name] = wanted is None or wanted(name, len(seen))
        if not keep:
            continue
        shape = layout.shape(r, row, legacy_subtract)
        scene = scenes.get(name)
        if scene is None:
            scene = scenes[name] = Scene(name=name)
            camera = layout.camera(r, row)
            if camera is not None:
                scene.camera = camera
        scene.shapes.append(shape)
        if max_rows is not None and len(scene.shapes) > max_rows:
            raise SceneError(f"image '{name}' has more than {max_rows} rows; "
                             f"the renderer draws at most {max_rows} shapes")
    if not any_row:
        raise SceneError(f"{source} has a header but no rows")
    return scenes, list(seen)


def parse(text: str, legacy_subtract: bool = False, source: str = "CSV") -> dict[str, Scene]:
    """Scenes by filename from CSV text. Rows are numbered from 1 (the header is row 0)."""
    if not text.strip():
        raise SceneError(f"{source} is empty")
    return _collect(io.StringIO(text, newline=None), source, legacy_subtract)[0]


@contextmanager
def _lines(path):
    """The file's text lines, streamed (universal newlines, a BOM dropped)."""
    path = Path(path)
    try:
        f = open(path, encoding="utf-8-sig", newline=None)
    except FileNotFoundError:
        raise SceneError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise SceneError(f"{path} is a folder, not a CSV file") from None
    with f:
        yield f


def read_scenes(path, legacy_subtract: bool = False) -> dict[str, Scene]:
    with _lines(path) as f:
        return _collect(f, str(path), legacy_subtract)[0]


def read_scene(path, image: str | int | None = None, legacy_subtract: bool = False,
               max_rows: int | None = None) -> Scene:
    """One image's scene: by filename, by position, or the only/first one when `image` is None
    (as `pick` selects). Streams the file and builds only the candidates' shapes: the image so
    named and, for a digit string, the image at that position (a name wins, as in pick).
    `max_rows`: refuse an image of more rows as soon as its next row is read (the renderer's
    limit, so 100,000 rows are refused without building them)."""
    key = None if image is None else str(image)
    k = int(key) if key is not None and key.isdigit() else (0 if key is None else None)

    def wanted(name: str, ordinal: int) -> bool:
        return ordinal == k or (key is not None and name == key and not isinstance(image, int))
    with _lines(path) as f:
        scenes, names = _collect(f, str(path), legacy_subtract, wanted, max_rows)
    if key is not None and not isinstance(image, int) and key in scenes:
        return scenes[key]
    if k is not None and k < len(names):
        return scenes[names[k]]
    return pick(dict.fromkeys(names), image, path)      # raises the usual message


def scan(path, legacy_subtract: bool = False, max_rows: int | None = None) -> dict[str, int]:
    """Rows per image, in order of first appearance, every row parsed and checked but nothing
    kept: a whole file is refused before any work on it starts, in memory of its names alone.
    `max_rows`: as read_scene's, for every image."""
    counts: dict[str, int] = {}
    with _lines(path) as f:
        layout, rows = _open(f, str(path))
        for row, r in rows:
            r = layout.fields(r, row)
            name = layout.name(r, row)
            layout.shape(r, row, legacy_subtract)
            if name not in counts:
                layout.camera(r, row)
            counts[name] = counts.get(name, 0) + 1
            if max_rows is not None and counts[name] > max_rows:
                raise SceneError(f"image '{name}' has more than {max_rows} rows; "
                                 f"the renderer draws at most {max_rows} shapes")
    if not counts:
        raise SceneError(f"{path} has a header but no rows")
    return counts


def iter_scenes(path, counts: dict[str, int], legacy_subtract: bool = False):
    """(name, scene) of every image of a file `scan` counted, each as soon as its last row is
    read: memory holds the images still open (one, where a file keeps an image's rows together)."""
    left = dict(counts)
    open_scenes: dict[str, Scene] = {}
    with _lines(path) as f:
        layout, rows = _open(f, str(path))
        for row, r in rows:
            r = layout.fields(r, row)
            name = layout.name(r, row)
            scene = open_scenes.get(name)
            if scene is None:
                scene = open_scenes[name] = Scene(name=name)
                scene.camera = layout.camera(r, row) or scene.camera
            scene.shapes.append(layout.shape(r, row, legacy_subtract))
            left[name] -= 1
            if not left[name]:
                yield name, open_scenes.pop(name)
    if open_scenes:
        raise SceneError(f"{path} changed while it was read")


def pick(scenes: dict[str, Scene], image: str | int | None, source) -> Scene:
    """`image` of `scenes` (read from `source`), as ``read_scene`` selects it."""
    if image is None:
        return next(iter(scenes.values()))
    if isinstance(image, int) or (isinstance(image, str) and image.isdigit() and image not in scenes):
        k = int(image)
        if not 0 <= k < len(scenes):
            raise SceneError(f"{source} holds {len(scenes)} image(s); index {k} is out of range")
        return list(scenes.values())[k]
    if image not in scenes:
        raise SceneError(f"{source} has no image '{image}'; it has {', '.join(list(scenes)[:5])}"
                         + (" ..." if len(scenes) > 5 else ""))
    return scenes[image]


def format_scenes(scenes: dict[str, Scene], include_camera: bool | None = None,
                  legacy_subtract: bool = False) -> str:
    all_shapes = [s for sc in scenes.values() for s in sc.shapes]
    if include_camera is None:
        include_camera = any(sc.camera != Camera() for sc in scenes.values())
    with_visible = any(not s.visible for s in all_shapes)
    columns = list(COLUMNS) + ["blend"] + (list(CAMERA_COLUMNS) if include_camera else []) \
        + (["visible"] if with_visible else [])
    rows = []
    for name, sc in scenes.items():
        for s in sc.shapes:
            op = int(s.op)
            if legacy_subtract and op == Op.SUBTRACT_REVERSED:
                op = 2
            elif legacy_subtract and op == Op.SUBTRACT:
                raise SceneError("a scene with the usual subtract cannot be written in the "
                                 "original's reversed-subtract convention")
            r = [name, str(s.index), str(op), *(_fmt(v) for v in s.dims),
                 *(_fmt(v) for v in s.hsv), *(_fmt(v) for v in s.rotation),
                 *(_fmt(v) for v in s.position), _fmt(s.blend)]
            if include_camera:
                c = sc.camera
                r += [*(_fmt(v) for v in c.position), *(_fmt(v) for v in c.target), _fmt(c.fov_y)]
            if with_visible:
                r.append("1" if s.visible else "0")
            rows.append(r)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(columns)
    writer.writerows(rows)
    return out.getvalue()


def write_scenes(path, scenes: dict[str, Scene], include_camera: bool | None = None,
                 legacy_subtract: bool = False) -> None:
    """Write atomically: the old file stays whole if anything fails (a full disk included)."""
    for sc in scenes.values():
        sc.validate()
    atomic_write_text(path, format_scenes(scenes, include_camera, legacy_subtract))


def write_scene(path, scene: Scene, filename: str | None = None, **kw) -> None:
    write_scenes(path, {filename or scene.name or Path(path).with_suffix(".png").name: scene}, **kw)
