"""Mesh export: narrow-band marching cubes (or dual contouring for sharp edges) straight from the
viewport's generated GLSL (or the torch evaluator, its twin), welded and coloured, with a quality
report against the analytic SDF.

    from sdfcore.mesh import export_mesh, mesh_scene, write_point_cloud, write_occupancy
    report = export_mesh(scene, "bottle.glb", resolution=256, triangles=20000)

Modules: ``grid`` (bounds and voxels), ``gl_field`` (the GLSL field), ``sparse`` (its band and
marching cubes, numpy), ``field`` (the torch field, per-box culling), ``band`` (the compiled
coarse-to-fine narrow band), ``extract`` (compiled marching cubes), ``dual`` (dual contouring),
``budget`` (memory predicted before the work),
``quality`` (Hausdorff / Chamfer), ``writers`` (files), ``api`` (the entry points), ``cli``.
Heavy libraries load only when a function runs, so importing this package is cheap.
"""
from __future__ import annotations

__all__ = ["export_mesh", "mesh_scene", "write_point_cloud", "write_occupancy", "MESH_FORMATS"]

MESH_FORMATS = (".obj", ".ply", ".stl", ".glb")


def export_mesh(scene, path, *, resolution=None, voxel=None, triangles=None, sharp=False,
                bounds=None, report_path=None, progress=None, cancel=None, measure=True) -> dict:
    from .api import export_mesh as run
    return run(scene, path, resolution=resolution, voxel=voxel, triangles=triangles, sharp=sharp,
               bounds=bounds, report_path=report_path, progress=progress, cancel=cancel,
               measure=measure)


export_mesh.__doc__ = """Mesh `scene` and write `path` (.obj/.ply/.stl/.glb); returns the quality report
dict (vertices, triangles, watertight, winding_consistent, hausdorff, chamfer_l1, time_s, ...).
Raises sdfcore.jobs.Cancelled (nothing written) when cancel.is_set(); SceneError / ValueError /
OSError with a clear message for an empty or unbounded scene (pass bounds=(lo, hi)), a bad path
or an unknown format."""


def mesh_scene(scene, **options):
    """The scene as an in-memory trimesh; see ``api.mesh_scene`` for the options."""
    from .api import mesh_scene as run
    return run(scene, **options)


def write_point_cloud(scene, path, **options) -> dict:
    """Surface points with normals and colours as PLY; see ``api.write_point_cloud``."""
    from .api import write_point_cloud as run
    return run(scene, path, **options)


def write_occupancy(scene, path, **options) -> dict:
    """Inside/outside grid as .npy (+ PATH.json with its box); see ``api.write_occupancy``."""
    from .api import write_occupancy as run
    return run(scene, path, **options)
