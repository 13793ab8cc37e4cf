"""Mesh export as the user waits for it: whole processes, side by side in one run.

    .venv/bin/python bench/mesh.py --whole [--fogleman PATH] [--runs 5]
    (or FOGLEMAN_SDF=PATH; without a checkout of fogleman/sdf its rows are skipped with a message)

Rows: fogleman/sdf's README script (``sphere(1) & box(1.5)`` minus three orthogonal cylinders,
``f.save("out.stl", samples=2**24)``: voxel 0.0066, ~731k triangles, its default workers) against
``sdfnet export`` of the same scene at that voxel (STL), through the GLSL field (the default),
without the distance report (``--no-distances``), and through torch (SDFNET_MESH_FIELD=torch,
the previous path); then every ``examples/*.csv`` at the default resolution (OBJ), GLSL and torch.
Each row: median and minimum wall time of `runs` processes and the median CPU time of the child
(user + system, all threads: steadier than wall time on a shared machine). Bytecode is allowed
(PYTHONDONTWRITEBYTECODE unset; one untimed run first), as in a user's install. Then the field's
points per second at the band's own samples, GLSL against torch.
"""
from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
VOXEL = 0.0066                         # fogleman's spacing for 2^24 samples of this scene
FOG_SCRIPT = """import sys
sys.path.insert(0, {path!r})
from sdf import *
f = sphere(1) & box(1.5)
c = cylinder(0.5)
f -= c.orient(X) | c.orient(Y) | c.orient(Z)
f.save({out!r}, samples=2**24, verbose=False)
"""


def _env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env.update(extra)
    return env


def timed(command, env, runs: int) -> dict:
    """Median / min wall and median CPU seconds of `runs` processes (after one untimed run)."""
    subprocess.run(command, env=env, cwd=ROOT, check=True, capture_output=True)
    walls, cpus = [], []
    for _ in range(runs):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        subprocess.run(command, env=env, cwd=ROOT, check=True, capture_output=True)
        walls.append(time.perf_counter() - t)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return {"wall": statistics.median(walls), "min": min(walls), "cpu": statistics.median(cpus)}


def _stl_triangles(path) -> int:
    with open(path, "rb") as f:
        f.seek(80)
        return int(np.frombuffer(f.read(4), "<u4")[0])


def _readme_csv(folder: Path) -> Path:
    sys.path.insert(0, str(ROOT / "bench"))
    from mesh import scenes
    from sdfcore import csvio
    path = folder / "readme.csv"
    csvio.write_scene(path, scenes()["readme"])
    return path


def fogleman_path(option: str | None) -> Path | None:
    path = option or os.environ.get("FOGLEMAN_SDF")
    if path and (Path(path) / "sdf" / "core.py").exists():
        return Path(path)
    return None


def whole_process(fogleman: str | None, runs: int = 5) -> list[dict]:
    sdfnet = str(Path(sys.executable).with_name("sdfnet"))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        readme = _readme_csv(tmp)
        fog = fogleman_path(fogleman)
        cases = []
        if fog is None:
            print("fogleman/sdf: no checkout found (give --fogleman PATH or FOGLEMAN_SDF=PATH, "
                  "a folder holding sdf/core.py); its row is skipped")
        else:
            script = tmp / "fog.py"
            script.write_text(FOG_SCRIPT.format(path=str(fog), out=str(tmp / "fog.stl")))
            cases.append(("fogleman/sdf README script, STL", [sys.executable, str(script)], {},
                          tmp / "fog.stl"))
        out = str(tmp / "ours.stl")
        base = [sdfnet, "export", str(readme), "-o", out, "--voxel", str(VOXEL)]
        cases += [("sdfnet export, GLSL (default)", base, {}, out),
                  ("sdfnet export, GLSL, --no-distances", base + ["--no-distances"], {}, out),
                  ("sdfnet export, torch (previous)", base, {"SDFNET_MESH_FIELD": "torch"}, out)]
        for name, command, env, path in cases:
            r = timed(command, _env(**env), runs)
            r.update(case=name, triangles=_stl_triangles(path), scene="readme")
            rows.append(r)
            print(f"  {name:40s} wall {r['wall']:6.2f} s (min {r['min']:5.2f})  CPU "
                  f"{r['cpu']:5.2f} s  {r['triangles']:8d} tris", flush=True)
        for csv in sorted((ROOT / "examples").glob("*.csv")):
            for field in ("glsl", "torch"):
                command = [sdfnet, "export", str(csv), "-o", str(tmp / "e.obj")]
                r = timed(command, _env(SDFNET_MESH_FIELD=field), runs)
                r.update(case=f"{csv.stem} default resolution, {field}", scene=csv.stem,
                         field=field)
                rows.append(r)
                print(f"  {r['case']:40s} wall {r['wall']:6.2f} s (min {r['min']:5.2f})  CPU "
                      f"{r['cpu']:5.2f} s", flush=True)
    return rows


def points_per_second(resolution: int = 256, n: int = 2_000_000) -> list[tuple]:
    """(scene, points, GLSL Mpts/s, torch Mpts/s): the full fold at the GL band's samples,
    best of three; torch on two evaluation threads of one intra-op thread (its mesher's way)."""
    sys.path.insert(0, str(ROOT / "bench"))
    from mesh import scenes
    from sdfcore.mesh.field import SceneField, torch_threads
    from sdfcore.mesh.gl_field import GLField
    from sdfcore.mesh.grid import make_grid
    from sdfcore.mesh.sparse import LEAF, sparse_band
    out = []
    for name in ("bottle", "readme", "blend32"):
        scene = scenes()[name]
        grid = make_grid(scene, resolution=resolution, block=16)
        gl = GLField(scene)
        band = sparse_band(gl, grid)
        side = np.arange(LEAF + 1)
        lattice = np.stack(np.meshgrid(side, side, side, indexing="ij"), -1).reshape(-1, 3)
        pts = (grid.lo + (band.corner[:, None] + lattice[None]).reshape(-1, 3)[:n] * grid.voxel)
        pts = pts.astype(np.float32)
        torch_field = SceneField(scene)
        rates = []
        for f in (gl, torch_field):
            best = np.inf
            with torch_threads(1):
                for _ in range(3):
                    t = time.perf_counter()
                    f.distance(pts)
                    best = min(best, time.perf_counter() - t)
            rates.append(len(pts) / best / 1e6)
        torch_field.close()
        out.append((name, len(pts), *rates))
        print(f"  {name:8s} {len(pts):9d} band samples: GLSL {rates[0]:6.1f} Mpts/s, torch "
              f"{rates[1]:6.1f} Mpts/s ({rates[0] / rates[1]:.1f}x)", flush=True)
    return out


def main(fogleman: str | None, runs: int) -> None:
    print(f"whole processes, median of {runs} (load average {os.getloadavg()[0]:.1f} at start)")
    rows = whole_process(fogleman, runs)
    by = {r["case"]: r for r in rows}
    fog = by.get("fogleman/sdf README script, STL")
    if fog:
        for case in ("sdfnet export, GLSL (default)", "sdfnet export, GLSL, --no-distances",
                     "sdfnet export, torch (previous)"):
            r = by[case]
            print(f"  fogleman / {case}: wall {fog['wall'] / r['wall']:.1f}x (min "
                  f"{fog['min'] / r['min']:.1f}x), CPU {fog['cpu'] / r['cpu']:.1f}x")
    glsl = [r for r in rows if r.get("field") == "glsl"]
    if glsl:
        worst = max(glsl, key=lambda r: r["wall"])
        print(f"  examples at the default resolution, GLSL: slowest median {worst['wall']:.2f} s "
              f"wall ({worst['scene']}), {max(r['cpu'] for r in glsl):.2f} s CPU at most")
    print(f"points per second at the band's samples (load {os.getloadavg()[0]:.1f}):")
    points_per_second()
    print(f"load average at the end: {os.getloadavg()[0]:.1f}")
