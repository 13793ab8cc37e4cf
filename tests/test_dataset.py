"""Dataset generator: determinism, shards, resume, the CSV's meaning, options, errors."""
import dataclasses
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


def without_shards(digest: dict) -> dict:
    return {k: v for k, v in digest.items() if not k.startswith("shards/")}


def test_shards_are_disjoint_and_their_union_is_the_dataset(dataset, tmp_path, batch):
    out, _ = dataset
    target = tmp_path / "sharded"
    seen = set()
    for i in range(3):
        manifest = generate(small(), target, shard=f"{i}/3", renderer=batch)
        names = {p.name for p in (target / "images").iterdir()}
        assert manifest["complete"] is (i == 2)
        assert (target / "dataset.csv").exists() is (i == 2)
        assert not (names - {image_name(k) for k in range(10)})
        new = names - seen
        assert len(new) == len(range(i * 10 // 3, (i + 1) * 10 // 3))
        seen |= names
    assert without_shards(tree_digest(out)) == without_shards(tree_digest(target))


def test_resume_keeps_finished_images_and_equals_an_uninterrupted_run(dataset, tmp_path, batch):
    out, _ = dataset
    target = tmp_path / "resumed"
    calls = []

    def die_after_first_batch(fraction, message):
        calls.append(fraction)
        if len(calls) == 2:           # 0.0 at the start, then after the first batch of 4
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        generate(small(), target, renderer=batch, batch=4, progress=die_after_first_batch)
    manifest = json.loads((target / "manifest.json").read_text())
    assert manifest["complete"] is False
    assert not (target / "dataset.csv").exists()
    first = sorted((target / "images").iterdir())
    assert 1 <= len(first) <= 8
    stamps = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in first}
    # debris of a run killed mid-write: a temp file and a truncated image
    (target / "images" / ".shape_9.png.tmp").write_bytes(b"\x89PNG half")
    (target / "images" / "shape_9.png").write_bytes(
        (out / "images" / "shape_9.png").read_bytes()[:50])
    manifest = generate(small(), target, renderer=batch, batch=4)
    assert manifest["complete"] is True
    for p in first:
        assert (p.stat().st_ino, p.stat().st_mtime_ns) == stamps[p.name], "redid a finished image"
    digest = tree_digest(target)
    assert not any(".tmp" in k for k in digest)
    assert without_shards(digest) == without_shards(tree_digest(out))


def test_other_options_in_an_existing_folder_are_refused(dataset):
    out, _ = dataset
    from sdfcore.dataset import DatasetError
    with pytest.raises(DatasetError, match="differs in: seed"):
        generate(small(seed=12), out)
    with pytest.raises(DatasetError, match="max_shapes"):
        generate(small(max_shapes=2), out)


def test_unwritable_path_fails_clearly_and_writes_nothing(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OSError, match="cannot write the dataset"):
        generate(small(), blocker / "ds")
    with pytest.raises(Exception, match="not a folder"):
        generate(small(), blocker)
    assert blocker.read_text() == "x"


def test_full_disk_leaves_an_incomplete_dataset_then_resumes(tmp_path, batch, monkeypatch,
                                                             dataset):
    import errno
    from sdfcore.dataset import generator
    real_open = open
    written = []

    def fake_open(path, mode="r", *a, **kw):
        if "w" in mode and str(path).endswith(".png.tmp"):
            written.append(path)
            if len(written) > 3:
                raise OSError(errno.ENOSPC, "No space left on device")
        return real_open(path, mode, *a, **kw)

    monkeypatch.setattr(generator, "open", fake_open, raising=False)
    target = tmp_path / "full"
    with pytest.raises(OSError, match="disk full"):
        generate(small(), target, renderer=batch, workers=1)
    assert json.loads((target / "manifest.json").read_text())["complete"] is False
    assert not (target / "dataset.csv").exists()
    assert not list((target / "images").glob(".*.tmp"))
    monkeypatch.undo()
    generate(small(), target, renderer=batch)
    assert without_shards(tree_digest(target)) == without_shards(tree_digest(dataset[0]))


def test_cli_generates_and_reports_bad_options(tmp_path, capsys):
    from sdfcore.cli import main
    assert main(["dataset", "--out", str(tmp_path / "c"), "--size", "3", "--seed", "2",
                 "--resolution", "24", "--shapes", "sphere,box", "--no-orientation"]) == 0
    rows = (tmp_path / "c" / "dataset.csv").read_text().splitlines()[1:]
    assert {r.split(",")[1] for r in rows} <= {"2", "13"}
    assert main(["dataset", "--out", str(tmp_path / "d"), "--size", "0"]) == 2
    err = capsys.readouterr().err
    assert "'size'" in err and not (tmp_path / "d").exists()
    assert main(["dataset", "--out", str(tmp_path / "e"), "--shapes", "999"]) == 2
    assert "unknown shape index 999" in capsys.readouterr().err


def test_scissor_changes_no_pixel_and_tile_position_hardly_any(renderer):
    o = small(size=12, max_shapes=4, blend_range=(0.0, 0.5), vary_camera=True)
    scenes = [sample_scene(o, k) for k in range(12)]
    key = program_key(o)
    cut = BatchRenderer(renderer).render(scenes, *RES, key)[0]
    whole = BatchRenderer(renderer, scissor=False).render(scenes, *RES, key)[0]
    moved = BatchRenderer(renderer).render(scenes, *RES, key, tiles=list(range(40, 52)))[0]
    assert np.array_equal(cut, whole)
    assert len({im.tobytes() for im in cut}) == 12          # twelve different pictures
    # elsewhere in the atlas, interpolated ray directions can differ in the last bits: a level
    # or two on a few pixels. That is why generate pins image k to tile k % tiles.
    diff = np.abs(cut.astype(int) - moved)
    assert diff.max() <= 3 and (diff.max(-1) > 0).mean() < 0.05


def test_type_block_programs_draw_what_the_one_program_draws(renderer):
    o = small(size=16, max_shapes=4, blend_range=(0.0, 0.5), vary_camera=True)
    scenes = [sample_scene(o, k) for k in range(16)]
    key = program_key(o)
    blocked = BatchRenderer(renderer)
    keys = {blocked.scene_key(key, sc) for sc in scenes}
    assert len(keys) > 1 and any(len(k.types) < len(key.types) for k in keys)
    for sc in scenes:                       # every type of the image is in its program
        assert {s.index for s in sc.shapes} <= set(blocked.scene_key(key, sc).types)
    one = blocked.render(scenes, *RES, dataclasses.replace(key, blocks=1))[0]
    assert np.array_equal(blocked.render(scenes, *RES, key)[0], one)


def test_preview_matches_the_written_images(dataset):
    from sdfcore.dataset import preview_images
    out, _ = dataset
    ims = preview_images(small(), count=4, start=3)
    for j, im in enumerate(ims):
        assert np.array_equal(im, load_png(out / "images" / image_name(3 + j)))


def test_cancel_stops_between_batches_and_leaves_a_resumable_folder(tmp_path, batch, dataset):
    from sdfcore.jobs import CancelToken, Cancelled
    token = CancelToken()
    seen = []

    def progress(fraction, message):
        seen.append(fraction)
        if fraction > 0:
            token.cancel()

    with pytest.raises(Cancelled):
        generate(small(), tmp_path / "c", renderer=batch, batch=3, progress=progress,
                 cancel=token)
    assert len(list((tmp_path / "c" / "images").iterdir())) == 3
    assert not (tmp_path / "c" / "dataset.csv").exists()
    fractions = []
    generate(small(), tmp_path / "c", renderer=batch, progress=lambda f, m: fractions.append(f))
    assert fractions[-1] == 1.0 and fractions == sorted(fractions)
    assert without_shards(tree_digest(tmp_path / "c")) == without_shards(tree_digest(dataset[0]))


def test_a_folder_of_foreign_images_is_not_taken_for_finished_work(tmp_path):
    from sdfcore.dataset import DatasetError
    (tmp_path / "old" / "images").mkdir(parents=True)
    (tmp_path / "old" / "images" / "shape_0.png").write_bytes(b"not ours")
    with pytest.raises(DatasetError, match="no manifest.json"):
        generate(small(), tmp_path / "old")
    assert (tmp_path / "old" / "images" / "shape_0.png").read_bytes() == b"not ours"


def test_shards_across_atlas_blocks_match_byte_for_byte(tmp_path, batch):
    from sdfcore.dataset.batch_render import atlas_grid
    o = small(size=300, resolution=(16, 16))
    cols, rows = atlas_grid(16, 16)
    assert cols * rows < 300                       # more than one atlas, a shard edge inside one
    generate(o, tmp_path / "one", renderer=batch)
    for i in range(2):
        generate(o, tmp_path / "two", shard=(i, 2), renderer=batch, batch=100)
    assert without_shards(tree_digest(tmp_path / "one")) == \
        without_shards(tree_digest(tmp_path / "two"))
