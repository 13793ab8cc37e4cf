"""Mesh export benchmark: narrow band vs a dense grid, same evaluator, same run, same machine.

    .venv/bin/python bench/mesh.py [--quick] [--chart docs/mesh_bench.png]

For each scene and resolution: our mesher ("band": sparse narrow band + compiled marching
cubes + colours and normals), the previous version of it ("numpy", commit OLD_COMMIT: the same
band and marching cubes as numpy array passes; its sdfcore/mesh run over this tree's evaluator,
in a subprocess, same machine, same run), and the dense baseline (every grid sample through the
same torch evaluator, one scikit-image marching_cubes on the whole volume; no colours or
normals). Meshes are scored against the same true-surface samples: Hausdorff and Chamfer-L1
against the analytic SDF. Peak memory is the process's peak resident size above its size before
the case, sampled every 5 ms (torch's buffers included). "mesh s" / "mesh cpu" are the wall and
process time of the band and marching cubes (what fogleman/sdf's figure covers: it makes neither
colours nor normals), "time s" / "cpu s" the whole mesh with colours and normals; CPU time
(process_time, all threads) is shown beside wall time because this 2-core machine is shared.
"vs fogleman": fogleman/sdf's README scene at 2^24 samples (~256^3) takes 2.8-5.3 s on a 2-core
CPU as an unwelded soup (a figure from shared/reference/anchors.md, not a run here), divided by
the mesh wall time of the README scene at 256 here.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from sdfcore.scene import Op, Scene, Shape  # noqa: E402

FOGLEMAN_256 = (2.8, 5.3)
OLD_COMMIT = "3c2c0235678170b114f7e5824dd4604495890918"     # session 2's numpy band + marching cubes


def scenes() -> dict[str, Scene]:
    sphere = Scene([Shape.of(2, slots={"a": 1.0})], name="sphere")
    bottle = Scene([
        Shape.of(0, slots={"a": 1.5, "b": 1.6}, position=(0, -1.4, 0), rgb=(0.2, 0.55, 0.3)),
        Shape.of(1, slots={"a": 0.8, "b": 1.5, "c": 0.55}, position=(0, 1.0, 0),
                 rgb=(0.25, 0.65, 0.4)),
        Shape.of(0, slots={"a": 0.55, "b": 0.7}, position=(0, 2.5, 0), rgb=(0.85, 0.7, 0.3)),
    ], name="bottle")
    cyl = {"a": 0.5, "b": 1.5}
    readme = Scene([            # fogleman/sdf README: sphere(1) & box(1.5) - 3 cylinders(0.5)
        Shape.of(2, slots={"a": 1.0}, rgb=(0.9, 0.3, 0.2)),
        Shape.of(13, slots={"a": 0.75}, op=Op.INTERSECT, rgb=(0.2, 0.4, 0.9)),
        Shape.of(0, slots=cyl, op=Op.SUBTRACT, rgb=(0.2, 0.8, 0.3)),
        Shape.of(0, slots=cyl, rotation=(90, 0, 0), op=Op.SUBTRACT, rgb=(0.2, 0.8, 0.3)),
        Shape.of(0, slots=cyl, rotation=(0, 0, 90), op=Op.SUBTRACT, rgb=(0.2, 0.8, 0.3)),
    ], name="readme")
    rng = np.random.default_rng(7)
    blobs = Scene([Shape.of(2, slots={"a": float(rng.uniform(0.25, 0.5))},
                            position=tuple(float(v) for v in rng.uniform(-1.5, 1.5, 3)),
                            blend=0.25, rgb=tuple(float(v) for v in rng.random(3)))
                   for _ in range(32)], name="blend32")
    return {"sphere": sphere, "bottle": bottle, "readme": readme, "blend32": blobs}


class PeakRSS:
    """Peak resident memory above the starting size, sampled by a thread."""

    def __enter__(self):
        self.page = os.sysconf("SC_PAGE_SIZE")
        self.base = self.peak = self._rss()
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._watch, daemon=True)
        self.thread.start()
        return self

    def _rss(self) -> int:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * self.page

    def _watch(self):
        while not self.stop.is_set():
            self.peak = max(self.peak, self._rss())
            time.sleep(0.005)

    def __exit__(self, *exc):
        self.stop.set()
        self.thread.join()
        self.peak = max(self.peak, self._rss())
        self.mb = (self.peak - self.base) / 2 ** 20


def ours(scene, resolution, **options):
    from sdfcore.mesh.api import build
    with PeakRSS() as mem:
        t, c = time.perf_counter(), time.process_time()
        # the torch field and the compiled band: what this table has always measured (the
        # GLSL path's figures are whole processes: --whole)
        options = {"evaluator": "torch", **options}
        mesh, report = build(scene, resolution=resolution, measure=False, **options)
        seconds = time.perf_counter() - t
    report["cpu_total"] = time.process_time() - c
    report["cpu_mesh"] = report["cpu_s"]["band"] + report["cpu_s"]["extract"]
    report["wall_mesh"] = report["time_s"]["band"] + report["time_s"]["extract"]
    from sdfcore.mesh.quality import topology
    report.update(topology(np.asarray(mesh.vertices), np.asarray(mesh.faces)))   # untimed
    return np.asarray(mesh.vertices), np.asarray(mesh.faces), seconds, mem.mb, report


def dense(scene, resolution):
    """Every sample of the same grid through the same evaluator, then one marching_cubes."""
    from skimage.measure import marching_cubes
    from sdfcore.mesh.field import SceneField, torch_threads
    from sdfcore.mesh.grid import make_grid
    with PeakRSS() as mem:
        t, c = time.perf_counter(), time.process_time()
        field = SceneField(scene)
        grid = make_grid(scene, resolution=resolution, block=16)
        n = grid.cells + 1
        volume = np.empty(tuple(int(v) for v in n), np.float32)
        yz = np.stack(np.meshgrid(grid.lo[1] + np.arange(n[1]) * grid.voxel,
                                  grid.lo[2] + np.arange(n[2]) * grid.voxel, indexing="ij"),
                      -1).reshape(-1, 2)
        with torch_threads(1):
            for i in range(int(n[0])):
                pts = np.concatenate([np.full((len(yz), 1), grid.lo[0] + i * grid.voxel), yz], 1)
                volume[i] = field.distance(pts).reshape(int(n[1]), int(n[2]))
        v, f, _, _ = marching_cubes(volume, 0.0, gradient_direction="descent")
        seconds = time.perf_counter() - t
    cpu = time.process_time() - c
    del volume
    return grid.lo + v.astype(float) * grid.voxel, f.astype(np.int64), (seconds, cpu), mem.mb, grid


_OLD_SCRIPT = r"""
import json, os, pickle, sys, threading, time
sys.path.insert(0, sys.argv[1])
import numpy as np, torch
torch.set_num_threads(1)
from sdfcore.mesh.api import build
{peak}
cases = pickle.load(open(sys.argv[2], "rb"))
build(cases[0][0], resolution=32, measure=False)
for scene, res in cases:
    with PeakRSS() as mem:
        t, c = time.perf_counter(), time.process_time()
        mesh, rep = build(scene, resolution=res, measure=False)
        wall = time.perf_counter() - t
    cpu = time.process_time() - c
    np.savez(os.path.join(sys.argv[3], f"{{scene.name}}_{{res}}.npz"), v=mesh.vertices, f=mesh.faces)
    print(json.dumps(dict(scene=scene.name, res=res, wall=wall, cpu=cpu, mb=mem.mb,
                          wall_mesh=rep["time_s"]["band"] + rep["time_s"]["extract"],
                          cpu_mesh=rep["cpu_s"]["band"] + rep["cpu_s"]["extract"],
                          samples=rep["samples_evaluated"], tris=len(mesh.faces))), flush=True)
"""


def old_path(cases):
    """{(scene, res): (result, vertices, faces)} from the previous mesher (OLD_COMMIT's
    sdfcore/mesh over HEAD's sdfcore), run in a subprocess; {} where git cannot give it."""
    import inspect
    import json
    import pickle
    import shutil
    import subprocess
    import tempfile
    repo = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as tmp:
        for commit, part in (("HEAD", "sdfcore"), (OLD_COMMIT, "sdfcore/mesh")):
            archive = subprocess.run(["git", "-C", str(repo), "archive", commit, part],
                                     capture_output=True)
            if archive.returncode:
                print(f"(old mesher unavailable: {archive.stderr.decode().strip()})")
                return {}
            if part == "sdfcore/mesh":
                shutil.rmtree(Path(tmp) / part)
            subprocess.run(["tar", "-x", "-C", tmp], input=archive.stdout, check=True)
        with open(Path(tmp) / "cases.pkl", "wb") as fh:
            pickle.dump(cases, fh)
        script = _OLD_SCRIPT.format(peak=inspect.getsource(PeakRSS))
        run = subprocess.run([sys.executable, "-c", "import os\n" + script, tmp,
                              str(Path(tmp) / "cases.pkl"), tmp],
                             capture_output=True, text=True)
        if run.returncode:
            print(f"(old mesher failed: {run.stderr.strip()[-400:]})")
            return {}
        out = {}
        for line in run.stdout.splitlines():
            r = json.loads(line)
            mesh = np.load(Path(tmp) / f"{r['scene']}_{r['res']}.npz")
            out[r["scene"], r["res"]] = (r, mesh["v"], mesh["f"])
        return out


def score(scene, resolution, meshes):
    """Hausdorff / Chamfer of each (vertices, faces) against one set of true-surface samples."""
    from sdfcore.mesh import quality
    from sdfcore.mesh.band import build_band
    from sdfcore.mesh.field import SceneField, torch_threads
    from sdfcore.mesh.grid import make_grid
    field = SceneField(scene)
    grid = make_grid(scene, resolution=resolution, block=16)
    with torch_threads(1):
        truth = quality.true_surface(field, build_band(field, grid).voxels, grid, 20_000)
        return [quality.measure(field, v, f, truth, grid.voxel, 20_000) for v, f in meshes], grid


def machine() -> str:
    model = platform.processor() or "cpu"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg()
    return (f"{model}, {os.cpu_count()} cores, load average {load[0]:.1f} at start, "
            f"Python {platform.python_version()}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="64 and 128 only")
    ap.add_argument("--whole", action="store_true",
                    help="only the whole-process rows (bench/mesh_whole.py): sdfnet export "
                         "against fogleman/sdf's script, every example at the default resolution")
    ap.add_argument("--fogleman", help="a checkout of fogleman/sdf (default: $FOGLEMAN_SDF)")
    ap.add_argument("--runs", type=int, default=5, help="processes per whole-process row")
    ap.add_argument("--chart", default=str(Path(__file__).resolve().parents[1] / "docs" /
                                           "mesh_bench.png"))
    args = ap.parse_args(argv)
    print(f"machine: {machine()}")
    if args.whole:
        import mesh_whole
        mesh_whole.main(args.fogleman, args.runs)
        return 0
    plan = {"sphere": [64, 128, 256, 512], "bottle": [64, 128, 256],
            "readme": [64, 128, 256, 512], "blend32": [64, 128, 256]}
    dense_max = {"sphere": 512, "bottle": 256, "readme": 256, "blend32": 256}
    old_max = {"sphere": 256, "bottle": 256, "readme": 256, "blend32": 256}
    if args.quick:
        plan = {k: [64, 128] for k in plan}
    all_scenes = scenes()
    ours(all_scenes["sphere"], 32)           # warm up imports and torch kernels
    old_cases = [(all_scenes[n], r) for n, rs in plan.items() for r in rs if r <= old_max[n]]
    t = time.perf_counter()
    old = old_path(old_cases) if old_cases else {}
    print(f"(previous mesher, {len(old)} cases in a subprocess: {time.perf_counter() - t:.0f} s)")
    rows = []
    header = (f"{'scene':8s} {'res':>4s} {'method':7s} {'time s':>7s} {'cpu s':>6s} "
              f"{'mesh s':>7s} {'mesh cpu':>8s} {'peak MB':>8s} {'samples':>10s} {'tris':>8s} "
              f"{'weld':>5s} {'H vox':>6s} {'Hausdorff':>9s} {'Chamfer':>9s} {'vs dense':>8s} "
              f"{'vs prev':>7s} {'vs fogleman':>11s}")
    print(header)
    print("-" * len(header))
    lo, hi = FOGLEMAN_256
    for name, resolutions in plan.items():
        scene = all_scenes[name]
        for res in resolutions:
            v, f, t_ours, mb_ours, rep = ours(scene, res)
            entries = [dict(method="band", time=t_ours, cpu=rep["cpu_total"],
                            mesh_time=rep["wall_mesh"], mesh_cpu=rep["cpu_mesh"], mb=mb_ours,
                            samples=rep["samples_evaluated"], tris=len(f),
                            welded=rep["watertight"], mesh=(v, f))]
            if (name, res) in old:
                r, ov, of = old[name, res]
                entries.append(dict(method="numpy", time=r["wall"], cpu=r["cpu"],
                                    mesh_time=r["wall_mesh"], mesh_cpu=r["cpu_mesh"], mb=r["mb"],
                                    samples=r["samples"], tris=r["tris"], welded=True,
                                    mesh=(ov, of)))
            if res <= dense_max[name]:
                dv, df, (t_dense, c_dense), mb_dense, grid = dense(scene, res)
                entries.append(dict(method="dense", time=t_dense, cpu=c_dense, mesh_time=t_dense,
                                    mesh_cpu=c_dense, mb=mb_dense, samples=grid.dense_samples(),
                                    tris=len(df), welded=None, mesh=(dv, df)))
            scores, grid = score(scene, res, [e["mesh"] for e in entries])
            base = {e["method"]: e for e in entries}
            for e, sc in zip(entries, scores):
                vs_dense = vs_old = vs_fogleman = ""
                if e["method"] == "band" and "dense" in base:
                    vs_dense = f"{base['dense']['cpu'] / e['cpu']:7.1f}x"
                if e["method"] == "band" and "numpy" in base:
                    vs_old = f"{base['numpy']['cpu'] / e['cpu']:6.1f}x"
                if name == "readme" and res == 256:
                    vs_fogleman = f"{lo / e['mesh_time']:.1f}-{hi / e['mesh_time']:.1f}x"
                welded = "yes" if e["welded"] else ("-" if e["welded"] is None else "NO")
                print(f"{name:8s} {res:4d} {e['method']:7s} {e['time']:7.3f} {e['cpu']:6.2f} "
                      f"{e['mesh_time']:7.3f} {e['mesh_cpu']:8.2f} {e['mb']:8.0f} "
                      f"{e['samples']:10d} {e['tris']:8d} {welded:>5s} "
                      f"{sc['hausdorff_voxels']:6.2f} {sc['hausdorff']:9.2e} "
                      f"{sc['chamfer_l1']:9.2e} {vs_dense:>8s} {vs_old:>7s} {vs_fogleman:>11s}",
                      flush=True)
                rows.append(dict(scene=name, res=res, method=e["method"], time=e["time"],
                                 cpu=e["cpu"], mesh_time=e["mesh_time"], mesh_cpu=e["mesh_cpu"],
                                 mb=e["mb"], tris=e["tris"], hausdorff=sc["hausdorff"],
                                 chamfer=sc["chamfer_l1"], hvox=sc["hausdorff_voxels"]))
    print(f"\nload average at the end of the table: {os.getloadavg()[0]:.1f}")
    for r in rows:
        if r["scene"] == "readme" and r["res"] == 256 and r["method"] == "band":
            print(f"fogleman/sdf README scene at ~256^3 (2^24 samples): {lo}-{hi} s on a 2-core "
                  f"CPU, unwelded, no colours or normals (anchors.md, not run here). Ours, welded: "
                  f"mesh {r['mesh_time']:.3f} s wall ({r['mesh_cpu']:.3f} s CPU) = "
                  f"{lo / r['mesh_time']:.1f}-{hi / r['mesh_time']:.1f}x; with colours and normals "
                  f"{r['time']:.3f} s wall ({r['cpu']:.3f} s CPU) = "
                  f"{lo / r['time']:.1f}-{hi / r['time']:.1f}x; Hausdorff {r['hvox']:.2f} voxels")
    repeats(all_scenes["readme"], 256)
    jit_cost()
    report_cost(all_scenes["readme"], 256)
    variants(all_scenes)
    chart(rows, args.chart)
    return 0


def repeats(scene, resolution, n=9):
    """The same mesh n times: on a shared machine the minimum is the least disturbed run."""
    walls, cpus, totals, total_cpus = [], [], [], []
    for _ in range(n):
        _, _, t, _, rep = ours(scene, resolution)
        walls.append(rep["wall_mesh"])
        cpus.append(rep["cpu_mesh"])
        totals.append(t)
        total_cpus.append(rep["cpu_total"])
    lo, hi = FOGLEMAN_256
    print(f"\n{scene.name} at {resolution}, {n} runs (load average {os.getloadavg()[0]:.1f}): "
          f"mesh wall min {min(walls):.3f} s, median {np.median(walls):.3f} s (CPU min "
          f"{min(cpus):.3f}, median {np.median(cpus):.3f}); with colours and normals wall min "
          f"{min(totals):.3f} s, median {np.median(totals):.3f} s (CPU min {min(total_cpus):.3f}, "
          f"median {np.median(total_cpus):.3f})")
    print(f"vs fogleman/sdf's {lo}-{hi} s (anchors.md): mesh {lo / min(walls):.1f}-"
          f"{hi / min(walls):.1f}x at the minimum, {lo / np.median(walls):.1f}-"
          f"{hi / np.median(walls):.1f}x at the median")


_JIT_SCRIPT = r"""
import sys, time
t0 = time.perf_counter()
sys.path.insert(0, sys.argv[1])
import numba, torch, trimesh  # build() imports these first: not numba's cost
t1 = time.perf_counter()
from sdfcore.mesh.api import build
from sdfcore.scene import Scene, Shape
scene = Scene([Shape.of(2, slots={"a": 1.0})], name="sphere")
t2 = time.perf_counter()
build(scene, resolution=32, measure=False, evaluator="torch")
t3 = time.perf_counter()
build(scene, resolution=32, measure=False, evaluator="torch")
t4 = time.perf_counter()
print(f"{t1 - t0:.3f} {t3 - t2:.3f} {t4 - t3:.3f}")
"""


def jit_cost():
    """numba's one-off cost: a fresh process with an empty cache compiles every kernel on first
    use; a second process loads them from the cache (NUMBA_CACHE_DIR in a temp folder, so the
    checkout's own cache is neither used nor touched)."""
    import subprocess
    import tempfile
    repo = str(Path(__file__).resolve().parents[1])
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = []
        for _ in range(2):
            run = subprocess.run([sys.executable, "-c", _JIT_SCRIPT, repo], env=env,
                                 capture_output=True, text=True)
            if run.returncode:
                print(f"(jit cost not measured: {run.stderr.strip()[-300:]})")
                return
            out.append([float(x) for x in run.stdout.split()])
    (imp, cold, warm), (imp2, cached, warm2) = out
    print(f"\nnumba {__import__('numba').__version__}: first mesh in a fresh process (sphere at "
          f"32, after importing numba, torch and trimesh: {imp:.2f} s) "
          f"{cold:.2f} s with an empty cache (compiling every kernel), {cached:.2f} s with the "
          f"cache (loading them); a second mesh in the same process {min(warm, warm2):.3f} s "
          f"(the first includes deriving the marching-cubes table, ~0.1 s, and torch's first calls)")


def report_cost(scene, resolution):
    """What the quality report adds to an export (it is not part of the mesh's time)."""
    from sdfcore.mesh.api import build
    _, rep = build(scene, resolution=resolution, measure=True, evaluator="torch")
    cpu = rep["cpu_s"]
    parts = ", ".join(f"{k} {cpu[k]:.2f}" for k in ("band", "extract", "attributes", "truth",
                                                     "topology", "quality") if k in cpu)
    print(f"\nquality report, {scene.name} at {resolution}: CPU s per stage: {parts}; the report "
          f"(truth + topology + quality) costs "
          f"{sum(cpu.get(k, 0) for k in ('truth', 'topology', 'quality')):.2f} s CPU")


def variants(all_scenes):
    """Block size, evaluation workers and batch size, pruning, culling and sharp mode."""
    from sdfcore.mesh import field as field_module
    print("\nvariants (at 256):")
    print(f"{'case':38s} {'time s':>7s} {'cpu s':>6s} {'mesh s':>7s} {'mesh cpu':>8s} "
          f"{'tris':>8s} {'shapes/sample':>13s} {'samples':>9s}")
    default_chunk = field_module.CHUNK
    for label, scene, opts in [
            ("bottle block 8", "bottle", dict(block=8)),
            ("bottle block 16 (default)", "bottle", dict(block=16)),
            ("bottle block 32", "bottle", dict(block=32)),
            ("readme 1 evaluation worker", "readme", dict(workers=1)),
            ("readme 2 evaluation workers (default)", "readme", dict()),
            ("readme batches of 16k points", "readme", dict(chunk=1 << 14)),
            ("readme batches of 64k points (default)", "readme", dict(chunk=1 << 16)),
            ("readme batches of 256k points", "readme", dict(chunk=1 << 18)),
            ("readme no voxel pruning", "readme", dict(prune=False)),
            ("readme no culling", "readme", dict(cull=False)),
            ("readme culling (default)", "readme", dict()),
            ("blend32 no culling", "blend32", dict(cull=False)),
            ("blend32 culling (default)", "blend32", dict())]:
        opts = dict(opts)
        field_module.CHUNK = opts.pop("chunk", default_chunk)
        try:
            v, f, t, mb, rep = ours(all_scenes[scene], 256, **opts)
        finally:
            field_module.CHUNK = default_chunk
        print(f"{label:38s} {t:7.3f} {rep['cpu_total']:6.2f} {rep['wall_mesh']:7.3f} "
              f"{rep['cpu_mesh']:8.2f} {len(f):8d} {rep['shapes_per_sample']:13.2f} "
              f"{rep['samples_evaluated']:9d}", flush=True)
    print("\nsharp features, readme scene (edge-heavy), marching cubes vs dual contouring:")
    for res in (64, 128):
        for sharp in (False, True):
            v, f, t, mb, rep = ours(all_scenes["readme"], res, sharp=sharp)
            s, _ = score(all_scenes["readme"], res, [(v, f)])
            print(f"  {res:4d} {'dual contouring' if sharp else 'marching cubes':16s} {t:7.3f} s "
                  f"({rep['cpu_total']:.2f} CPU) "
                  f"{len(f):8d} tris  Hausdorff {s[0]['hausdorff_voxels']:.2f} vox  Chamfer "
                  f"{s[0]['chamfer_l1']:.2e}  watertight {rep['watertight']}", flush=True)


def chart(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.2))
    colours = {"sphere": "tab:blue", "bottle": "tab:green", "readme": "tab:red",
               "blend32": "tab:purple"}
    for ax, key, label in ((axes[0], "chamfer", "Chamfer-L1 (world units)"),
                           (axes[1], "hausdorff", "Hausdorff (world units)")):
        for scene, colour in colours.items():
            for method, style in (("band", "-o"), ("numpy", ":^"), ("dense", "--s")):
                pts = sorted((r["mesh_cpu"], r[key]) for r in rows
                             if r["scene"] == scene and r["method"] == method)
                if pts:
                    ax.plot(*zip(*pts), style, color=colour, ms=4,
                            label=f"{scene} " + {"band": "compiled band", "numpy": "previous (numpy)",
                                                 "dense": "dense grid"}[method])
        ax.axvspan(*FOGLEMAN_256, color="0.85", label="fogleman/sdf 256³ readme (wall, anchors.md)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU time of band + marching cubes (s), 64-512 cells")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=5, fontsize=7)
    fig.suptitle("Mesh error against CPU time: compiled band vs previous (numpy) mesher vs dense "
                 "grid (same evaluator, same run)")
    fig.tight_layout(rect=(0, 0.14, 1, 1))
    from sdfcore.io_utils import atomic_path
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    print(f"\nchart: {path}")


if __name__ == "__main__":
    sys.exit(main())
