"""Files: meshes (OBJ, PLY, STL, GLB), a PLY point cloud, an occupancy grid.

Meshes are written from their arrays with numpy alone: trimesh's exporters wrote the same
files, but importing trimesh costs ~1 s of a whole ``sdfnet export`` here (more than meshing a
default-resolution example); trimesh stays what the tests read the files back with. Every write
is atomic (``io_utils.atomic_path``): a failed or cancelled export leaves the destination as it
was.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..io_utils import atomic_path

MESH_FORMATS = {".obj": "obj", ".ply": "ply", ".stl": "stl", ".glb": "glb"}


def mesh_format(path) -> str:
    """The trimesh file type for `path`, or ValueError naming the formats we write."""
    suffix = Path(path).suffix.lower()
    if suffix not in MESH_FORMATS:
        raise ValueError(f"unknown mesh format '{suffix or Path(path).name}' for {path}; "
                         f"use one of {', '.join(MESH_FORMATS)}")
    return MESH_FORMATS[suffix]


TEMP_LABEL = "sdfnet-export"    # in the name of every temporary an export writes
LEGACY_STALE_S = 600            # an unlabelled temporary (before the label) this old is stale


def remove_stale_temporaries(path) -> list[Path]:
    """Remove the temporaries earlier exports to `path` left (killed mid-write): labelled ones
    whose process is gone, and unlabelled ones of the old pattern (``.NAME.XXXX.tmp.EXT``)
    untouched for LEGACY_STALE_S. Returns what was removed."""
    import os
    import time
    path = Path(path)
    removed = []
    for tmp in path.parent.glob(f".{glob_escape(path.name)}.{TEMP_LABEL}-*.partial"):
        pid = tmp.name[len(path.name) + len(TEMP_LABEL) + 3:].split("-", 1)[0]
        if pid.isdigit() and not _alive(int(pid)):
            removed.append(tmp)
    for tmp in path.parent.glob(f".{glob_escape(path.name)}.*.tmp{glob_escape(path.suffix)}"):
        try:
            if time.time() - tmp.stat().st_mtime > LEGACY_STALE_S:
                removed.append(tmp)
        except OSError:
            pass
    for tmp in removed:
        try:
            os.unlink(tmp)
        except OSError:
            pass
    return removed


def glob_escape(name: str) -> str:
    import glob
    return glob.escape(name)


def _alive(pid: int) -> bool:
    import os
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:       # someone else's process: alive
        return True
    return True


def check_destination(path) -> Path:
    """Fail before any work if `path` cannot be written."""
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"{path} is a folder; give a file name such as {path}/mesh.obj")
    if not path.parent.exists():
        raise FileNotFoundError(f"folder {path.parent} does not exist (for {path})")
    if not path.parent.is_dir():
        raise NotADirectoryError(f"{path.parent} is not a folder (for {path})")
    return path


def to_trimesh(vertices, faces, normals=None, colours=None):
    import trimesh
    rgba = None
    if colours is not None:
        rgba = np.concatenate([np.clip(np.rint(colours * 255), 0, 255).astype(np.uint8),
                               np.full((len(colours), 1), 255, np.uint8)], 1)
    return trimesh.Trimesh(vertices=vertices, faces=faces, vertex_normals=normals,
                           vertex_colors=rgba, process=False)


def write_mesh(mesh, path) -> None:
    """Write a mesh (anything with vertices, faces and optionally vertex_normals and
    vertex_colors, e.g. a trimesh); the format follows the extension."""
    colours = getattr(getattr(mesh, "visual", None), "vertex_colors", None)
    colours = None if colours is None else np.asarray(colours)[:, :3] / 255.0
    write_arrays(path, mesh.vertices, mesh.faces, getattr(mesh, "vertex_normals", None), colours)


def write_arrays(path, vertices, faces, normals=None, colours=None) -> None:
    """Write vertices (V, 3), faces (F, 3), unit normals (V, 3) and colours (V, 3) in [0, 1]
    (either may be None) as the extension's format, atomically."""
    kind = mesh_format(path)
    v = np.ascontiguousarray(vertices, np.float64).reshape(-1, 3)
    f = np.ascontiguousarray(faces, np.int64).reshape(-1, 3)
    n = None if normals is None else np.asarray(normals, np.float32).reshape(-1, 3)
    rgb = None if colours is None else _bytes(colours)
    writer = {"obj": _obj, "ply": _ply, "stl": _stl, "glb": _glb}[kind]
    with atomic_path(check_destination(path), TEMP_LABEL) as tmp:
        with open(tmp, "wb") as out:
            for chunk in writer(v, f, n, rgb):
                out.write(chunk)


def _bytes(colours) -> np.ndarray:
    return np.clip(np.rint(np.asarray(colours, np.float64) * 255), 0, 255).astype(np.uint8)


# --- text numbers without a Python loop per value ---------------------------------------------
# Each number becomes a right-aligned field of ASCII digits padded with NUL bytes; a row is
# its fields and separators side by side, and deleting every NUL leaves ordinary text.

def _digits(q: np.ndarray, width: int, zero_pad: bool = False) -> np.ndarray:
    """(N, width) uint8: non-negative integers q right-aligned, leading zeros as NUL.

    One divmod by 10 per column in 32 bits where the values allow (5x the (N, width) int64
    power table's speed); leading zeros found from the digit count, not a running product."""
    q = np.asarray(q).astype(np.uint32 if q.max(initial=0) < 2 ** 32 else np.uint64)
    out = np.empty((len(q), width), np.uint8)
    rest = q
    for i in range(width - 1, -1, -1):
        rest, digit = np.divmod(rest, 10)
        out[:, i] = digit
    out += 48
    if not zero_pad:
        count = np.ones(len(q), np.int64)
        for k in range(1, width):
            count += q >= 10 ** k
        out[np.arange(width)[None] < (width - count)[:, None]] = 0
    return out


def _int_field(q: np.ndarray) -> np.ndarray:
    width = max(1, len(str(int(q.max())))) if len(q) else 1
    return _digits(q, width)


def _float_field(x: np.ndarray, decimals: int) -> np.ndarray:
    """(N, w) uint8: x with `decimals` fixed decimals (a '-' before the first digit)."""
    scaled = np.rint(np.abs(x) * 10.0 ** decimals).astype(np.int64)
    whole, frac = np.divmod(scaled, 10 ** decimals)
    head = _int_field(whole)
    sign = np.zeros((len(x), head.shape[1] + 1), np.uint8)
    sign[:, 1:] = head
    first = (head == 0).sum(1)                  # the column just before the first digit
    neg = np.flatnonzero((x < 0) & (scaled > 0))
    sign[neg, first[neg]] = ord("-")
    dot = np.full((len(x), 1), ord("."), np.uint8)
    return np.concatenate([sign, dot, _digits(frac, decimals, zero_pad=True)], 1)


def _text_rows(parts) -> bytes:
    """Rows from fields (N, w) uint8 arrays and literal bytes, each row ending in a newline."""
    n = next(len(p) for p in parts if isinstance(p, np.ndarray))
    cols = []
    for p in parts + [b"\n"]:
        cols.append(p if isinstance(p, np.ndarray)
                    else np.tile(np.frombuffer(p, np.uint8), (n, 1)))
    flat = np.concatenate(cols, 1).reshape(-1)
    return flat[flat != 0].tobytes()


ROWS_PER_CHUNK = 1 << 18     # rows formatted at a time: bounded temporaries for big meshes


def _obj(v, f, n, rgb):
    yield b"# SDFNet Studio mesh export\n"
    for a in range(0, len(v), ROWS_PER_CHUNK):
        s = slice(a, a + ROWS_PER_CHUNK)
        parts = [b"v "]
        for k in range(3):
            parts += [_float_field(v[s, k], 8), b" "]
        if rgb is not None:
            for k in range(3):
                parts += [_float_field(rgb[s, k] / 255.0, 6), b" "]
        yield _text_rows(parts[:-1])
    if n is not None:
        for a in range(0, len(n), ROWS_PER_CHUNK):
            s = slice(a, a + ROWS_PER_CHUNK)
            parts = [b"vn "]
            for k in range(3):
                parts += [_float_field(n[s, k].astype(np.float64), 6), b" "]
            yield _text_rows(parts[:-1])
    for a in range(0, len(f), ROWS_PER_CHUNK):
        one = f[a:a + ROWS_PER_CHUNK] + 1       # OBJ counts from 1
        parts = [b"f"]
        for k in range(3):
            field = _int_field(one[:, k])
            parts += [b" ", field] + ([b"//", field] if n is not None else [])
        yield _text_rows(parts)


def _ply(v, f, n, rgb):
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    if n is not None:
        fields += [("nx", "<f4"), ("ny", "<f4"), ("nz", "<f4")]
    if rgb is not None:
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1"), ("alpha", "u1")]
    rec = np.empty(len(v), dtype=fields)
    for i, k in enumerate("xyz"):
        rec[k] = v[:, i]
    if n is not None:
        for i, k in enumerate(("nx", "ny", "nz")):
            rec[k] = n[:, i]
    if rgb is not None:
        for i, k in enumerate(("red", "green", "blue")):
            rec[k] = rgb[:, i]
        rec["alpha"] = 255
    tri = np.empty(len(f), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    tri["n"], tri["i"] = 3, f
    names = {"<f4": "float", "u1": "uchar"}
    header = (["ply", "format binary_little_endian 1.0", "comment SDFNet Studio mesh export",
               f"element vertex {len(v)}"] + [f"property {names[t]} {k}" for k, t in fields]
              + [f"element face {len(f)}", "property list uchar int vertex_indices", "end_header"])
    yield ("\n".join(header) + "\n").encode()
    yield rec.tobytes()
    yield tri.tobytes()


def _face_normals(v, f) -> np.ndarray:
    c = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    return c / np.maximum(np.linalg.norm(c, axis=1, keepdims=True), 1e-300)


def _stl(v, f, n, rgb):
    """Binary STL: a triangle soup with face normals (the format has no colours)."""
    yield b"SDFNet Studio mesh export".ljust(80, b" ") + np.uint32(len(f)).tobytes()
    for a in range(0, len(f), ROWS_PER_CHUNK):
        ff = f[a:a + ROWS_PER_CHUNK]
        rec = np.zeros(len(ff), dtype=[("n", "<f4", (3,)), ("v", "<f4", (3, 3)), ("a", "<u2")])
        rec["n"] = _face_normals(v, ff)
        rec["v"] = v[ff]
        yield rec.tobytes()


def _glb(v, f, n, rgb):
    """glTF 2.0 binary: one mesh, POSITION, NORMAL, COLOR_0 (normalised bytes) and indices."""
    blobs, views, accessors, attributes = [], [], [], {}

    def add(array, component, kind, target, normalized=False, bounds=False):
        data = np.ascontiguousarray(array).tobytes()
        offset = sum(len(b) for b in blobs)
        blobs.append(data + b"\0" * (-len(data) % 4))
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(data),
                      "target": target})
        acc = {"bufferView": len(views) - 1, "componentType": component,
               "count": int(len(array)), "type": kind}
        if normalized:
            acc["normalized"] = True
        if bounds:
            acc["min"] = [float(x) for x in array.min(0)]
            acc["max"] = [float(x) for x in array.max(0)]
        accessors.append(acc)
        return len(accessors) - 1

    attributes["POSITION"] = add(v.astype(np.float32), 5126, "VEC3", 34962, bounds=True)
    if n is not None:
        attributes["NORMAL"] = add(n.astype(np.float32), 5126, "VEC3", 34962)
    if rgb is not None:
        rgba = np.concatenate([rgb, np.full((len(rgb), 1), 255, np.uint8)], 1)
        attributes["COLOR_0"] = add(rgba, 5121, "VEC4", 34962, normalized=True)
    indices = add(f.astype(np.uint32).reshape(-1), 5125, "SCALAR", 34963)
    body = b"".join(blobs)
    gltf = {"asset": {"version": "2.0", "generator": "SDFNet Studio"}, "scene": 0,
            "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
            "meshes": [{"primitives": [{"attributes": attributes, "indices": indices,
                                        "mode": 4}]}],
            "buffers": [{"byteLength": len(body)}], "bufferViews": views,
            "accessors": accessors}
    text = json.dumps(gltf, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    total = 12 + 8 + len(text) + 8 + len(body)
    yield b"glTF" + np.array([2, total], "<u4").tobytes()
    yield np.array([len(text), 0x4E4F534A], "<u4").tobytes() + text
    yield np.array([len(body), 0x004E4942], "<u4").tobytes() + body


def ply_point_cloud_bytes(points, normals=None, colours=None) -> bytes:
    """Binary little-endian PLY of vertices only (x y z [nx ny nz] [red green blue])."""
    n = len(points)
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    if normals is not None:
        fields += [("nx", "<f4"), ("ny", "<f4"), ("nz", "<f4")]
    if colours is not None:
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    rec = np.empty(n, dtype=fields)
    for i, k in enumerate("xyz"):
        rec[k] = points[:, i]
    if normals is not None:
        for i, k in enumerate(("nx", "ny", "nz")):
            rec[k] = normals[:, i]
    if colours is not None:
        c = np.clip(np.rint(np.asarray(colours) * 255), 0, 255).astype(np.uint8)
        for i, k in enumerate(("red", "green", "blue")):
            rec[k] = c[:, i]
    names = {"<f4": "float", "u1": "uchar"}
    header = ["ply", "format binary_little_endian 1.0", "comment SDFNet Studio surface samples",
              f"element vertex {n}"] + [f"property {names[t]} {k}" for k, t in fields]
    return ("\n".join(header + ["end_header"]) + "\n").encode() + rec.tobytes()


def write_npy(path, array) -> None:
    path = check_destination(path)
    if path.suffix.lower() != ".npy":
        raise ValueError(f"an occupancy grid is written as .npy, got {path.name}")
    with atomic_path(path, TEMP_LABEL) as tmp:
        with open(tmp, "wb") as f:
            np.save(f, array)
