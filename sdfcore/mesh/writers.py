"""Files: meshes through trimesh (OBJ, PLY, STL, GLB), a PLY point cloud, an occupancy grid.

Every write is atomic (``io_utils.atomic_write_bytes``): a failed or cancelled export leaves the
destination as it was.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io_utils import atomic_path, atomic_write_bytes

MESH_FORMATS = {".obj": "obj", ".ply": "ply", ".stl": "stl", ".glb": "glb"}


def mesh_format(path) -> str:
    """The trimesh file type for `path`, or ValueError naming the formats we write."""
    suffix = Path(path).suffix.lower()
    if suffix not in MESH_FORMATS:
        raise ValueError(f"unknown mesh format '{suffix or Path(path).name}' for {path}; "
                         f"use one of {', '.join(MESH_FORMATS)}")
    return MESH_FORMATS[suffix]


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
    """Write a trimesh mesh; the format follows the extension."""
    kind = mesh_format(path)
    data = mesh.export(file_type=kind)
    atomic_write_bytes(check_destination(path), data.encode() if isinstance(data, str) else data)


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
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.save(f, array)
