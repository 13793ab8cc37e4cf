"""Dataset generator: determinism, shards, resume, the CSV's meaning, options, errors."""
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from sdfcore import primitives as prims
from sdfcore.csvio import COLUMNS, read_scenes
from sdfcore.dataset import DatasetOptions, generate, image_name, sample_scene
from sdfcore.dataset.batch_render import BatchRenderer
from sdfcore.dataset.generator import program_key
from sdfcore.dataset.sampling import apply_dataset_look

RES = (40, 32)


@pytest.fixture(scope="module")
def batch(renderer):
    return BatchRenderer(renderer)


def small(**kw) -> DatasetOptions:
    base = dict(size=10, seed=11, resolution=RES, max_shapes=3)
    base.update(kw)
    return DatasetOptions(**base).validate()


def tree_digest(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def load_png(path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


@pytest.fixture(scope="module")
def dataset(tmp_path_factory, batch):
    out = tmp_path_factory.mktemp("ds") / "a"
    manifest = generate(small(), out, renderer=batch)
    return out, manifest


def test_layout_and_manifest(dataset):
    out, manifest = dataset
    assert manifest["complete"] is True
    assert sorted(p.name for p in (out / "images").iterdir()) == sorted(
        image_name(k) for k in range(10))
    assert (out / "random_seed.txt").read_text() == "Seed: 11\n"
    on_disk = json.loads((out / "manifest.json").read_text())
    assert on_disk["options"] == small().to_dict()
    assert DatasetOptions.from_dict(on_disk["options"]) == small()
    assert on_disk["versions"]["gl_renderer"]
    assert on_disk["counts"]["rows"] == sum(len(sample_scene(small(), k).shapes)
                                            for k in range(10))
    assert load_png(out / "images" / "shape_0.png").shape == (RES[1], RES[0], 3)


def test_determinism_byte_identical(dataset, tmp_path, batch):
    out, _ = dataset
    generate(small(), tmp_path / "b", renderer=batch)
    assert tree_digest(out) == tree_digest(tmp_path / "b")


def test_csv_header_and_values_rerender_same_pixels(dataset, batch, renderer):
    out, _ = dataset
    header = (out / "dataset.csv").read_text().split("\n", 1)[0]
    assert header == ",".join(COLUMNS) + ",blend"
    scenes = read_scenes(out / "dataset.csv")
    assert list(scenes) == [image_name(k) for k in range(10)]
    options = small()
    for name, sc in scenes.items():
        want = sample_scene(options, int(name[6:-4]))
        assert [(s.index, int(s.op), s.dims, s.position, s.rotation, s.hsv) for s in sc.shapes] \
            == [(s.index, int(s.op), s.dims, s.position, s.rotation, s.hsv) for s in want.shapes]
    looks = [apply_dataset_look(sc, options) for sc in scenes.values()]
    images = batch.render(looks, *RES, program_key(options))[0]
    for k, im in enumerate(images):
        assert np.array_equal(im, load_png(out / "images" / image_name(k)))
    # the scene-specialised renderer draws the same picture from the CSV's values
    for k in (0, 3, 7):
        ref = renderer.render(looks[k], *RES).colour.astype(int)
        diff = np.abs(ref - images[k])
        assert (diff > 24).mean() < 0.01, k
        assert diff.mean() < 1.5, k
