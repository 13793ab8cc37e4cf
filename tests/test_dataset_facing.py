"""The generator's face_shapes option (paper 2's fix for dark images): the camera aims at the
shapes, the light shines from the camera, the CSV carries the camera so the images re-render,
and nothing changes while the option is off."""
import json

import numpy as np
import pytest

from sdfcore.dataset import DatasetOptions, generate, sample_scene
from sdfcore.dataset.batch_render import BatchRenderer
from sdfcore.dataset.generator import program_key
from sdfcore.dataset.options import preset_options
from sdfcore.dataset.sampling import apply_dataset_look, centroid


def test_camera_and_light_face_the_shapes():
    o = DatasetOptions(size=6, seed=4, resolution=(32, 32), face_shapes=True).validate()
    off = o.replace(face_shapes=False)
    for k in range(6):
        a, b = sample_scene(o, k), sample_scene(off, k)
        assert [s.dims for s in a.shapes] == [s.dims for s in b.shapes]   # same draws
        union = [s for s in a.shapes if int(s.op) == 0]
        want = np.mean([centroid(s.index, s.position, s.rotation, s.dims) for s in union], 0)
        assert np.allclose(a.camera.target, want, atol=1e-4)
        assert a.camera.position == b.camera.position
        view = np.subtract(a.camera.target, a.camera.position)
        assert np.allclose(a.light.direction, view / np.linalg.norm(view), atol=1e-4)
    # the factors preset keeps the camera on the grid's centre: position stays visible
    f = preset_options("factors", shapes=(13,), factor_levels=(1, 1, 3, 1), face_shapes=True,
                       seed=0)
    assert all(sample_scene(f, k).camera.target == (0.0, 0.0, 0.0) for k in range(3))


def test_option_is_validated_named_and_recorded(tmp_path, renderer):
    with pytest.raises(ValueError, match="face_shapes"):
        DatasetOptions(face_shapes=True, vary_light=True).validate()
    assert DatasetOptions().face_shapes is False
    from sdfcore.dataset.cli import register
    import argparse
    sub = argparse.ArgumentParser().add_subparsers()
    register(sub)
    assert "--face-shapes" in sub.choices["dataset"].format_help()
    o = DatasetOptions(size=4, seed=9, resolution=(32, 32), max_shapes=2, face_shapes=True)
    out = tmp_path / "ds"
    generate(o, out, renderer=BatchRenderer(renderer))
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["options"]["face_shapes"] is True
    header = (out / "dataset.csv").read_text().split("\n", 1)[0]
    assert "cam_tx" in header                       # the moved target is in the CSV
    from sdfcore.csvio import read_scenes
    from PIL import Image
    scenes = read_scenes(out / "dataset.csv")
    br = BatchRenderer(renderer)
    for name, sc in scenes.items():
        again = br.render([apply_dataset_look(sc, o)], 32, 32, program_key(o))[0][0]
        with Image.open(out / "images" / name) as im:
            assert np.abs(np.asarray(im.convert("RGB")).astype(int) - again).mean() < 0.5


def test_a_folder_made_before_the_option_still_resumes(tmp_path, renderer):
    o = DatasetOptions(size=3, seed=2, resolution=(16, 16), max_shapes=1)
    out = tmp_path / "old"
    generate(o, out, renderer=BatchRenderer(renderer))
    m = json.loads((out / "manifest.json").read_text())
    del m["options"]["face_shapes"]                 # as an older generator wrote it
    (out / "manifest.json").write_text(json.dumps(m))
    generate(o, out, renderer=BatchRenderer(renderer))       # no "other options" error
