"""The editor bench's scenes, display and machine line (bench/editor.py; issue 14).

Scenes: every ``examples/*.csv`` (a file of several images: the image with the largest blend,
so blend.csv is measured blended, not at its first image's 0.0), the 4-shape hard-union square
of bench/viewport.py (today's deferred case), and 64-shape lattices of mixed operations and
blends made reproducibly from a seed by ``mixed_scene``.
"""
from __future__ import annotations

import contextlib
import os
import platform
import shutil
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPACING = 3.0                   # the lattice of bench/viewport.py: 4x4x4, 3 units apart
CAMERA = dict(position=(8.4, 6.6, -10.8), target=(0.0, 0.0, 0.0))   # the lattice fills the view


def _shape(index: int, position, rng=None, k: int = 0, size: float = 1.0):
    """A shape about one unit across (its default size scaled down), as bench/viewport.py."""
    from sdfcore import primitives as prims
    from sdfcore.scene import Shape
    p = prims.get(index)
    slots = {s.key: max(s.lo, min(s.hi, s.default * 0.45 * size)) for s in p.slots}
    rotation = tuple(float(v) for v in rng.integers(0, 24, 3) * 15) if rng is not None else (0.0, 0.0, 0.0)
    hue = float(rng.random()) if rng is not None else (k * 0.13) % 1.0
    return Shape.of(index, slots=slots, position=tuple(float(v) for v in position), rotation=rotation,
                    hsv=(hue, 0.6, 0.9))


def union_square():
    """Four hard unions on a square spanning the 64-lattice's extent (bench/viewport "4 shapes")."""
    from sdfcore import primitives as prims
    from sdfcore.scene import Camera, Scene
    kinds = list(prims.DATASET_SHAPES) or [2]
    e = SPACING * 3 / 2
    shapes = [_shape(kinds[k % len(kinds)], (x * e, 0.0, z * e), k=k)
              for k, (x, z) in enumerate([(-1, -1), (1, -1), (-1, 1), (1, 1)])]
    return Scene(shapes=shapes, camera=Camera(**CAMERA), name="unions4.png")


def mixed_scene(seed: int, n: int = 64):
    """`n` shapes spread over the 4x4x4 lattice, folded in order (each onto everything above):
    unions, ~40% of them smooth (blend 0.1-0.6); ~15% subtractions, each a cutter beside the
    shape before it so it bites a visible piece out (some smooth); and one intersection with a
    sphere of radius 7 about the centre after 40 shapes, which clips the lattice's far corners
    among the shapes above it (an intersection with a small shape would empty the scene)."""
    import numpy as np
    from sdfcore import primitives as prims
    from sdfcore.scene import Camera, Op, Scene
    rng = np.random.default_rng(seed)
    kinds = list(prims.DATASET_SHAPES) or [2]
    e = SPACING * 3 / 2
    lattice = [(-e + SPACING * i, -e + SPACING * j, -e + SPACING * m)
               for i in range(4) for j in range(4) for m in range(4)]
    shapes = []
    for k in range(n):
        if k == 40:
            sphere = _shape(2, (0.0, 0.0, 0.0), rng)
            shapes.append(sphere.copy(op=Op.INTERSECT, dims=(7.0,) + tuple(sphere.dims[1:])))
            continue
        if shapes and rng.random() < 0.15:
            prev = shapes[-1].position
            cutter = _shape(int(rng.choice(kinds)), np.add(prev, rng.uniform(-0.5, 0.5, 3)), rng, size=0.8)
            blend = float(rng.uniform(0.1, 0.4)) if rng.random() < 0.3 else 0.0
            shapes.append(cutter.copy(op=Op.SUBTRACT, blend=blend))
            continue
        blend = float(rng.uniform(0.1, 0.6)) if rng.random() < 0.4 else 0.0
        shapes.append(_shape(int(rng.choice(kinds)), lattice[k % len(lattice)], rng).copy(blend=blend))
    return Scene(shapes=shapes, camera=Camera(**CAMERA), name=f"mixed64_seed{seed}.png")


def scene_files(folder: Path, only=None, seeds=(1, 2)) -> list[tuple[str, Path, str | None]]:
    """(row name, CSV path, image name or None) for every scene the bench measures."""
    from sdfcore import csvio
    plan = []
    paths = [Path(p) for p in only] if only else sorted((ROOT / "examples").glob("*.csv"))
    for path in paths:
        scenes = csvio.read_scenes(path)
        image = None
        if len(scenes) > 1:
            image = max(scenes, key=lambda k: max((s.blend for s in scenes[k].shapes), default=0.0))
        plan.append((path.name + (f" [{Path(image).stem}]" if image else ""), path.resolve(), image))
    if only:
        return plan
    generated = [("4 unions (lattice square)", union_square())]
    generated += [(f"64 mixed, seed {s}", mixed_scene(s)) for s in seeds]
    for name, scene in generated:
        path = folder / (Path(scene.name).stem + ".csv")
        csvio.write_scene(path, scene)
        plan.append((name, path, None))
    return plan


class NoDisplay(RuntimeError):
    """No X display and no Xvfb to start one."""


@contextlib.contextmanager
def xvfb(size: str = "1280x800x24"):
    """The session's X display, or an Xvfb of its own (killed at the end): the editor bench's
    and the GUI tests' (tests/test_gui_editor.py's `display` fixture) one way to get one."""
    if os.environ.get("DISPLAY"):
        yield os.environ["DISPLAY"]
        return
    exe = shutil.which("Xvfb")
    if not exe:
        raise NoDisplay("needs an X display or Xvfb (Debian package xvfb)")
    number = next(n for n in range(99, 160) if not Path(f"/tmp/.X{n}-lock").exists())
    proc = subprocess.Popen([exe, f":{number}", "-screen", "0", size, "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 10
    while not Path(f"/tmp/.X11-unix/X{number}").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    try:
        yield f":{number}"
    finally:
        proc.terminate()
        proc.wait(10)


def machine(gl: dict) -> str:
    """CPU model and cores (lscpu) and the GL renderer the editor's window context reported."""
    model, cpus = platform.processor() or platform.machine(), os.cpu_count()
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
        fields = dict(line.split(":", 1) for line in out.splitlines() if ":" in line)
        model = fields.get("Model name", model).strip()
        cpus = fields.get("CPU(s)", str(cpus)).strip()
    except (OSError, subprocess.SubprocessError):
        pass
    return (f"machine: {platform.node()}, {model}, {cpus} CPU cores; GL: {gl.get('GL_RENDERER')}, "
            f"{gl.get('GL_VERSION')}")
