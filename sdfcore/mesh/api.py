"""Scene -> mesh, and mesh -> file with a quality report: what the CLI and the editor call."""
from __future__ import annotations

import json
import os
import time
from contextlib import closing, contextmanager, nullcontext
from pathlib import Path

import numpy as np

from ..io_utils import atomic_write_text
from ..jobs import check
from ..scene import Scene, SceneError
from . import quality
from .budget import check_mesh, check_occupancy
from .grid import make_grid, scene_bounds
from .sparse import marching_cubes_leaves, sparse_band
from .writers import (TEMP_LABEL, check_destination, mesh_format, ply_point_cloud_bytes,
                      remove_stale_temporaries, to_trimesh, write_arrays, write_npy)


def build_band(*args, **kwargs):
    from .band import build_band as run      # numba: loaded only for the compiled band
    return run(*args, **kwargs)


@contextmanager
def torch_threads(n):
    from .field import torch_threads as threads
    with threads(n):
        yield

BLOCK = 16            # cells per culling block (bench/mesh.py measured 8, 16, 32)
QUALITY_SAMPLES = 20_000


def _stage(progress, cancel, fraction, message):
    check(cancel)
    if progress:
        progress(fraction, message)


def _sub(progress, a, b):
    """A progress callback mapping [0, 1] onto [a, b] of the caller's."""
    if not progress:
        return None
    return lambda f, msg="": progress(a + (b - a) * f, msg)


class _Stages:
    """Wall time (``wall``, the report's time_s) and process time of all threads (``cpu``, its
    cpu_s) of each stage, both taken over the same span."""

    def __init__(self, startup: float):
        self.wall = {"startup": startup}
        self.cpu = {}
        self.start = time.perf_counter()

    @contextmanager
    def stage(self, name: str):
        t, c = time.perf_counter(), time.process_time()
        yield
        self.wall[name] = time.perf_counter() - t
        self.cpu[name] = time.process_time() - c


# (face order, aggressiveness) tried in turn while the quadric decimator leaves a closed mesh
# open: fast_simplification's result depends on the order of the faces it is given and on its
# `agg` (default 7; lower keeps closer to the input's topology but, measured, not its shape).
# The bottle at 128 -> 5000 stayed closed for 1 of 12 face orders at agg 7 through torch, 0 of
# 12 through GLSL (a different face order), and for both orders tried at agg 5 and 3; among the
# closed results, order 1 at agg 7 gave 1.2 voxels Hausdorff, order 1 at 5 1.9, order 0 at 5 3.0,
# order 0 at 3 4.0: the orders at 7 first, then the better ones at 5, then 3.
DECIMATION_TRIES = ((0, 7), (1, 7), (2, 7), (1, 5), (0, 5), (0, 3))


def _decimate(vertices, faces, budget: int):
    """(vertices, faces, tries): quadric decimation to `budget` triangles; for a closed input
    the tries above go on until the result is closed too; the last try is kept either way,
    and the report says how many were made."""
    import fast_simplification
    vertices = np.ascontiguousarray(vertices, np.float64)
    faces = np.ascontiguousarray(faces, np.int64)
    closed = quality.topology(vertices, faces)["watertight"]
    for attempt, (seed, agg) in enumerate(DECIMATION_TRIES):
        order = (np.arange(len(faces)) if seed == 0 else
                 np.random.default_rng(seed).permutation(len(faces)))
        v, f = fast_simplification.simplify(vertices, faces[order], target_count=int(budget),
                                            agg=agg)
        v, f = np.asarray(v, float), np.asarray(f, np.int64)
        if not closed or quality.topology(v, f)["watertight"]:
            break
    return v, f, attempt + 1


class MeshData:
    """A mesh as arrays (what the writers take); ``to_trimesh()`` for trimesh's tools."""

    def __init__(self, vertices, faces, vertex_normals=None, colours=None):
        self.vertices, self.faces = vertices, faces
        self.vertex_normals, self.colours = vertex_normals, colours
        self.metadata: dict = {}

    def to_trimesh(self):
        mesh = to_trimesh(self.vertices, self.faces, self.vertex_normals, self.colours)
        mesh.metadata.update(self.metadata)
        return mesh


def default_evaluator() -> str:
    """"glsl" (the viewport's generated shader, no torch) unless SDFNET_MESH_FIELD=torch."""
    value = os.environ.get("SDFNET_MESH_FIELD", "glsl").lower()
    if value not in ("glsl", "torch"):
        raise ValueError(f"SDFNET_MESH_FIELD must be glsl or torch, not {value!r}")
    return value


def make_field(scene: Scene, evaluator: str | None = None, workers=None):
    """(field, its name): the GLSL field unless asked for torch or no GL 4.3 context exists
    (then torch, the twin: same surface to 1e-4)."""
    evaluator = evaluator or default_evaluator()
    if evaluator == "glsl":
        from .gl_field import GLField, GLUnavailable
        try:
            return GLField(scene), "glsl"
        except GLUnavailable:
            if os.environ.get("SDFNET_MESH_FIELD"):
                raise
    import torch  # noqa: F401  (first use in a process costs seconds; timed apart)
    from .field import SceneField
    return SceneField(scene, workers=workers), "torch"


_KERNELS_LOADED = False


def _load_kernels(field) -> None:
    """Load (or, the first time on a machine, compile) the numba kernels of the compiled band
    by meshing a tiny sphere once per process, so that this one-off cost is startup, not the
    export's time."""
    global _KERNELS_LOADED
    if _KERNELS_LOADED:
        return
    _KERNELS_LOADED = True
    from ..scene import Shape
    from .extract import marching_cubes_band
    tiny = Scene([Shape.of(2, slots={"a": 1.0})], name="kernels")
    small = type(field)(tiny) if not hasattr(field, "workers") else type(field)(tiny, workers=1)
    try:
        grid = make_grid(tiny, resolution=8, block=BLOCK)
        band = build_band(small, grid)
        marching_cubes_band(band)
        small.attributes_planned(np.zeros((1, 3)), band.plan, grid.lo, grid.block * grid.voxel,
                                 grid.blocks)
    finally:
        small.close()


def build(scene: Scene, *, resolution=None, voxel=None, triangles=None, sharp=False,
          bounds=None, measure=True, progress=None, cancel=None, block=BLOCK, cull=True,
          threads=1, samples=QUALITY_SAMPLES, prune=True, workers=None, evaluator=None,
          compiled=None, distances=True):
    """(MeshData, report dict). The steps and their timings are in the report; with
    measure=False the report has counts and timings only (no topology, no distances);
    distances=False keeps the topology and leaves the distances out.
    evaluator: "glsl" (default) or "torch"; compiled: the numba band (default: with torch, and
    for --sharp); threads: torch's intra-op threads; workers: torch evaluation threads."""
    t_import = time.perf_counter()
    if triangles is not None and int(triangles) < 4:
        raise ValueError(f"triangle budget must be at least 4, got {triangles}")
    scene.validate()
    grid = make_grid(scene, resolution=resolution, voxel=voxel, bounds=bounds, block=block)
    field, name = make_field(scene, evaluator, workers)
    try:
        compiled = bool(sharp or name == "torch") if compiled is None else bool(compiled)
        if compiled:
            _load_kernels(field)
        stages = _Stages(startup=time.perf_counter() - t_import)
        if name == "glsl":
            field.tap = 0.05 * grid.voxel
        with stages.stage("estimate"):
            estimate = check_mesh(field, grid, name, lambda h: _resolution_of(scene, bounds, h),
                                  lambda r: make_grid(scene, resolution=r, bounds=bounds,
                                                      block=block))
        with (torch_threads(threads) if name == "torch" else nullcontext()):
            mesh, report = _build(field, scene, grid, triangles, sharp, measure, progress, cancel,
                                  cull, samples, stages, prune, compiled, distances)
        report["evaluator"] = name
        report["memory_estimate"] = estimate
        return mesh, report
    finally:
        field.close()


def _resolution_of(scene, bounds, voxel) -> int:
    """Cells along the longest side of the scene's box (the --resolution a voxel means)."""
    lo, hi = scene_bounds(scene) if bounds is None else (np.asarray(b, float) for b in bounds)
    return max(1, int(round(float(np.max(np.asarray(hi) - np.asarray(lo))) / voxel)))


def _build(field, scene, grid, triangles, sharp, measure, progress, cancel, cull, samples,
           stages, prune, compiled, distances=True):
    _stage(progress, cancel, 0.0, "narrow band")
    face_voxel = None
    with stages.stage("band"):
        if compiled:
            band = build_band(field, grid, _sub(progress, 0.0, 0.45), cancel, cull, prune)
        else:
            band = sparse_band(field, grid, _sub(progress, 0.0, 0.45), cancel)
    _stage(progress, cancel, 0.45, "dual contouring" if sharp else "marching cubes")
    with stages.stage("extract"):
        if sharp:
            from .dual import dual_contour_band
            vertices, faces = dual_contour_band(field, band, _sub(progress, 0.45, 0.6), cancel)
        elif compiled:
            from .extract import marching_cubes_band
            vertices, faces = marching_cubes_band(band, _sub(progress, 0.45, 0.6), cancel)
        else:
            vertices, faces, face_voxel = marching_cubes_leaves(band, _sub(progress, 0.45, 0.6),
                                                                cancel)
    if len(faces) == 0:
        raise SceneError("the scene has no surface inside the bounds "
                         f"{np.round(grid.lo, 4).tolist()} - {np.round(grid.hi, 4).tolist()}")
    report = {"scene": scene.name, "method": "dual contouring" if sharp else "marching cubes",
              "voxel": grid.voxel, "cells": [int(c) for c in grid.cells],
              "bounds": [grid.lo.tolist(), grid.hi.tolist()],
              "samples_evaluated": int(band.samples), "dense_samples": grid.dense_samples(),
              "shapes_per_sample": band.mean_shapes}
    truth = None
    if measure and not distances:
        report["unmeasured"] = ["distances to the true surface (not asked for)"]
    if measure and distances:
        _stage(progress, cancel, 0.6, "true-surface samples")
        with stages.stage("truth"):
            truth = _measured(report, lambda: quality.true_surface(field, band.voxels, grid,
                                                                   samples))
    if triangles is not None and len(faces) > int(triangles):
        before = None
        if truth is not None:
            _stage(progress, cancel, 0.65, "measuring before decimation")
            with stages.stage("quality_before"):
                before = _measured(report, lambda: quality.measure(
                    field, vertices, faces, truth, grid.voxel, samples, face_voxel=face_voxel,
                    grid=grid))
        _stage(progress, cancel, 0.7, f"decimating to {int(triangles)} triangles")
        n_before = len(faces)
        with stages.stage("decimate"):
            vertices, faces, tries = _decimate(vertices, faces, int(triangles))
        face_voxel = None                   # decimated triangles span many voxels
        report["decimation"] = {"budget": int(triangles), "triangles_before": int(n_before),
                                "tries": tries}
        if before:
            report["decimation"]["before"] = before
    _stage(progress, cancel, 0.8, "colours and normals")
    with stages.stage("attributes"):
        colours, normals = field.attributes_planned(vertices, band.plan, grid.lo,
                                                    grid.block * grid.voxel, grid.blocks)
        mesh = MeshData(vertices, faces, normals, colours)
    report.update(vertices=int(len(vertices)), triangles=int(len(faces)))
    if measure:
        with stages.stage("topology"):
            report.update(quality.topology(vertices, faces))
        _stage(progress, cancel, 0.85, "measuring against the SDF")
        if truth is not None:
            with stages.stage("quality"):
                measured = _measured(report, lambda: quality.measure(
                    field, vertices, faces, truth, grid.voxel, samples, face_voxel=face_voxel,
                    grid=grid))
            if measured:
                report.update(measured)
        b = report.get("decimation", {}).get("before", {})
        if "hausdorff" in b and "hausdorff" in report:
            report["decimation"]["cost_hausdorff"] = report["hausdorff"] - b["hausdorff"]
            report["decimation"]["cost_chamfer_l1"] = report["chamfer_l1"] - b["chamfer_l1"]
    stages.wall["total"] = time.perf_counter() - stages.start
    report["time_s"] = stages.wall
    report["cpu_s"] = stages.cpu     # process time per stage, all threads: steadier than wall time on a shared machine
    return mesh, report


def _measured(report: dict, measure):
    """measure()'s result, or None with the reason added to report["unmeasured"]: a report
    that cannot be made never costs the user the mesh (issue 13 item 10)."""
    try:
        return measure()
    except (ArithmeticError, ValueError, IndexError, MemoryError) as e:
        report.setdefault("unmeasured", []).append(f"the quality report ({type(e).__name__}: {e})")
        return None


def mesh_scene(scene: Scene, *, resolution=None, voxel=None, triangles=None, sharp=False,
               bounds=None, measure=False, progress=None, cancel=None, **options):
    """The scene as an in-memory trimesh (welded, vertex colours and SDF normals).

    With measure=True the quality report is in ``mesh.metadata["report"]``.
    """
    mesh, report = build(scene, resolution=resolution, voxel=voxel, triangles=triangles,
                         sharp=sharp, bounds=bounds, measure=measure, progress=progress,
                         cancel=cancel, **options)
    mesh = mesh.to_trimesh()
    mesh.metadata["report"] = report
    return mesh


def export_mesh(scene: Scene, path, *, resolution=None, voxel=None, triangles=None, sharp=False,
                bounds=None, report_path=None, progress=None, cancel=None,
                measure: bool = True) -> dict:
    """Mesh `scene` and write it to `path` (.obj, .ply, .stl, .glb); returns the quality report.

    Raises ``jobs.Cancelled`` (writing nothing) when `cancel` is set, SceneError for an empty or
    unbounded scene (give `bounds`), ValueError / OSError for a bad path or format.
    measure=False skips the distances to the true surface (Hausdorff, Chamfer: a quarter of a
    large export's time); counts and watertightness are still reported.
    """
    kind = mesh_format(path)
    check_destination(path)
    remove_stale_temporaries(path)
    if report_path is not None:
        check_destination(report_path)
    mesh, report = build(scene, resolution=resolution, voxel=voxel, triangles=triangles,
                         sharp=sharp, bounds=bounds, measure=True, progress=progress,
                         cancel=cancel, distances=measure)
    _stage(progress, cancel, 0.95, f"writing {Path(path).name}")
    t = time.perf_counter()
    write_arrays(path, mesh.vertices, mesh.faces, mesh.vertex_normals, mesh.colours)
    report["time_s"]["write"] = time.perf_counter() - t
    report["time_s"]["total"] += report["time_s"]["write"]
    report.update(path=str(path), format=kind)
    if report_path is not None:
        atomic_write_text(report_path, json.dumps(report, indent=2) + "\n")
    if progress:
        progress(1.0, "done")
    return report


def write_point_cloud(scene: Scene, path, *, points=100_000, resolution=None, voxel=None,
                      bounds=None, seed=0, progress=None, cancel=None) -> dict:
    """Points on the true surface (Newton-projected band samples) with normals and colours, PLY."""
    path = check_destination(path)
    if path.suffix.lower() != ".ply":
        raise ValueError(f"a point cloud is written as .ply, got {path.name}")
    if int(points) < 1:
        raise ValueError(f"point count must be positive, got {points}")
    scene.validate()
    grid = make_grid(scene, resolution=resolution, voxel=voxel, bounds=bounds, block=BLOCK)
    field, name = make_field(scene, workers=1)
    if name == "glsl":
        field.tap = 0.05 * grid.voxel
    with closing(field), (torch_threads(1) if name == "torch" else nullcontext()):
        band = (sparse_band if name == "glsl" else build_band)(
            field, grid, _sub(progress, 0.0, 0.5), cancel)
        if not len(band.voxels):
            raise SceneError("the scene has no surface inside the bounds")
        _stage(progress, cancel, 0.5, "projecting samples onto the surface")
        rng = np.random.default_rng(seed)
        scale = float(np.max(grid.hi - grid.lo))
        pts = np.zeros((0, 3))
        for _ in range(4):                  # a few rounds: some samples do not converge
            more = quality.project_to_surface(
                field, quality.band_points(band.voxels, grid, int(points * 1.2), rng), scale,
                grid.voxel)
            pts = np.concatenate([pts, more])[:int(points)]
            if len(pts) >= int(points):
                break
            check(cancel)
        _, colours, grad = field.attributes(pts, precise=False)
    normals = grad / np.maximum(np.linalg.norm(grad, axis=1, keepdims=True), 1e-12)
    check(cancel)
    from ..io_utils import atomic_path
    remove_stale_temporaries(path)
    with atomic_path(path, TEMP_LABEL) as tmp:
        tmp.write_bytes(ply_point_cloud_bytes(pts, normals, colours))
    if progress:
        progress(1.0, "done")
    return {"path": str(path), "points": int(len(pts)), "voxel": grid.voxel}


def write_occupancy(scene: Scene, path, *, resolution=64, voxel=None, bounds=None,
                    progress=None, cancel=None) -> dict:
    """A boolean grid (inside = True) at voxel centres, saved with ``np.save``; the grid's box
    and voxel go to ``PATH.json`` beside it. occ[i, j, k] is the centre lo + (i, j, k + 0.5) voxel.
    """
    path = check_destination(path)
    if path.suffix.lower() != ".npy":
        raise ValueError(f"an occupancy grid is written as .npy, got {path.name}")
    scene.validate()
    grid = make_grid(scene, resolution=resolution, voxel=voxel, bounds=bounds, block=1,
                     margin_voxels=1.0)
    check_occupancy(grid, resolution or _resolution_of(scene, bounds, grid.voxel))
    field, name = make_field(scene, workers=1)
    n = grid.cells
    axes = [grid.lo[i] + (np.arange(n[i]) + 0.5) * grid.voxel for i in range(3)]
    occ = np.empty(tuple(int(v) for v in n), bool)
    with closing(field), (torch_threads(1) if name == "torch" else nullcontext()):
        for i in range(int(n[0])):          # one slab at a time: bounded memory, cancellable
            check(cancel)
            yz = np.stack(np.meshgrid(axes[1], axes[2], indexing="ij"), -1).reshape(-1, 2)
            pts = np.concatenate([np.full((len(yz), 1), axes[0][i]), yz], 1)
            occ[i] = (field.distance(pts) < 0).reshape(int(n[1]), int(n[2]))
            if progress and i % 8 == 0:
                progress(i / n[0], f"occupancy slab {i}/{n[0]}")
    meta = {"shape": [int(v) for v in n], "lo": grid.lo.tolist(), "voxel": grid.voxel,
            "convention": "occ[i,j,k] = inside at lo + ((i,j,k) + 0.5) * voxel"}
    remove_stale_temporaries(path)
    write_npy(path, occ)
    atomic_write_text(str(path) + ".json", json.dumps(meta, indent=2) + "\n")
    if progress:
        progress(1.0, "done")
    return {"path": str(path), **meta, "inside_fraction": float(occ.mean())}
