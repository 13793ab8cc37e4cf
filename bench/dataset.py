"""Dataset generator throughput: images/s at 64^2, 128^2, 256^2 for 1, 4 and 8 max shapes.

    .venv/bin/python bench/dataset.py [--images N] [--resolutions 64,128,256] [--shapes 1,4,8]
                                      [--no-old]

Each cell times, on the same scenes, in one run:
- "generate": `generate` end to end (sample, render the tile atlases, encode PNGs in threads,
  write atomically, CSV and manifest) into a fresh temporary folder, after a warm-up that
  compiles the dataset's programs; img/s and CPU ms per image (the process's CPU time, all
  threads: llvmpipe's, the PNG pool's and Python's); each measurement is the best of
  --repeat runs (2), since other jobs on a shared machine only ever add time;
- "render": the tile-atlas draws and read-back alone (`BatchRenderer.render`);
- "old": session 1's generator and slot program (git 709027a: one program of every type,
  bounding-sphere culling, sequential draw/read-back/encode, Pillow PNGs), loaded from git, so
  the ratio is measured on this machine in this run (skipped with --no-old or without git).

CPU ms per image predicts throughput on an idle machine (2 cores: at most 2000 / that images/s)
and a shared machine distorts it less than wall time. Counts are random 1..max as in the
paper's default. The machine, its load and the GL renderer are printed with the table.
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
OLD_COMMIT = "709027a"          # session 1's dataset generator


def machine() -> str:
    cpu = platform.processor() or "cpu"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, load average {load():.1f} at start"


def load() -> float:
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")


def old_modules():
    """Session 1's batch_render and generator as modules of sdfcore.dataset (or None)."""
    mods = {}
    for name in ("batch_render", "generator"):
        try:
            src = subprocess.run(["git", "show", f"{OLD_COMMIT}:sdfcore/dataset/{name}.py"],
                                 cwd=ROOT, capture_output=True, text=True, check=True).stdout
        except (OSError, subprocess.CalledProcessError):
            return None
        full = f"sdfcore.dataset._old_{name}"
        spec = importlib.util.spec_from_loader(full, loader=None)
        mod = importlib.util.module_from_spec(spec)
        mod.__package__ = "sdfcore.dataset"
        mod.__file__ = str(ROOT / "sdfcore" / "dataset" / f"{name}.py")
        sys.modules[full] = mod                 # dataclasses look their module up
        exec(compile(src, f"{OLD_COMMIT}:{name}.py", "exec"), mod.__dict__)
        mods[name] = mod
    return mods


REPEAT = 2


def timed(fn, n: int) -> tuple[float, float]:
    """(images/s, CPU ms per image) of fn(): the best of REPEAT runs (other jobs only add)."""
    best = (0.0, float("inf"))
    for _ in range(REPEAT):
        t, c = time.perf_counter(), time.process_time()
        fn()
        best = (max(best[0], n / (time.perf_counter() - t)),
                min(best[1], (time.process_time() - c) / n * 1e3))
    return best


def generate_cell(gen_fn, o, br, n):
    with tempfile.TemporaryDirectory() as tmp:
        gen_fn(o.replace(size=min(4, o.size)), Path(tmp) / "warm", renderer=br)
        runs = iter(range(REPEAT))
        rate, cpu = timed(lambda: gen_fn(o, Path(tmp) / f"ds{next(runs)}", renderer=br), n)
        size = sum(p.stat().st_size for p in (Path(tmp) / "ds0" / "images").iterdir())
    return rate, cpu, size / n / 1024


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--images", type=int, default=0,
                    help="images per cell (default: sized to ~2 s per cell)")
    ap.add_argument("--resolutions", default="64,128,256")
    ap.add_argument("--shapes", default="1,4,8")
    ap.add_argument("--no-old", action="store_true", help="skip session 1's generator")
    ap.add_argument("--repeat", type=int, default=REPEAT, help="runs per measurement (best kept)")
    args = ap.parse_args()
    globals()["REPEAT"] = max(1, args.repeat)

    from sdfcore.dataset import DatasetOptions, generate, sample_scene
    from sdfcore.dataset.batch_render import BatchRenderer
    from sdfcore.dataset.generator import program_key
    from sdfcore.render import gl_context, default_renderer

    ctx = gl_context()
    old = None if args.no_old else old_modules()
    print(f"machine: {machine()}")
    print(f"GL: {ctx.info.get('GL_RENDERER')}  (LP_NUM_THREADS="
          f"{os.environ.get('LP_NUM_THREADS', 'default')})")
    print()
    head = (f"{'res':>5} {'max':>4} {'images':>6} | {'generate':>8} {'CPU ms':>7} | "
            f"{'render':>7} {'CPU ms':>7} | {'old gen':>7} {'CPU ms':>7} {'old render':>10} "
            f"{'CPU ms':>7} | {'KB/img':>6}")
    print(head)
    print(f"{'':>5} {'shp':>4} {'':>6} | {'img/s':>8} {'/img':>7} | {'img/s':>7} {'/img':>7} | "
          f"{'img/s':>7} {'/img':>7} {'img/s':>10} {'/img':>7} |")
    print("-" * len(head))
    br = BatchRenderer()
    old_br = old["batch_render"].BatchRenderer(default_renderer()) if old else None
    for res in (int(v) for v in args.resolutions.split(",")):
        for m in (int(v) for v in args.shapes.split(",")):
            n = args.images or max(64, int(400 * (128 / res) ** 2 / (1 + m / 4)))
            o = DatasetOptions(size=n, max_shapes=m, seed=1, resolution=res).validate()
            key = program_key(o)
            scenes = [sample_scene(o, k) for k in range(n)]
            br.render(scenes, res, res, key)                  # compile every program it needs
            render, render_cpu = timed(lambda: br.render(scenes, res, res, key), n)
            gen, gen_cpu, kb = generate_cell(generate, o, br, n)
            cols = f"{'-':>7} {'-':>7} {'-':>10} {'-':>7}"
            if old_br is not None:
                old_br.render(scenes[:2], res, res, key)
                o_render, o_render_cpu = timed(lambda: old_br.render(scenes, res, res, key), n)
                o_gen, o_gen_cpu, _ = generate_cell(old["generator"].generate, o, old_br, n)
                cols = f"{o_gen:>7.1f} {o_gen_cpu:>7.1f} {o_render:>10.1f} {o_render_cpu:>7.1f}"
            print(f"{res:>4}² {m:>4} {n:>6} | {gen:>8.1f} {gen_cpu:>7.1f} | {render:>7.1f} "
                  f"{render_cpu:>7.1f} | {cols} | {kb:>6.1f}", flush=True)
    print(f"\nload average at the end: {load():.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
