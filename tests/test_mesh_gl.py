"""The GL mesh path (issue 15): the viewport's generated GLSL as the mesher's field.

Its distances agree with the torch evaluator at the band's points (1e-4), its meshes with the
torch path's within half a voxel (every example and random CSG scenes with smooth blends), and a
whole ``sdfnet export`` never imports torch.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sdfcore.csvio import read_scene
from sdfcore.mesh import quality
from sdfcore.mesh.api import build
from sdfcore.mesh.field import SceneField
from sdfcore.mesh.gl_field import GLField
from sdfcore.mesh.grid import make_grid
from sdfcore.mesh.sparse import LEAF, sparse_band
from sdfcore.scene import Op, Scene, Shape

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.csv"))
# closed primitives with exact or bound distances (a mesh needs an inside): sphere, box,
# round box, torus, capsule, cylinder, frustum, tri prism (a bound), round cone, ellipsoid (a bound)
CLOSED = [2, 13, 14, 3, 11, 0, 1, 10, 22, 23]


def random_csg(seed: int) -> Scene:
    """A union-led random fold of 3-6 closed shapes, a few subtracted or intersected, most
    with smooth blends."""
    rng = np.random.default_rng(seed)
    shapes = []
    for i in range(int(rng.integers(3, 7))):
        op = Op.UNION if i == 0 else Op(int(rng.choice([0, 0, 0, 1, 2])))
        shapes.append(Shape.of(int(rng.choice(CLOSED)), op=op,
                               position=tuple(float(v) for v in rng.uniform(-0.6, 0.6, 3)),
                               rotation=tuple(float(v) for v in rng.uniform(-90, 90, 3)),
                               blend=float(rng.choice([0.0, 0.1, 0.3])),
                               rgb=tuple(float(v) for v in rng.random(3))))
    return Scene(shapes, name=f"csg{seed}")


SCENES = [(p.stem, lambda p=p: read_scene(p)) for p in EXAMPLES] + \
         [(f"csg{s}", lambda s=s: random_csg(s)) for s in range(6)]


def _band_points(scene: Scene, resolution: int):
    """The GL band's samples around the surface voxels (their eight corners) as world points."""
    grid = make_grid(scene, resolution=resolution, block=16)
    field = GLField(scene)
    band = sparse_band(field, grid)
    corners = band.voxels[:, None, :] + np.array(
        [(c & 1, c >> 1 & 1, c >> 2 & 1) for c in range(8)])[None]
    return grid, field, band, (grid.lo + corners.reshape(-1, 3) * grid.voxel)


@pytest.mark.parametrize("name,make", SCENES, ids=[n for n, _ in SCENES])
def test_glsl_field_matches_torch_at_band_points(name, make, one_thread):
    scene = make()
    grid, gl, band, pts = _band_points(scene, 40)
    assert len(band.voxels) > 100, name
    torch_field = SceneField(scene, workers=1)
    d_gl, d_t = gl.distance(pts), torch_field.distance(pts)
    assert np.abs(d_gl - d_t).max() <= 1e-4, name
    # the band's own values are the GL distances at those points, bit for bit
    assert np.array_equal(band.corner_values.reshape(-1), gl.distance(pts)), name
    # colours and normals at the samples nearest the surface agree, except at creases (a
    # box's edge or medial plane, a fold's seam: there the gradient is undefined, and grid
    # samples of axis-aligned shapes often sit exactly on one): a sample is a crease where
    # torch's own normals at the four tetrahedral taps around it disagree
    near = pts[np.abs(d_t) < 0.25 * grid.voxel]
    gl.tap = 0.05 * grid.voxel
    _, c_gl, g_gl = gl.attributes(near)
    _, c_t, g_t = torch_field.attributes(near, precise=False)
    taps = np.array([(1, 1, 1), (-1, -1, 1), (-1, 1, -1), (1, -1, -1)]) * gl.tap
    normals = [_unit(torch_field.attributes(near + t, precise=False)[2]) for t in taps]
    smooth = np.min([(a * b).sum(1) for a in normals for b in normals], axis=0) > 0.999
    assert smooth.mean() > 0.5, name       # measured 0.62-1.0 over these scenes
    cos = (_unit(g_gl) * _unit(g_t)).sum(1)
    assert cos[smooth].min() > 0.999, name
    assert np.abs(c_gl - c_t)[smooth].max() < 1e-3, name


def _unit(g):
    return g / np.linalg.norm(g, axis=1, keepdims=True)


def _one_sided(a_vertices, b_mesh) -> float:
    return float(quality.distance_to_mesh(a_vertices, *b_mesh).max())


@pytest.mark.parametrize("name,make", SCENES, ids=[n for n, _ in SCENES])
def test_gl_and_torch_meshes_agree_within_half_a_voxel(name, make, one_thread):
    scene = make()
    gl, rg = build(scene, resolution=48, measure=False, evaluator="glsl")
    tm, rt = build(scene, resolution=48, measure=False, evaluator="torch")
    assert rg["evaluator"] == "glsl" and rt["evaluator"] == "torch"
    voxel = rg["voxel"]
    assert rt["voxel"] == voxel
    g_mesh, t_mesh = (gl.vertices, gl.faces), (tm.vertices, tm.faces)
    hausdorff = max(_one_sided(gl.vertices, t_mesh), _one_sided(tm.vertices, g_mesh))
    assert hausdorff <= 0.5 * voxel, (name, hausdorff / voxel)
    # the same surface voxels give the same counts, up to samples within rounding of zero
    assert abs(len(gl.faces) - len(tm.faces)) <= 0.002 * len(tm.faces) + 4, name


def test_gl_mesh_is_watertight_and_measured(one_thread):
    m, r = build(read_scene(ROOT / "examples" / "showcase.csv"), resolution=64)
    assert r["evaluator"] == "glsl"
    assert r["watertight"] and r["winding_consistent"] and r["outward"]
    assert r["hausdorff_voxels"] <= 1.0 and "unmeasured" not in r
    # local (27-voxel) point-to-mesh distances equal the k-d tree's where both are exact
    assert np.linalg.norm(m.vertex_normals, axis=1).min() > 0.999


def test_leaves_cover_every_surface_voxel_of_the_dense_grid():
    scene = random_csg(3)
    grid, gl, band, _ = _band_points(scene, 32)
    n = grid.cells
    axes = [np.arange(c + 1) for c in n]
    samples = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    dense = gl.distance(grid.lo + samples * grid.voxel).reshape(*(n + 1))
    inside = dense < 0
    case = np.zeros(tuple(n), np.uint8)
    for c in range(8):
        x, y, z = c & 1, c >> 1 & 1, c >> 2 & 1
        case |= inside[x:x + n[0], y:y + n[1], z:z + n[2]].astype(np.uint8) << c
    want = np.argwhere((case != 0) & (case != 255))
    got = band.voxels[np.lexsort(band.voxels.T[::-1])]
    assert LEAF == 4 and np.array_equal(got, want)


def test_sdfnet_export_never_imports_torch(tmp_path):
    code = ("import sys; from sdfcore.cli import main; "
            f"rc = main(['export', {str(EXAMPLES[1])!r}, '-o', {str(tmp_path / 'b.obj')!r}]); "
            "print('LOADED', [m for m in ('torch', 'numba', 'trimesh', 'scipy') "
            "if m in sys.modules], rc)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "LOADED [] 0" in out.stdout, out.stdout
    assert (tmp_path / "b.obj").stat().st_size > 100_000


def test_exports_on_job_threads_leave_the_viewports_context_current(renderer, tmp_path):
    """The editor exports on its job runner's threads while its own context draws: each export
    makes the mesh context current only for its calls, so a second job on another thread can
    use it, and the renderer's context in the calling thread is current again afterwards."""
    import threading

    from sdfcore.mesh import export_mesh
    scene = random_csg(1)
    before = renderer.render(scene, 48, 48).colour
    results = []
    for k in range(2):
        t = threading.Thread(target=lambda k=k: results.append(
            export_mesh(scene, tmp_path / f"t{k}.glb", resolution=24)))
        t.start()
        t.join()
    assert [r["evaluator"] for r in results] == ["glsl", "glsl"]
    export_mesh(scene, tmp_path / "main.glb", resolution=24)       # on the renderer's thread
    assert np.array_equal(renderer.render(scene, 48, 48).colour, before)
