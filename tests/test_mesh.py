"""Mesh export: accuracy against analytic shapes, exactness of the narrow band and culling,
topology, decimation, sharp features."""
import math

import numpy as np
import pytest

from sdfcore.scene import Op, Scene, Shape
from sdfcore.mesh import mesh_scene
from sdfcore.mesh import quality
from sdfcore.mesh.band import band_from_samples, build_band
from sdfcore.mesh.extract import marching_cubes_band
from sdfcore.mesh.field import SceneField
from sdfcore.mesh.grid import make_grid

BOX_ROT = (20.0, 30.0, 10.0)


def sphere_scene(r=1.0):
    return Scene([Shape.of(2, slots={"a": r}, rgb=(0.9, 0.2, 0.1))], name="sphere")


def box_scene(half=1.0, rotation=BOX_ROT):
    return Scene([Shape.of(13, slots={"a": half}, rotation=rotation, rgb=(0.1, 0.4, 0.9))],
                 name="box")


def csg_scene():
    """Union, smooth union, subtract and intersect: every culling rule is exercised."""
    return Scene([
        Shape.of(13, slots={"a": 0.8}, rgb=(1, 0, 0)),
        Shape.of(2, slots={"a": 0.5}, position=(1.4, 0.2, 0), blend=0.2, rgb=(0, 1, 0)),
        Shape.of(0, slots={"a": 0.3, "b": 1.5}, op=Op.SUBTRACT, rgb=(0, 0, 1)),
        Shape.of(2, slots={"a": 0.4}, position=(-1.6, 0, 0), rgb=(1, 1, 0)),
        Shape.of(2, slots={"a": 1.45}, position=(0.3, 0, 0), op=Op.INTERSECT, rgb=(0, 1, 1)),
        Shape.of(2, slots={"a": 0.25}, position=(0.2, 0.9, 0.5), rgb=(1, 0, 1)),
    ], name="csg")


@pytest.fixture(scope="module")
def sphere_mesh():
    return mesh_scene(sphere_scene(), resolution=128, measure=True)


@pytest.fixture(scope="module")
def box_mesh():
    return mesh_scene(box_scene(), resolution=128, measure=True)


def test_sphere_at_128_matches_analytic_volume_area_and_distance(sphere_mesh):
    r = sphere_mesh.metadata["report"]
    assert r["voxel"] == pytest.approx(2.0 / 128)
    assert r["volume"] == pytest.approx(4 / 3 * math.pi, rel=0.01)
    assert r["area"] == pytest.approx(4 * math.pi, rel=0.01)
    assert r["watertight"] and r["winding_consistent"] and r["outward"]
    assert r["hausdorff_voxels"] <= 1.0
    assert r["chamfer_l1"] < 0.05 * r["voxel"]
    # the band evaluated a small fraction of the dense grid
    assert r["samples_evaluated"] < 0.35 * r["dense_samples"]
    v = np.asarray(sphere_mesh.vertices)
    n = np.asarray(sphere_mesh.vertex_normals)
    assert np.min((n * v / np.linalg.norm(v, axis=1, keepdims=True)).sum(1)) > 0.999
    colours = np.asarray(sphere_mesh.visual.vertex_colors)[:, :3]
    assert np.abs(colours - np.array([0.9, 0.2, 0.1]) * 255).max() <= 1


def test_rotated_box_at_128_matches_analytic_volume_area_and_distance(box_mesh):
    r = box_mesh.metadata["report"]
    assert r["volume"] == pytest.approx(8.0, rel=0.01)
    assert r["area"] == pytest.approx(24.0, rel=0.01)
    assert r["watertight"] and r["winding_consistent"] and r["outward"]
    assert r["hausdorff_voxels"] <= 1.0


def test_vertices_are_welded_exactly(sphere_mesh):
    v = np.asarray(sphere_mesh.vertices)
    rounded = np.unique(np.round(v / sphere_mesh.metadata["report"]["voxel"] * 1e4), axis=0)
    assert len(rounded) == len(v)          # no two vertices at the same place
    # Euler characteristic of a sphere: V - E + F = 2
    f = np.asarray(sphere_mesh.faces)
    e = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), 1), axis=0)
    assert len(v) - len(e) + len(f) == 2


def test_band_gives_the_dense_grid_mesh_and_evaluates_less():
    """The band must find every voxel a dense grid would mesh, with the same values there."""
    from skimage.measure import marching_cubes
    scene = csg_scene()
    field = SceneField(scene)
    grid = make_grid(scene, resolution=48, block=8)
    band = build_band(field, grid)
    v, f = marching_cubes_band(band)
    n = grid.cells + 1
    axes = [grid.lo[i] + np.arange(n[i]) * grid.voxel for i in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    dense = field.distance(pts).reshape(tuple(n))
    dense_band = band_from_samples(grid, dense)

    def by_voxel(b):
        order = np.lexsort(b.voxels.T[::-1])
        return b.voxels[order], b.values[b.corners[order]]

    for ours, theirs in zip(by_voxel(band), by_voxel(dense_band)):
        np.testing.assert_array_equal(ours, theirs)
    dv, df = marching_cubes_band(dense_band)
    assert len(f) == len(df) and len(v) == len(dv)
    np.testing.assert_array_equal(v[np.lexsort(v.T)], dv[np.lexsort(dv.T)])
    assert band.samples < 0.5 * len(pts)        # at 48 cells; the saving grows with resolution
    # and scikit-image's marching cubes on the dense volume gives the same surface
    sv, sf, _, _ = marching_cubes(dense, 0.0, allow_degenerate=False)
    ours, theirs = quality.topology(v, f), quality.topology(grid.lo + sv * grid.voxel, sf)
    assert ours["area"] == pytest.approx(theirs["area"], rel=1e-3)
    assert abs(ours["volume"]) == pytest.approx(abs(theirs["volume"]), rel=1e-3)
    assert abs(len(f) - len(sf)) < 1e-3 * len(sf)


def test_culling_is_exact_near_the_surface():
    scene = csg_scene()
    field = SceneField(scene)
    grid = make_grid(scene, resolution=64, block=8)
    culled = build_band(field, grid, cull=True)
    full = build_band(field, grid, cull=False)
    np.testing.assert_array_equal(culled.voxels, full.voxels)
    assert len(culled.values) == len(full.values)       # the same samples were evaluated
    ours, theirs = culled.values[culled.corners], full.values[full.corners]
    near = np.abs(theirs) < 2 * grid.voxel
    assert near.sum() > 1000
    np.testing.assert_array_equal(ours[near], theirs[near])
    assert np.array_equal(ours < 0, theirs < 0)
    assert np.array_equal(np.sort(culled.values < 0), np.sort(full.values < 0))
    assert culled.mean_shapes < len(scene.shapes)       # it did leave shapes out
    assert full.mean_shapes == len(scene.shapes)


def test_interior_culling_keeps_the_fold_exact():
    """A box deep inside an intersected sphere drops the sphere; deep inside a union it starts
    a 'full' fold; both give the full fold's values near the surface."""
    scene = Scene([Shape.of(2, slots={"a": 2.0}),
                   Shape.of(13, slots={"a": 0.6}, op=Op.INTERSECT),
                   Shape.of(0, slots={"a": 0.3, "b": 1.0}, op=Op.SUBTRACT),
                   Shape.of(2, slots={"a": 3.0}, position=(0, 0, 3.2)),
                   Shape.of(13, slots={"a": 0.5}, position=(0, 0, 0.9), op=Op.INTERSECT)])
    field = SceneField(scene)
    lo = np.array([[-0.7, -0.7, -0.7], [-0.2, -0.2, 0.5]])
    plan = field.plan(lo, lo + 0.4, 0.05)
    folds = [plan.folds[g] for g in plan.group_of_box]
    assert all(len(f) < len(scene.shapes) for f in folds)
    rng = np.random.default_rng(3)
    for box, fold in zip(lo, folds):
        pts = box + rng.random((4000, 3)) * 0.4
        full = field.distance(pts)
        part = field._run(field.subset(fold), pts)
        near = np.abs(full) < 0.05
        np.testing.assert_array_equal(part[near], full[near])
        assert np.array_equal(part < 0, full < 0)


def test_csg_scene_is_watertight_and_close():
    m = mesh_scene(csg_scene(), resolution=64, measure=True)
    r = m.metadata["report"]
    assert r["watertight"] and r["winding_consistent"] and r["outward"]
    assert r["hausdorff_voxels"] <= 1.0
    colours = np.unique(np.asarray(m.visual.vertex_colors)[:, :3], axis=0)
    assert len(colours) > 6          # blended colours, not one flat colour


def test_decimation_hits_the_budget_and_reports_its_cost(sphere_mesh):
    m = mesh_scene(sphere_scene(), resolution=64, triangles=2000, measure=True)
    r = m.metadata["report"]
    assert 1800 <= r["triangles"] <= 2000
    assert r["watertight"]
    dec = r["decimation"]
    assert dec["budget"] == 2000 and dec["triangles_before"] > 20000
    assert dec["cost_hausdorff"] > 0 and dec["cost_chamfer_l1"] > 0
    assert r["hausdorff"] < 0.03           # a 2000-triangle unit sphere stays within 3 %
    assert r["volume"] == pytest.approx(4 / 3 * math.pi, rel=0.02)


def test_decimation_keeps_a_closed_mesh_closed():
    """The quadric decimator can open a mesh depending on face order (the bottle at 128 -> 5000
    does in the order marching cubes gives); other orders are tried until it stays closed."""
    from sdfcore.csvio import read_scene
    m = mesh_scene(read_scene("examples/bottle.csv"), resolution=128, triangles=5000,
                   measure=True)
    r = m.metadata["report"]
    assert r["triangles"] <= 5000 and r["decimation"]["tries"] >= 1
    assert r["watertight"] and r["winding_consistent"] and r["outward"]


def _box_edge_points(half=1.0, rotation=BOX_ROT, per_edge=40):
    from sdfcore.scene import euler_matrix
    rot = euler_matrix(rotation)
    t = np.linspace(-0.9, 0.9, per_edge) * half
    pts = []
    for axis in range(3):
        for s1 in (-half, half):
            for s2 in (-half, half):
                p = np.zeros((per_edge, 3))
                p[:, axis] = t
                others = [a for a in range(3) if a != axis]
                p[:, others[0]], p[:, others[1]] = s1, s2
                pts.append(p)
    return np.concatenate(pts) @ rot.T


def test_sharp_mode_keeps_box_edges_that_marching_cubes_rounds():
    scene = box_scene()
    edges = _box_edge_points()
    err = {}
    for sharp in (False, True):
        m = mesh_scene(scene, resolution=48, sharp=sharp, measure=True)
        r = m.metadata["report"]
        err[sharp] = quality.distance_to_mesh(edges, np.asarray(m.vertices), np.asarray(m.faces))
        assert r["volume"] == pytest.approx(8.0, rel=0.02)
        assert r["watertight"] and r["winding_consistent"] and r["outward"]
        assert r["hausdorff_voxels"] <= 1.0
    assert err[True].mean() < 0.25 * err[False].mean()
    assert err[True].max() < err[False].max()


def test_true_surface_samples_lie_on_the_zero_set_and_skip_touching_faces():
    # two boxes touching face to face: the shared face has d = 0 but is not a surface
    scene = Scene([Shape.of(13, slots={"a": 0.5}, position=(-0.5, 0, 0)),
                   Shape.of(13, slots={"a": 0.5}, position=(0.5, 0, 0))])
    field = SceneField(scene)
    grid = make_grid(scene, resolution=40)
    band = build_band(field, grid)
    truth = quality.true_surface(field, band.voxels, grid, 4000)
    assert len(truth) > 1000
    assert np.abs(field.distance(truth, precise=True)).max() < 1e-6
    inner = (np.abs(truth[:, 0]) < 1e-3) & (np.abs(truth[:, 1]) < 0.45) & (np.abs(truth[:, 2]) < 0.45)
    assert not inner.any()


def test_sharp_mode_splits_voxels_with_two_sheets_and_stays_closed():
    """Thin walls put two sheets of surface in one voxel; one vertex per sheet keeps it closed."""
    from sdfcore.mesh.dual import _components
    # a voxel whose two opposite corners are inside: two separate sheets
    v = np.full((1, 8), 1.0)
    v[0, 0] = v[0, 7] = -1.0
    labels = _components(v)
    assert len(set(labels[0][labels[0] < 99].tolist())) == 2
    m = mesh_scene(csg_scene(), resolution=40, sharp=True, measure=True)
    r = m.metadata["report"]
    assert r["watertight"] and r["winding_consistent"] and r["outward"]
    assert r["hausdorff_voxels"] <= 1.0


def test_the_glsl_viewport_sees_the_mesh_on_its_surface(renderer):
    """The shader that draws the scene agrees with the mesher: mesh vertices sit on the GLSL
    zero set, and the GLSL colours there are the mesh's vertex colours."""
    scene = csg_scene()
    m = mesh_scene(scene, resolution=48, triangles=3000)
    v = np.asarray(m.vertices)
    d, rgb = renderer.evaluate(scene, v)
    voxel = m.metadata["report"]["voxel"]
    assert np.abs(d).max() < 0.5 * voxel          # decimated vertices stay near the surface
    assert np.median(np.abs(d)) < 0.02 * voxel
    ours = np.asarray(m.visual.vertex_colors)[:, :3] / 255.0
    assert np.abs(np.clip(rgb, 0, 1) - ours).max() < 2.5 / 255
