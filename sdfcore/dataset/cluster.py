"""`--ray ADDRESS`: the shards of one dataset as Ray tasks (optional extra `sdfnet[cluster]`).

The driver creates OUT and its manifest (so every task agrees on the seed), submits one task
per shard, and finalizes once all are done. Each task is ``generate(options, OUT, shard=i/n)``
in a worker with its own EGL context, so OUT must be a folder every node can write (a shared
filesystem). A failed or cancelled task leaves its finished images; running the same command
again resumes, as without Ray.
"""
from __future__ import annotations

import os
from pathlib import Path

from ..jobs import Cancelled, check, no_progress
from .options import DatasetOptions

INSTALL_HINT = ("--ray needs the Ray package: pip install 'sdfnet[cluster]' (or pip install ray)")


def import_ray():
    try:
        import ray
    except ImportError as e:
        raise RuntimeError(f"{INSTALL_HINT} ({e})") from None
    return ray


def _run_shard(options: dict, out_dir: str, shard: tuple[int, int]) -> int:
    from .generator import generate
    generate(DatasetOptions.from_dict(options), out_dir, shard=shard, workers=1)
    return shard[0]


def generate_on_ray(options: DatasetOptions, out_dir, *, address: str = "auto",
                    shards: int | None = None, progress=None, cancel=None,
                    init_kwargs: dict | None = None) -> dict:
    """Run every shard as a Ray task; returns the finished manifest.

    address: 'local' starts a local Ray instance, anything else is passed to ``ray.init``
    ('auto' joins the cluster this machine belongs to, 'ray://host:10001' a remote one).
    """
    from .generator import _prepare, finalize
    ray = import_ray()
    progress = progress or no_progress
    options = options.validate()
    out = Path(out_dir)
    try:
        from ..render import gl_context
        ctx = gl_context()
    except RuntimeError:      # a head node without EGL can still drive the cluster
        ctx = None
    options = _prepare(options, out, ctx)
    started = not ray.is_initialized()
    if started:
        kw = dict(init_kwargs or {})
        kw.setdefault("ignore_reinit_error", True)
        kw.setdefault("log_to_driver", False)
        # workers import sdfcore from where the driver does
        pkg_root = str(Path(__file__).resolve().parents[2])
        kw.setdefault("runtime_env", {"env_vars": {
            "PYTHONPATH": os.pathsep.join(p for p in (pkg_root, os.environ.get("PYTHONPATH"))
                                          if p)}})
        ray.init(address=None if address == "local" else address, **kw)
    try:
        n = shards or max(1, 2 * int(ray.cluster_resources().get("CPU", 1)))
        n = max(1, min(n, options.size))
        task = ray.remote(num_cpus=1, max_retries=1)(_run_shard)
        pending = [task.remote(options.to_dict(), str(out), (i, n)) for i in range(n)]
        done = 0
        progress(0.0, f"{n} shards submitted")
        while pending:
            if cancel is not None and cancel.is_set():
                for ref in pending:
                    ray.cancel(ref)
                check(cancel)
            ready, pending = ray.wait(pending, num_returns=1, timeout=0.5)
            for ref in ready:
                ray.get(ref)            # re-raises a task's error here
                done += 1
                progress(done / n * 0.98, f"{done} of {n} shards")
        manifest = finalize(out)
        progress(1.0, "done")
        return manifest
    except Cancelled:
        raise
    finally:
        if started:
            ray.shutdown()
