"""The vectorised marching cubes and its derived table: scikit-image agrees on analytic volumes,
every mesh is closed, welded and wound outwards, ambiguous faces and exact zeros included."""
import numpy as np
import pytest

from sdfcore.mesh import mc_table as mc
from sdfcore.mesh.band import band_from_samples
from sdfcore.mesh.extract import marching_cubes_band
from sdfcore.mesh.grid import Grid
from sdfcore.mesh.quality import topology


def mesh_volume(values, lo=-1.3, h=1.0):
    grid = Grid(lo=np.full(3, float(lo)), voxel=float(h), blocks=(1, 1, 1),
                block=values.shape[0] - 1)
    return marching_cubes_band(band_from_samples(grid, values))


def axes(n=64, extent=1.3):
    ax = np.linspace(-extent, extent, n + 1)
    return np.meshgrid(ax, ax, ax, indexing="ij"), ax[1] - ax[0]


def assert_closed_and_welded(v, f):
    t = topology(v, f)
    assert t["watertight"] and t["winding_consistent"] and t["outward"]
    assert len(np.unique(np.round(v, 9), axis=0)) == len(v)           # no vertex twice
    assert np.array_equal(np.unique(f), np.arange(len(v)))             # every vertex used
    assert np.all((f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2]))
    return t


def test_table_uses_exactly_the_cut_edges_of_each_case():
    tb = mc.table()
    for case in range(256):
        for bits in (0, 63, 21, 42):
            row = case * 64 + bits
            used = set(tb.edges[row, :3 * tb.count[row]].tolist())
            cut = set(np.flatnonzero(tb.cut[case]).tolist())
            assert used - {mc.CENTRE} == cut
    assert tb.count[0] == 0 and tb.count[255 * 64] == 0
    assert tb.count[1 * 64] == 1 and tb.count.max() <= tb.edges.shape[1] // 3
    assert 0 < tb.centre.any(1).sum() < 256 * 64


def test_same_mesh_as_scikit_image_on_an_ellipsoid():
    from skimage.measure import marching_cubes
    (x, y, z), h = axes(64)
    field = np.sqrt(x * x + (y / 0.7) ** 2 + (z / 0.5) ** 2) - 1.0
    v, f = mesh_volume(field, h=h)
    ours = assert_closed_and_welded(v, f)
    sv, sf, _, _ = marching_cubes(field.astype(np.float32), 0.0)
    theirs = topology(sv * h - 1.3, sf)
    assert (len(v), len(f)) == (len(sv), len(sf))
    assert ours["area"] == pytest.approx(theirs["area"], rel=1e-3)
    assert ours["volume"] == pytest.approx(abs(theirs["volume"]), rel=1e-3)
    # vertices on the same grid edges at the same places
    from scipy.spatial import cKDTree
    dist, _ = cKDTree(v).query(sv * h - 1.3)
    assert dist.max() < 1e-5 * h
    # outward: every face normal has a positive component along the field's gradient
    a, b, c = (v[f[:, i]] for i in range(3))
    n = np.cross(b - a, c - a)
    p = (a + b + c) / 3
    grad = p / np.array([1.0, 0.49, 0.25])
    assert np.all((n * grad).sum(1) > 0)


def test_area_and_volume_match_scikit_image_on_a_gyroid_ball():
    """Thin, saddle-rich surface: many ambiguous faces, decided differently by scikit-image's
    interior tests, so counts differ slightly but area and volume agree."""
    from skimage.measure import marching_cubes
    (x, y, z), h = axes(64)
    gyroid = np.sin(4 * x) * np.cos(4 * y) + np.sin(4 * y) * np.cos(4 * z) + \
        np.sin(4 * z) * np.cos(4 * x)
    field = np.maximum(gyroid, np.sqrt(x * x + y * y + z * z) - 1.1)
    v, f = mesh_volume(field, h=h)
    ours = assert_closed_and_welded(v, f)
    sv, sf, _, _ = marching_cubes(field.astype(np.float32), 0.0)
    theirs = topology(sv * h - 1.3, sf)
    assert ours["area"] == pytest.approx(theirs["area"], rel=1e-3)
    assert ours["volume"] == pytest.approx(abs(theirs["volume"]), rel=1e-3)
    assert abs(len(f) - len(sf)) < 1e-3 * len(sf)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_fields_give_closed_welded_meshes(seed):
    """Noise makes every case and every face decision; the mesh must still close."""
    rng = np.random.default_rng(seed)
    field = rng.normal(size=(25, 25, 25))
    field[[0, -1]] = field[:, [0, -1]] = field[:, :, [0, -1]] = 1.0     # closed at the border
    v, f = mesh_volume(field)
    assert_closed_and_welded(v, f)
    inside = field < 0
    diagonal = (inside[:-1, :-1] == inside[1:, 1:]) & (inside[1:, :-1] == inside[:-1, 1:]) & \
        (inside[:-1, :-1] != inside[1:, :-1])
    assert diagonal.sum() > 500                       # many ambiguous faces were decided


def test_samples_exactly_on_the_surface_are_merged():
    """An integer sphere on an integer grid puts the zero set through samples."""
    (x, y, z), h = axes(24, 12.0)
    field = np.round(np.sqrt(x * x + y * y + z * z)) - 8.0            # many exact zeros
    assert np.count_nonzero(field == 0) > 100
    v, f = mesh_volume(field, lo=-12.0, h=h)
    assert_closed_and_welded(v, f)
    edges = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), 1),
                      axis=0)
    assert len(v) - len(edges) + len(f) == 2          # still one sphere


def test_a_surface_through_the_grid_faces_is_open_but_welded():
    """A tilted plane reaches the grid's upper faces: an open mesh, still welded (vertices are
    numbered by (sample, axis), whichever voxel meets them first)."""
    from skimage.measure import marching_cubes
    (x, y, z), h = axes(20)
    field = 0.3 * x + 0.5 * y + z - 0.1
    v, f = mesh_volume(field, h=h)
    t = topology(v, f)
    assert t["winding_consistent"] and not t["watertight"]
    assert len(np.unique(np.round(v, 9), axis=0)) == len(v)
    sv, sf, _, _ = marching_cubes(field.astype(np.float32), 0.0)
    assert (len(v), len(f)) == (len(sv), len(sf))
    assert t["area"] == pytest.approx(topology(sv * h - 1.3, sf)["area"], rel=1e-6)


def test_topology_tells_open_flipped_doubled_and_inverted_meshes_apart():
    (x, y, z), h = axes(16)
    v, f = mesh_volume(np.sqrt(x * x + y * y + z * z) - 1.0, h=h)
    closed = topology(v, f)
    assert closed["watertight"] and closed["winding_consistent"] and closed["outward"]
    assert closed["volume"] == pytest.approx(4 / 3 * np.pi, rel=0.05)       # 16 cells: coarse
    opened = topology(v, f[1:])
    assert not opened["watertight"] and opened["winding_consistent"]
    flipped = f.copy()
    flipped[0] = flipped[0, ::-1]
    t = topology(v, flipped)         # every edge still in two triangles, one used twice one way
    assert t["watertight"] and not t["winding_consistent"]
    doubled = topology(v, np.concatenate([f, f[:1]]))
    assert not doubled["watertight"] and not doubled["winding_consistent"]
    inverted = topology(v, f[:, ::-1])
    assert inverted["watertight"] and inverted["winding_consistent"] and not inverted["outward"]
    assert inverted["volume"] == pytest.approx(-closed["volume"])
    assert inverted["area"] == pytest.approx(closed["area"])
