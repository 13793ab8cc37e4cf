"""Dataset generator throughput: images/s at 64^2, 128^2, 256^2 for 1, 4 and 8 max shapes.

    .venv/bin/python bench/dataset.py [--images N] [--seconds S]

Each cell times `generate` end to end (sample, render the tile atlas, encode PNGs in threads,
write atomically, CSV and manifest) into a fresh temporary folder, after a warm-up that compiles
the dataset's program; "render" is the tile-atlas draw and readback alone, "full tiles" the
same without the per-tile scissor (what a plain draw per tile costs); "render CPU ms/img" is
the process's CPU time (llvmpipe's threads included) per rendered image, which a shared machine
distorts less than wall time (2 idle cores give at most 2000 / that images/s). Counts are random 1..max
as in the paper's default. The machine, its load and the GL renderer are printed with the table:
compare only numbers from one run.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def machine() -> str:
    cpu = platform.processor() or "cpu"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"{cpu}, {os.cpu_count()} cores, load average {load:.1f} at start"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--images", type=int, default=0,
                    help="images per cell (default: sized to ~2 s per cell)")
    ap.add_argument("--resolutions", default="64,128,256")
    ap.add_argument("--shapes", default="1,4,8")
    args = ap.parse_args()

    from sdfcore.dataset import DatasetOptions, generate, sample_scene
    from sdfcore.dataset.batch_render import BatchRenderer
    from sdfcore.dataset.generator import program_key
    from sdfcore.render import gl_context

    ctx = gl_context()
    print(f"machine: {machine()}")
    print(f"GL: {ctx.info.get('GL_RENDERER')}  (LP_NUM_THREADS={os.environ.get('LP_NUM_THREADS', 'default')})")
    print()
    head = f"{'res':>5} {'max shapes':>10} {'images':>7} {'generate img/s':>15} {'render img/s':>13} " \
           f"{'full tiles img/s':>17} {'render CPU ms/img':>18} {'KB/img':>7}"
    print(head)
    print("-" * len(head))
    br, plain = BatchRenderer(), BatchRenderer(scissor=False)
    for res in (int(v) for v in args.resolutions.split(",")):
        for m in (int(v) for v in args.shapes.split(",")):
            n = args.images or max(32, int(250 * (128 / res) ** 2 / (1 + m / 4)))
            o = DatasetOptions(size=n, max_shapes=m, seed=1, resolution=res).validate()
            key = program_key(o)
            scenes = [sample_scene(o, k) for k in range(n)]
            br.render(scenes[:2], res, res, key)          # compile + first draw
            plain.render(scenes[:2], res, res, key)
            t, c = time.perf_counter(), time.process_time()
            br.render(scenes, res, res, key)
            render = n / (time.perf_counter() - t)
            cpu_ms = (time.process_time() - c) / n * 1e3     # all threads, llvmpipe's included
            t = time.perf_counter()
            plain.render(scenes, res, res, key)
            full = n / (time.perf_counter() - t)
            with tempfile.TemporaryDirectory() as tmp:
                t = time.perf_counter()
                generate(o, Path(tmp) / "ds", renderer=br)
                gen = n / (time.perf_counter() - t)
                size = sum(p.stat().st_size for p in (Path(tmp) / "ds" / "images").iterdir())
            print(f"{res:>4}² {m:>10} {n:>7} {gen:>15.1f} {render:>13.1f} {full:>17.1f} "
                  f"{cpu_ms:>18.1f} {size / n / 1024:>7.1f}", flush=True)
    print(f"\nload average at the end: {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
