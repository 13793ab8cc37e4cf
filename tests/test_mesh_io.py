"""Mesh export files and failures: formats round-trip, cancel writes nothing, bad input fails
clearly, the point cloud and occupancy grid, the CLI."""
import json
import threading

import numpy as np
import pytest

from sdfcore import primitives
from sdfcore.jobs import Cancelled, CancelToken
from sdfcore.mesh import export_mesh, write_occupancy, write_point_cloud
from sdfcore.scene import Op, Scene, SceneError, Shape


def two_colour_scene():
    return Scene([Shape.of(13, slots={"a": 0.6}, rgb=(1.0, 0.0, 0.0)),
                  Shape.of(2, slots={"a": 0.5}, position=(0.7, 0.3, 0.0), rgb=(0.0, 0.0, 1.0),
                           blend=0.3)], name="two")


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    folder = tmp_path_factory.mktemp("formats")
    out = {}
    for ext in ("obj", "ply", "stl", "glb"):
        path = folder / f"two.{ext}"
        out[ext] = (path, export_mesh(two_colour_scene(), path, resolution=32))
    return out


@pytest.mark.parametrize("ext", ["obj", "ply", "stl", "glb"])
def test_every_format_loads_back_with_the_same_counts_and_colours(exported, ext):
    import trimesh
    path, report = exported[ext]
    # STL stores a triangle soup; merging its corners must give back our welded vertices
    mesh = trimesh.load(path, force="mesh", process=(ext == "stl"))
    assert len(mesh.faces) == report["triangles"]
    assert len(mesh.vertices) == report["vertices"]
    assert mesh.is_watertight == report["watertight"] is True
    if ext != "stl":              # STL has no colours
        reference, _ = exported["ply"]
        ref = trimesh.load(reference, force="mesh", process=False)
        ours = np.asarray(mesh.visual.vertex_colors)[:, :3].astype(int)
        theirs = np.asarray(ref.visual.vertex_colors)[:, :3].astype(int)
        order_a = np.lexsort(np.round(np.asarray(mesh.vertices), 5).T)
        order_b = np.lexsort(np.round(np.asarray(ref.vertices), 5).T)
        assert np.abs(ours[order_a] - theirs[order_b]).max() <= 1
        red = (ours[:, 0] > 200) & (ours[:, 2] < 50)
        blue = (ours[:, 2] > 200) & (ours[:, 0] < 50)
        assert red.sum() > 100 and blue.sum() > 100      # both shapes' colours, blended between


def test_report_json_is_written_and_matches(tmp_path):
    path, rep = tmp_path / "s.obj", tmp_path / "s.json"
    r = export_mesh(two_colour_scene(), path, resolution=24, report_path=rep)
    on_disk = json.loads(rep.read_text())
    for key in ("vertices", "triangles", "watertight", "hausdorff", "chamfer_l1", "time_s"):
        assert on_disk[key] == r[key]
    assert r["format"] == "obj" and r["path"] == str(path)


def test_cancel_after_first_progress_raises_and_writes_nothing(tmp_path):
    token = CancelToken()
    calls = []

    def progress(fraction, message=""):
        calls.append(fraction)
        token.cancel()

    path = tmp_path / "c.glb"
    with pytest.raises(Cancelled):
        export_mesh(two_colour_scene(), path, resolution=64, progress=progress, cancel=token,
                    report_path=tmp_path / "c.json")
    assert len(calls) == 1
    assert list(tmp_path.iterdir()) == []


def test_cancel_from_another_thread_stops_a_long_export(tmp_path):
    token = CancelToken()
    threading.Timer(0.3, token.cancel).start()
    with pytest.raises(Cancelled):
        export_mesh(two_colour_scene(), tmp_path / "t.obj", resolution=400, cancel=token)
    assert list(tmp_path.iterdir()) == []


def test_empty_scene_fails_clearly(tmp_path):
    with pytest.raises(SceneError, match="empty"):
        export_mesh(Scene([]), tmp_path / "e.obj")
    hidden = Scene([Shape.of(2, visible=False)])
    with pytest.raises(SceneError, match="empty"):
        export_mesh(hidden, tmp_path / "e.obj")
    nothing_left = Scene([Shape.of(2, slots={"a": 1.0}),
                          Shape.of(2, slots={"a": 0.5}, position=(5, 0, 0), op=Op.INTERSECT)])
    with pytest.raises(SceneError, match="empty"):
        export_mesh(nothing_left, tmp_path / "e.obj")
    assert list(tmp_path.iterdir()) == []


def test_unbounded_plane_needs_bounds_and_works_with_them(tmp_path):
    assert 8 in primitives.BY_INDEX and not primitives.get(8).bounded
    plane = Scene([Shape.of(8, slots={"a": 0.0, "b": 1.0, "c": 0.0, "d": 0.25})])
    with pytest.raises(SceneError, match="unbounded.*bounds"):
        export_mesh(plane, tmp_path / "p.obj")
    r = export_mesh(plane, tmp_path / "p.obj", resolution=16, bounds=((-1, -1, -1), (1, 1, 1)))
    assert r["triangles"] > 0 and not r["watertight"]          # cut open by the box
    assert r["area"] == pytest.approx(4.0, rel=1e-3)           # the 2 x 2 square at y = -0.25
    # a plane intersected with a sphere is bounded again: a closed hemisphere-like cap
    cap = Scene([Shape.of(2, slots={"a": 1.0}), plane.shapes[0].copy(op=Op.INTERSECT)])
    r = export_mesh(cap, tmp_path / "cap.obj", resolution=48)
    assert r["watertight"]


@pytest.mark.parametrize("name, error, match", [
    ("missing/out.obj", FileNotFoundError, "does not exist"),
    ("out.xyz", ValueError, "unknown mesh format"),
    ("out", ValueError, "unknown mesh format"),
])
def test_bad_paths_fail_before_any_work(tmp_path, name, error, match):
    with pytest.raises(error, match=match):
        export_mesh(two_colour_scene(), tmp_path / name)


def test_a_folder_as_path_and_bad_options_fail_clearly(tmp_path):
    (tmp_path / "dir.obj").mkdir()
    with pytest.raises(IsADirectoryError):
        export_mesh(two_colour_scene(), tmp_path / "dir.obj")
    with pytest.raises(ValueError, match="either resolution or voxel"):
        export_mesh(two_colour_scene(), tmp_path / "a.obj", resolution=32, voxel=0.1)
    with pytest.raises(ValueError, match="positive"):
        export_mesh(two_colour_scene(), tmp_path / "a.obj", voxel=-1)
    with pytest.raises(ValueError, match="bounds"):
        export_mesh(two_colour_scene(), tmp_path / "a.obj", bounds=((0, 0, 0), (0, 1, 1)))
    with pytest.raises(ValueError, match="triangle budget"):
        export_mesh(two_colour_scene(), tmp_path / "a.obj", triangles=2)


def test_existing_file_survives_a_failed_export(tmp_path):
    path = tmp_path / "keep.obj"
    path.write_text("old")
    token = CancelToken()
    token.cancel()
    with pytest.raises(Cancelled):
        export_mesh(two_colour_scene(), path, cancel=token)
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["keep.obj"]


def test_point_cloud_lies_on_the_surface_with_normals_and_colours(tmp_path):
    import trimesh
    from sdfcore.evaluate import evaluate
    path = tmp_path / "pc.ply"
    scene = two_colour_scene()
    r = write_point_cloud(scene, path, points=3000, resolution=48)
    assert r["points"] == 3000
    cloud = trimesh.load(path)
    pts = np.asarray(cloud.vertices)
    assert len(pts) == 3000
    d, _ = evaluate(scene, pts)
    assert np.abs(d).max() < 1e-5             # float32 storage of on-surface points
    cols = np.asarray(cloud.colors)[:, :3]
    assert (cols[:, 0] > 200).sum() > 100 and (cols[:, 2] > 200).sum() > 100
    raw = path.read_bytes()
    assert b"property float nx" in raw[:400]


def test_occupancy_grid_fills_the_sphere_volume(tmp_path):
    path = tmp_path / "occ.npy"
    sphere = Scene([Shape.of(2, slots={"a": 1.0})])
    r = write_occupancy(sphere, path, resolution=40)
    occ = np.load(path)
    meta = json.loads((tmp_path / "occ.npy.json").read_text())
    assert occ.dtype == bool and list(occ.shape) == meta["shape"] == r["shape"]
    inside_volume = occ.sum() * meta["voxel"] ** 3
    assert inside_volume == pytest.approx(4 / 3 * np.pi, rel=0.03)
    # the centre voxel is inside, a corner voxel outside
    c = np.array(occ.shape) // 2
    assert occ[tuple(c)] and not occ[0, 0, 0]


def test_cli_export_writes_mesh_and_report_and_prints_a_summary(tmp_path, capsys):
    from sdfcore.cli import main
    from sdfcore.csvio import write_scene
    csv = tmp_path / "scene.csv"
    write_scene(csv, two_colour_scene(), filename="two.png")
    out = tmp_path / "out.glb"
    rc = main(["export", str(csv), "-o", str(out), "--resolution", "32", "--triangles", "500",
               "--report"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "500 triangles" in text and "watertight" in text and "Hausdorff" in text
    report = json.loads((tmp_path / "out.report.json").read_text())
    assert report["triangles"] == 500 and out.exists()
    assert main(["export", str(csv), "-o", str(tmp_path / "x.abc")]) == 2
    assert "unknown mesh format" in capsys.readouterr().err
