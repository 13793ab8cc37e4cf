"""`--ray`: shards as Ray tasks on a small local Ray instance give the unsharded dataset."""
import hashlib

import pytest

from sdfcore.dataset import DatasetOptions, generate
from sdfcore.dataset.batch_render import BatchRenderer





def digest(root):
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file() and p.parent.name != "shards"}


def test_ray_shards_equal_the_local_run(tmp_path, renderer):
    from sdfcore.dataset.cluster import generate_on_ray
    o = DatasetOptions(size=9, seed=21, resolution=24, max_shapes=3)
    generate(o, tmp_path / "local", renderer=BatchRenderer(renderer))
    manifest = generate_on_ray(o, tmp_path / "ray", address="local", shards=3,
                               init_kwargs={"num_cpus": 2, "include_dashboard": False})
    assert manifest["complete"] is True
    assert sorted(p.name for p in (tmp_path / "ray" / "shards").iterdir()) == \
        [f"part-{i}-of-3.csv" for i in range(3)]
    assert digest(tmp_path / "local") == digest(tmp_path / "ray")


def test_missing_ray_is_a_clear_error(monkeypatch):
    import builtins
    from sdfcore.dataset import cluster
    real = builtins.__import__

    def no_ray(name, *a, **kw):
        if name == "ray":
            raise ImportError("No module named 'ray'")
        return real(name, *a, **kw)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    with pytest.raises(RuntimeError, match=r"pip install 'sdfnet\[cluster\]'"):
        cluster.import_ray()


def test_preparing_the_folder_leaves_other_shards_probes_alone(tmp_path):
    """Shards prepare one folder at once: each writability probe is the process's own (a
    shared probe name let one shard delete another's: a FileNotFoundError in a Ray task)."""
    from sdfcore.dataset.generator import _prepare
    out = tmp_path / "d"
    out.mkdir()
    theirs = out / ".write_test"          # another shard's probe, in flight
    theirs.write_bytes(b"ok")
    o = DatasetOptions(size=3, seed=5, resolution=16)
    _prepare(o, out, None)
    _prepare(o, out, None)                 # and again on the prepared folder
    assert theirs.read_bytes() == b"ok"
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".write_test")) == [".write_test"]
