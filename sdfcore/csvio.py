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
import warnings
from pathlib import Path

from . import primitives as prims
from .io_utils import atomic_write_text
from .scene import Camera, Op, Scene, SceneError, Shape, validate_shape

COLUMNS = ("filename", "shape", "operation", *prims.SLOT_KEYS, "hue", "sat", "val",
           "rot_x", "rot_y", "rot_z", "pos_x", "pos_y", "pos_z")
CAMERA_COLUMNS = ("cam_x", "cam_y", "cam_z", "cam_tx", "cam_ty", "cam_tz", "cam_fov")
OPTIONAL_COLUMNS = ("blend", *CAMERA_COLUMNS, "visible")


def _fmt(v: float) -> str:
    v = float(v)
    if v.is_integer() and abs(v) < 1e15:
        return str(int(v))
    return repr(v)


def _number(text: str, row: int, column: str) -> float:
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise SceneError(f"'{text}' is not a number", row, column) from None
    if not math.isfinite(v):
        raise SceneError(f"'{text}' is not a finite number", row, column)
    return v


def _integer(text: str, row: int, column: str) -> int:
    v = _number(text, row, column)
    if not v.is_integer():
        raise SceneError(f"'{text}' is not a whole number", row, column)
    return int(v)


def _table(text: str, source: str) -> tuple[list[str], list[dict[str, str]]]:
    """Header and rows as strings. The stdlib reader, not pandas: pandas alone took ~0.75 s of
    the editor's start-up. Blank lines are skipped; a short row reads its missing fields as
    empty (reported as 'not a number' by the caller); a long row is an error."""
    try:
        rows = [r for r in csv.reader(io.StringIO(text), skipinitialspace=True, strict=True) if r]
    except csv.Error as e:
        raise SceneError(f"{source} is malformed: {e}") from None
    header = [c.strip() for c in rows[0]]
    doubled = sorted({c for c in header if header.count(c) > 1})
    if doubled:
        raise SceneError(f"{source} repeats column(s) {', '.join(doubled)}")
    records = []
    for line, r in enumerate(rows[1:], start=1):
        if len(r) > len(header):
            raise SceneError(f"{source} is malformed: row {line} has {len(r)} fields, "
                             f"the header {len(header)}")
        records.append(dict(zip(header, r + [""] * (len(header) - len(r)))))
    return header, records


def parse(text: str, legacy_subtract: bool = False, source: str = "CSV") -> dict[str, Scene]:
    """Scenes by filename from CSV text. Rows are numbered from 1 (the header is row 0)."""
    if not text.strip():
        raise SceneError(f"{source} is empty")
    header, records = _table(text, source)
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise SceneError(f"{source} lacks column(s) {', '.join(missing)}; expected the header "
                         f"{','.join(COLUMNS)}")
    unknown = [c for c in header if c not in COLUMNS and c not in OPTIONAL_COLUMNS]
    if unknown:
        warnings.warn(f"{source}: ignoring unknown column(s) {', '.join(unknown)}")
    if not records:
        raise SceneError(f"{source} has a header but no rows")
    has_cam = [c for c in CAMERA_COLUMNS if c in header]
    if has_cam and len(has_cam) != len(CAMERA_COLUMNS):
        raise SceneError(f"{source}: camera columns must all be present "
                         f"({','.join(CAMERA_COLUMNS)}), found only {','.join(has_cam)}")

    scenes: dict[str, Scene] = {}
    for i, rec in enumerate(records):
        row = i + 1
        name = rec["filename"].strip()
        if not name:
            raise SceneError("filename is empty", row, "filename")
        index = _integer(rec["shape"], row, "shape")
        if index not in prims.BY_INDEX:
            raise SceneError(f"unknown shape index {index}; known indices are "
                             f"{min(prims.BY_INDEX)}..{max(prims.BY_INDEX)} "
                             "(see `sdfnet primitives`)", row, "shape")
        op = _integer(rec["operation"], row, "operation")
        if op not in (0, 1, 2, 3):
            raise SceneError(f"unknown operation {op}; allowed 0 (union), 1 (intersect), "
                             "2 (subtract), 3 (legacy reversed subtract)", row, "operation")
        if op == 2 and legacy_subtract:
            op = 3
        num = {c: _number(rec[c], row, c) for c in COLUMNS[3:]}
        blend = _number(rec["blend"], row, "blend") if "blend" in rec and rec["blend"] != "" else 0.0
        visible = True
        if "visible" in rec and rec["visible"] != "":
            visible = bool(_integer(rec["visible"], row, "visible"))
        shape = Shape(index=index, op=Op(op), blend=blend,
                      position=(num["pos_x"], num["pos_y"], num["pos_z"]),
                      rotation=(num["rot_x"], num["rot_y"], num["rot_z"]),
                      dims=tuple(num[k] for k in prims.SLOT_KEYS),
                      hsv=(num["hue"], num["sat"], num["val"]), visible=visible)
        validate_shape(shape, row)
        scene = scenes.get(name)
        if scene is None:
            scene = scenes[name] = Scene(name=name)
            if has_cam:
                c = [_number(rec[k], row, k) for k in CAMERA_COLUMNS]
                if not 1.0 <= c[6] < 179.0:
                    raise SceneError(f"field of view {c[6]} outside [1, 179)", row, "cam_fov")
                if math.dist(c[0:3], c[3:6]) < 1e-9:
                    raise SceneError("camera position equals its target", row, "cam_x")
                scene.camera = Camera(position=tuple(c[0:3]), target=tuple(c[3:6]), fov_y=c[6])
        scene.shapes.append(shape)
    return scenes


def read_scenes(path, legacy_subtract: bool = False) -> dict[str, Scene]:
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise SceneError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise SceneError(f"{path} is a folder, not a CSV file") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise SceneError(f"{path} is not UTF-8 text (is it a CSV file?)") from None
    return parse(text, legacy_subtract, source=str(path))


def read_scene(path, image: str | int | None = None, legacy_subtract: bool = False) -> Scene:
    """One image's scene: by filename, by position, or the only/first one when `image` is None."""
    return pick(read_scenes(path, legacy_subtract), image, path)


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
