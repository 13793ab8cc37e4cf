"""Each generator option is honoured; presets; the factor sampler; the torch Dataset."""
import math

import numpy as np
import pytest

from sdfcore import primitives as prims
from sdfcore.dataset import DatasetOptions, preset_options, sample_scene
from sdfcore.dataset.batch_render import BatchRenderer
from sdfcore.dataset.generator import program_key
from sdfcore.dataset.sampling import quaternion_matrix
from sdfcore.scene import euler_from_matrix
from sdfcore.scene import Camera, euler_matrix


def scenes(n=40, **kw):
    o = DatasetOptions(size=n, seed=kw.pop("seed", 4), **kw).validate()
    return o, [sample_scene(o, k) for k in range(n)]


def all_shapes(sc):
    return [s for scene in sc for s in scene.shapes]


def test_defaults_are_the_papers():
    o = DatasetOptions()
    assert o.shapes == prims.DATASET_SHAPES and o.max_shapes == 4 and o.randomize_count
    assert o.hue_range == (0, 1) and o.sat_range == o.val_range == (1, 1)
    assert o.blend_range == (0, 0) and o.lighting == "original"
    _, sc = scenes(60)
    hs = np.array([s.hsv for s in all_shapes(sc)])
    assert np.all(hs[:, 1:] == 1.0) and hs[:, 0].std() > 0.2
    for s in all_shapes(sc):
        for slot in s.primitive.slots:
            v = s.dims[slot.index]
            if slot.gen:
                assert slot.gen[0] - 1e-4 <= v <= slot.gen[1] + 1e-4
            else:
                assert v == slot.default


def test_image_depends_only_on_seed_and_index():
    o = DatasetOptions(size=50, seed=9)
    assert sample_scene(o, 17) == sample_scene(o.replace(size=20), 17)
    assert sample_scene(o, 17) != sample_scene(o, 18)
    assert sample_scene(o, 17) != sample_scene(o.replace(seed=10), 17)
    with pytest.raises(ValueError, match="seed"):
        sample_scene(DatasetOptions(), 0)


def test_no_orientation_zeroes_rotations_and_changes_nothing_else():
    _, a = scenes(vary_orientation=True)
    _, b = scenes(vary_orientation=False)
    assert all(s.rotation == (0.0, 0.0, 0.0) for s in all_shapes(b))
    assert sum(s.rotation != (0.0, 0.0, 0.0) for s in all_shapes(a)) == len(all_shapes(a))
    assert [(s.index, s.dims, s.hsv) for s in all_shapes(a)] == \
        [(s.index, s.dims, s.hsv) for s in all_shapes(b)]


def test_rotations_are_uniform_and_euler_angles_match_the_matrix():
    rng = np.random.default_rng(0)
    for _ in range(50):
        r = quaternion_matrix(rng.normal(size=4))
        assert np.allclose(euler_matrix(euler_from_matrix(r)), r, atol=1e-9)
    _, sc = scenes(300, vary_position=False, max_shapes=1)
    # a uniform rotation sends the y axis uniformly over the sphere: mean ~ 0, |mean| of y^2 ~ 1/3
    ys = np.array([euler_matrix(s.rotation)[:, 1] for s in all_shapes(sc)])
    assert np.abs(ys.mean(0)).max() < 0.12
    assert abs((ys[:, 1] ** 2).mean() - 1 / 3) < 0.06


def test_positions_fill_the_two_unit_cube_not_its_diagonal():
    _, sc = scenes(200, shapes=(2,), max_shapes=1)       # spheres: centroid = position
    p = np.array([s.position for s in all_shapes(sc)])
    assert p.min() >= -1 and p.max() <= 1
    assert np.all(np.abs(p).max(0) > 0.9)
    assert np.abs(np.corrcoef(p.T) - np.eye(3)).max() < 0.25   # independent axes
    _, still = scenes(20, shapes=(2,), vary_position=False)
    assert all(s.position == (0.0, 0.0, 0.0) for s in all_shapes(still))


def test_only_spheres_and_shape_counts():
    _, sc = scenes(shapes=(2,))
    assert {s.index for s in all_shapes(sc)} == {2}
    _, fixed = scenes(max_shapes=3, randomize_count=False)
    assert {len(s.shapes) for s in fixed} == {3}
    _, rand = scenes(100, max_shapes=3)
    assert {len(s.shapes) for s in rand} == {1, 2, 3}


def test_operations_and_first_shape_is_union():
    _, sc = scenes(60, operations=(1, 2), max_shapes=3, randomize_count=False)
    assert all(int(s.shapes[0].op) == 0 for s in sc)
    assert {int(s.op) for scene in sc for s in scene.shapes[1:]} == {1, 2}
    _, u = scenes(operations=(0,))
    assert {int(s.op) for s in all_shapes(u)} == {0}


def test_colour_blend_and_lighting_options():
    _, sc = scenes(60, hue_range=(0.2, 0.3), sat_range=(0.5, 0.8), val_range=(0.9, 0.9),
                   blend_range=(0.1, 0.4), blend_probability=0.5)
    hsv = np.array([s.hsv for s in all_shapes(sc)])
    assert hsv[:, 0].min() >= 0.2 and hsv[:, 0].max() <= 0.3
    assert hsv[:, 1].min() >= 0.5 and hsv[:, 1].max() <= 0.8 and np.all(hsv[:, 2] == 0.9)
    b = np.array([s.blend for s in all_shapes(sc)])
    assert 0.25 < (b > 0).mean() < 0.75 and b.max() <= 0.4 and b[b > 0].min() >= 0.1
    _, full = scenes(3, lighting="full", vary_light=True)
    assert full[0].settings.shadows and not full[0].settings.original_look
    assert full[0].light.direction != full[1].light.direction and full[0].light.direction[1] < 0


def test_camera_varies_on_a_sphere_looking_at_the_origin(renderer):
    o, sc = scenes(30, vary_camera=True, camera_distance=15.0)
    cams = np.array([s.camera.position for s in sc])
    assert np.allclose(np.linalg.norm(cams, axis=1), 15.0, atol=1e-3)
    assert all(s.camera.target == (0.0, 0.0, 0.0) for s in sc)
    assert len({tuple(c) for c in cams}) == 30
    _, fixed = scenes(5)
    assert all(s.camera == Camera() for s in fixed)
    # same shapes from two cameras: different pictures
    a = sc[0]
    b = sample_scene(o.replace(vary_camera=False), 0)
    from sdfcore.dataset.sampling import finish_scene
    br = BatchRenderer(renderer)
    ims = br.render([a, finish_scene(b, o)], 32, 32, program_key(o))[0]
    assert np.abs(ims[0].astype(int) - ims[1]).mean() > 1


def test_every_option_has_help_and_survives_the_manifest_round_trip():
    from dataclasses import fields
    from sdfcore.dataset.options import OPTION_HELP
    assert {f.name for f in fields(DatasetOptions)} == set(OPTION_HELP)
    o = DatasetOptions(size=3, seed=2, resolution=(64, 48), shapes=(2, 13), blend_range=(0, 0.3),
                       lighting="full", vary_camera=True, masks=True)
    import json
    assert DatasetOptions.from_dict(json.loads(json.dumps(o.to_dict()))) == o


def test_bad_options_name_the_option():
    for kw, name in ((dict(size=0), "size"), (dict(max_shapes=0), "max_shapes"),
                     (dict(resolution=(4, 4)), "resolution"), (dict(shapes=(999,)), "shapes"),
                     (dict(shapes=()), "shapes"), (dict(operations=(3,)), "operations"),
                     (dict(hue_range=(0.5, 0.2)), "hue_range"), (dict(lighting="x"), "lighting"),
                     (dict(blend_range=(0, 2)), "blend_range"), (dict(preset="cats"), "preset")):
        with pytest.raises(ValueError, match=f"'{name}'"):
            DatasetOptions(**kw).validate()
    with pytest.raises(ValueError, match="unknown dataset option"):
        DatasetOptions.from_dict({"sizes": 3})


def test_masks_mark_each_visible_shape(renderer):
    o, sc = scenes(6, shapes=(2,), max_shapes=2, randomize_count=False, vary_position=False)
    br = BatchRenderer(renderer)
    ims, ids = br.render(sc[:2], 32, 32, program_key(o), masks=True)
    for s, im, m in zip(sc, ims, ids):
        assert set(np.unique(m)) <= {0, 1, 2} and (m > 0).mean() > 0.05
        sky = im[m == 0].astype(int)
        assert sky[:, 2].min() >= 240        # background pixels are the pale sky
        ref = renderer.render(s, 32, 32)
        assert ((m > 0) == ref.mask).mean() > 0.98


def test_bottles_preset(tmp_path, renderer):
    from sdfcore.dataset import generate
    from sdfcore.dataset.bottles import COLUMNS, RANGES
    o = preset_options("bottles", size=6, seed=3, resolution=48).validate()
    generate(o, tmp_path / "b", renderer=BatchRenderer(renderer))
    import pandas as pd
    v = pd.read_csv(tmp_path / "b" / "bottle_vars.csv")
    assert tuple(v.columns) == COLUMNS and len(v) == 6
    assert (v.rBC == v.r1F).all() and (v.r2F == v.rTC).all()
    for col, (lo, hi) in RANGES.items():
        assert v[col].between(lo, hi).all()
    rows = pd.read_csv(tmp_path / "b" / "dataset.csv")
    assert list(rows["shape"][:3]) == [0, 1, 0]
    first = rows[rows.filename == "shape_0.png"]
    assert first.a.iloc[0] == v.rBC[0] and math.isclose(first.b.iloc[0] * 2, v.hBC[0])
    assert first.c.iloc[1] == v.r2F[0] and first.a.iloc[2] == v.rTC[0]
    # stacked: each part sits on the one below it
    top_of_base = first.pos_y.iloc[0] + first.b.iloc[0]
    assert math.isclose(top_of_base, first.pos_y.iloc[1] - first.a.iloc[1], abs_tol=1e-3)
    assert math.isclose(first.pos_y.iloc[1] + first.a.iloc[1],
                        first.pos_y.iloc[2] - first.b.iloc[2], abs_tol=1e-3)


def test_factor_grid_and_fixed_factor_batches(renderer):
    from sdfcore.dataset import FactorGrid
    o = preset_options("factors", shapes=(2, 13, 0), seed=0, factor_levels=(4, 3, 3, 5),
                       resolution=32).validate()
    grid = FactorGrid.from_options(o)
    assert grid.shape == (3, 4, 3, 3, 5) and o.size == grid.total == 540
    ks = np.arange(grid.total)
    assert np.array_equal(grid.index(grid.factors(ks)), ks)
    rng = np.random.default_rng(1)
    for _ in range(10):
        f, v, batch = grid.fixed_factor_batch(64, rng)
        fac = grid.factors(batch)
        assert np.all(fac[:, f] == v)
        others = [j for j in range(5) if j != f]
        assert all(len(np.unique(fac[:, j])) > 1 for j in others)
    f, v, batch = grid.fixed_factor_batch(8, rng, factor=1, value=2)
    assert (f, v) == (1, 2)
    assert {round(sample_scene(o, int(k)).shapes[0].hsv[0], 4) for k in batch} == {0.5}
    with pytest.raises(ValueError, match="has 4 values"):
        grid.fixed_factor_batch(8, rng, factor=1, value=4)
    # scene values follow the factors: type, size, position
    k = int(grid.index([1, 0, 2, 0, 2]))
    s = sample_scene(o, k).shapes[0]
    assert s.index == 13 and s.position[0] == -1.0 and s.rotation == (0.0, 0.0, 0.0)
    small = sample_scene(o, int(grid.index([1, 0, 0, 0, 2]))).shapes[0]
    assert math.isclose(s.dims[0] / small.dims[0], 1.25 / 0.75, rel_tol=1e-3)
    ims = grid.render([k, int(grid.index([1, 0, 2, 2, 2]))], renderer=BatchRenderer(renderer))
    assert ims.shape == (2, 32, 32, 3) and np.abs(ims[0].astype(int) - ims[1]).mean() > 1


def test_scene_dataset_reads_images_and_targets(tmp_path, renderer):
    import torch
    from sdfcore.dataset import SceneDataset, generate
    o = DatasetOptions(size=5, seed=8, resolution=24, max_shapes=3)
    generate(o, tmp_path / "t", renderer=BatchRenderer(renderer))
    ds = SceneDataset(tmp_path / "t")
    assert isinstance(ds, torch.utils.data.Dataset) and len(ds) == 5
    img, t = ds[2]
    assert img.shape == (3, 24, 24) and 0 <= img.min() and img.max() <= 1
    sc = sample_scene(o, 2)
    assert int(t["count"]) == len(sc.shapes) and t["present"].sum() == len(sc.shapes)
    for j, s in enumerate(sc.shapes):
        assert int(t["shape"][j]) == s.index and int(t["operation"][j]) == int(s.op)
        assert torch.allclose(t["position"][j], torch.tensor(s.position, dtype=torch.float32))
        assert int(t["type"][j]) == o.shapes.index(s.index)
    assert torch.all(t["shape"][len(sc.shapes):] == -1)
    loader = torch.utils.data.DataLoader(ds, batch_size=4)
    images, targets = next(iter(loader))
    assert images.shape == (4, 3, 24, 24) and targets["dims"].shape == (4, 3, 12)
    assert ds.scene(2).shapes == sc.shapes


def test_png_writer_round_trips_rgb_and_grey_through_pillow():
    import io
    from PIL import Image
    from sdfcore.dataset.png import png_bytes
    rng = np.random.default_rng(3)
    rgb = rng.integers(0, 256, (7, 5, 3), dtype=np.uint8)
    rgb[3:] = rgb[2]                                    # equal rows: Up filter gives zeros
    grey = rng.integers(0, 4, (6, 9), dtype=np.uint8)
    for a, mode in ((rgb, "RGB"), (grey, "L")):
        with Image.open(io.BytesIO(png_bytes(a, 1))) as im:
            assert im.mode == mode and np.array_equal(np.asarray(im), a)
    assert png_bytes(rgb, 1) == png_bytes(rgb.copy(), 1)
    with pytest.raises(ValueError, match="uint8"):
        png_bytes(rgb.astype(np.float32), 1)
