"""Viewport frame time at 1280x720: 4 vs 64 spread-out shapes, dragging (adaptive) vs still.

    .venv/bin/python bench/viewport.py [--frames 6] [--still 2] [--size 1280x720]

Uses the editor's own ``Viewport`` (the renderer drawn into the editor's framebuffer,
``ctx.finish()`` per frame) on the EGL context. "drag camera" orbits a little every frame and
"drag shape" moves shape 0 every frame, both with the adaptive resolution the editor uses
while interacting; "still" is a whole full-resolution frame; "still, N bands" is the longest UI
frame while the editor draws that full-resolution frame band by band. The default renderer
draws these hard-union scenes deferred, one draw per shape (shaders/deferred.glsl); the
"single pass" rows draw the same scenes with the one generated shader (no culling, as before),
and the "full-res light" rows deferred with shadows and occlusion at every pixel instead of
every other one (Renderer(lighting_scale=1)), so each is compared side by side in one run.
Frame times are wall (best of the frames) and CPU (process time, llvmpipe's threads
together: of that frame dragging, the least of the rounds still). Goals (issue 3): >= 30 fps dragging 4 shapes, a still frame <= 0.5 s, 64
spread-out shapes <= 3x the cost of 4.

The 64-shape view shows about ten times the surface of the 4-shape one, and a deferred frame
pays per visible pixel (normal, shadow, occlusion, shading), so a second pair separates "more
shapes" from "more surface": "4 large" puts four shapes 3.2 times the size on the same square,
showing about the 64-shape view's surface (the mask pixel counts are printed).
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app import camera as cm  # noqa: E402
from app.viewport import Viewport  # noqa: E402
from sdfcore import primitives as prims  # noqa: E402
from sdfcore.render import Renderer, gl_context  # noqa: E402
from sdfcore.scene import Camera, Scene, Shape  # noqa: E402


LARGE = 3.2         # "4 large": shapes this many times bigger show the 64's visible surface


def spread_scene(n_side: int, spacing: float = 3.0, size: float = 1.0) -> Scene:
    """n_side^3 shapes on a lattice (64 = 4^3); the 4-shape scene (n_side 0) is a 2x2 square
    spanning the same extent, so both fill the same part of the view. `size` scales every
    shape (1: about one unit across)."""
    kinds = [i for i in prims.DATASET_SHAPES] or [2]
    shapes = []
    extent = spacing * 3 / 2                 # the 4x4x4 lattice's half-size
    if n_side == 0:
        for k, (x, z) in enumerate([(-1, -1), (1, -1), (-1, 1), (1, 1)]):
            shapes.append(_small(kinds[k % len(kinds)], (x * extent, 0.0, z * extent), k, size))
    else:
        k = 0
        for i in range(n_side):
            for j in range(n_side):
                for m in range(n_side):
                    pos = tuple(-extent + spacing * v for v in (i, j, m))
                    shapes.append(_small(kinds[k % len(kinds)], pos, k, size))
                    k += 1
    cam = Camera(position=(14.0, 11.0, -18.0), target=(0.0, 0.0, 0.0))
    return Scene(shapes=shapes, camera=cam, name="bench.png")


def _small(index: int, position, k: int, size: float = 1.0) -> Shape:
    p = prims.get(index)
    # about one unit across (size 1): scale the primitive's default size down
    slots = {s.key: max(s.lo, min(s.hi, s.default * 0.45 * size)) for s in p.slots}
    return Shape.of(index, slots=slots, position=position, hsv=((k * 0.13) % 1.0, 0.6, 0.9))


def measure(vp: Viewport, scene: Scene, w: int, h: int, mode: str, frames: int) -> dict:
    """Best-of-`frames` frame time (the machine is shared: the minimum is the least disturbed)."""
    cam = scene.camera
    revision = 1000
    times, scales = [], []
    for f in range(frames):
        if mode == "still":
            cam = cm.orbit(cam, 0.5, 0)
            interacting = False
        elif mode == "drag camera":
            cam = cm.orbit(cam, 2.0, 0.3)
            interacting = True
        else:                                  # drag shape
            s = scene.shapes[0]
            x, y, z = s.position
            scene.shapes[0] = s.copy(position=(x + 0.02, y, z))
            revision += 1
            interacting = True
        t0, c0 = time.perf_counter(), time.process_time()
        vp.update(scene, cam, revision, w, h, interacting=interacting, adaptive=True)
        times.append((time.perf_counter() - t0, time.process_time() - c0))
        scales.append(vp.stats.scale)
    best, cpu = min(times)
    return {"best": best, "cpu": cpu, "scale": statistics.median(scales)}


def measure_progressive(vp: Viewport, scene: Scene, w: int, h: int) -> dict:
    """A still frame drawn band by band as the editor does: the UI frame is one band."""
    vp.progressive = True
    cam = cm.orbit(scene.camera, 7.0, 0)
    vp.update(scene, cam, 5000, w, h)          # the quick low-resolution image of the change
    times = []
    while vp.refining and len(times) < 64:
        t0, c0 = time.perf_counter(), time.process_time()
        vp.update(scene, cam, 5000, w, h)
        times.append((time.perf_counter() - t0, time.process_time() - c0))
    vp.progressive = False
    if not times:          # the first update already drew the whole frame: nothing to refine
        return {"best": 0.0, "cpu": 0.0, "scale": 1.0, "bands": 0, "total": 0.0}
    best, cpu = max(times)
    return {"best": best, "cpu": cpu, "scale": 1.0, "bands": len(times),
            "total": sum(t for t, _ in times)}


def pass_profile(renderer: Renderer, scene: Scene, w: int, h: int, frames: int = 3) -> dict:
    """CPU ms per deferred pass of a full-resolution frame (the least of `frames`), and the
    frame's visible surface in pixels (mask)."""
    ctx = renderer.ctx
    fbo = ctx.framebuffer([ctx.texture((w, h), 4), ctx.texture((w, h), 4, dtype="f4")])
    renderer.draw(scene, fbo, w, h)
    best: dict[str, float] = {}
    for _ in range(frames):
        renderer.pass_seconds = {}
        renderer.draw(scene, fbo, w, h)
        for name, sec in renderer.pass_seconds.items():
            best[name] = min(best.get(name, sec), sec)
    renderer.pass_seconds = None
    mask = int(renderer.render(scene, w, h).mask.sum())
    fbo.release()
    return {"mask": mask, **{k: v * 1000 for k, v in best.items()}}


def warm_up(vp: Viewport, scene: Scene, w: int, h: int) -> float:
    """Compile at a tiny size, then one full-resolution frame (it teaches the adaptive scale
    the cost per pixel); returns the compile time."""
    t0 = time.perf_counter()
    vp.update(scene, scene.camera, 1, 64, 36)
    compile_s = time.perf_counter() - t0
    vp.progressive = False
    vp.update(scene, scene.camera, 2, w, h)
    return compile_s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--frames", type=int, default=6, help="frames per drag measurement (default 6)")
    ap.add_argument("--still", type=int, default=4,
                    help="rounds of still full-resolution frames, each scene once a round (default 4)")
    args = ap.parse_args(argv)
    w, h = (int(v) for v in args.size.split("x"))
    ctx = gl_context()
    load_before = os.getloadavg()
    rows, compiles = [], {}
    four, sixty_four, large = spread_scene(0), spread_scene(4), spread_scene(0, size=LARGE)
    flat = spread_scene(0)
    flat.settings.shadows = flat.settings.ambient_occlusion = False
    deferred = Renderer(ctx, lighting_scale=2)
    full_light = Renderer(ctx, lighting_scale=1)
    single = Renderer(ctx, cull=False, deferred=False)
    plan = (("4 shapes", four, deferred, ("drag camera", "drag shape", "still", "progressive")),
            ("4, no shadow/AO", flat, deferred, ("still",)),
            ("64 shapes", sixty_four, deferred, ("drag camera", "drag shape", "still")),
            ("4 large", large, deferred, ("drag shape", "still")),
            ("4, full-res light", four, full_light, ("still",)),
            ("64, full-res light", sixty_four, full_light, ("still",)),
            ("4 large, f-r light", large, full_light, ("still",)),
            ("4, single pass", four, single, ("drag shape", "still")),
            ("64, single pass", sixty_four, single, ("drag shape", "still")))
    viewports, stills = {}, {}
    for label, scene, renderer, modes in plan:
        vp = viewports[label] = Viewport(ctx, renderer)
        compiles[label] = warm_up(vp, scene, w, h)
        for mode in modes:
            if mode == "still":             # measured below, interleaved with the others'
                rows.append((label, mode))
                continue
            if mode == "progressive":
                r = measure_progressive(vp, scene, w, h)
                mode = f"still, {r['bands']} bands"
            else:
                r = measure(vp, scene, w, h, mode, args.frames)
            rows.append((label, mode, r["best"], r["cpu"], r["scale"]))
            print(f"  {label}, {mode}: {r['best'] * 1000:.0f} ms", file=sys.stderr, flush=True)
    # still frames round-robin: a neighbour's burst of work then slows every scene alike, and
    # the best of the rounds compares frames drawn under about the same load
    cameras = {label: scene.camera for label, scene, _, modes in plan if "still" in modes}
    for _ in range(args.still):
        for label, scene, _, modes in plan:
            if label not in cameras:
                continue
            cameras[label] = cm.orbit(cameras[label], 0.5, 0)
            t0, c0 = time.perf_counter(), time.process_time()
            viewports[label].update(scene, cameras[label], 1000, w, h, interacting=False, adaptive=True)
            frame = (time.perf_counter() - t0, time.process_time() - c0)
            best = stills.get(label, frame)     # least wall and least CPU, each on its own
            stills[label] = (min(best[0], frame[0]), min(best[1], frame[1]))
    rows = [row if len(row) > 2 else (row[0], "still", *stills[row[0]], 1.0) for row in rows]
    for vp in viewports.values():
        vp.release()
    profiles = {label: pass_profile(renderer, scene, w, h)
                for label, scene, renderer in (("4 shapes", four, deferred), ("64 shapes", sixty_four, deferred),
                                               ("4 large", large, deferred))}

    info = ctx.info
    load_after = os.getloadavg()
    print(f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} CPU cores, "
          f"load average {load_before[0]:.1f} before, {load_after[0]:.1f} after; "
          f"GL: {info.get('GL_RENDERER')}")
    print(f"viewport {w}x{h}; best of {args.frames} frames dragging, of {args.still} still (round-robin); "
          f"adaptive target {Viewport(ctx, deferred).target_seconds * 1000:.0f} ms per frame while dragging")
    print("shader compile (s): " + ", ".join(f"{k} {v:.2f}" for k, v in compiles.items()) + "\n")
    print(f"{'scene':18s} {'mode':15s} {'wall ms':>9s} {'CPU ms':>8s} {'fps':>6s} {'res scale':>9s}  pixels")
    for label, mode, t, cpu, scale in rows:
        if t <= 0:          # a band count of 0: the frame needed no refinement
            continue
        print(f"{label:18s} {mode:15s} {t * 1000:9.1f} {cpu * 1000:8.1f} {1 / t:6.1f} {scale:9.0%}  "
              f"{round(w * scale)}x{round(h * scale)}")
    print("(still, N bands: the editor's UI frame while it refines = the slowest band;")
    print(" CPU ms: process time, llvmpipe's threads together: dragging, of the frame with the best wall")
    print(" time; still, the least of the rounds)")
    still = {label: (t, cpu) for label, mode, t, cpu, _ in rows if mode == "still"}
    drag4 = next(t for label, mode, t, _, _ in rows if label == "4 shapes" and mode == "drag shape")

    def ratio(a, b, i):
        return still[a][i] / still[b][i]
    print()
    print(f"dragging a 4-shape scene: {1 / drag4:.0f} fps (goal >= 30)")
    print(f"still full-resolution frame, 4 shapes: {still['4 shapes'][0]:.3f} s, 64 shapes: "
          f"{still['64 shapes'][0]:.3f} s (goal <= 0.5 s)")
    print(f"64 / 4 shapes, still: {ratio('64 shapes', '4 shapes', 0):.2f}x wall, "
          f"{ratio('64 shapes', '4 shapes', 1):.2f}x CPU (goal <= 3x); single pass "
          f"{ratio('64, single pass', '4, single pass', 0):.2f}x wall, "
          f"{ratio('64, single pass', '4, single pass', 1):.2f}x CPU")
    print(f"equal surface, 64 / 4 large, still: {ratio('64 shapes', '4 large', 0):.2f}x wall, "
          f"{ratio('64 shapes', '4 large', 1):.2f}x CPU (64 shapes {profiles['64 shapes']['mask']} visible "
          f"pixels, 4 large {profiles['4 large']['mask']}, 4 shapes {profiles['4 shapes']['mask']})")
    print(f"full-res light: 64 / 4 {ratio('64, full-res light', '4, full-res light', 1):.2f}x CPU, "
          f"64 / 4 large {ratio('64, full-res light', '4 large, f-r light', 1):.2f}x CPU; half-res light "
          f"saves {1 - ratio('64 shapes', '64, full-res light', 1):.0%} of the 64-shape frame's CPU")
    print(f"deferred / single pass, still: 4 shapes {ratio('4 shapes', '4, single pass', 1):.2f}x CPU, "
          f"64 shapes {ratio('64 shapes', '64, single pass', 1):.2f}x CPU")
    names = sorted({k for p in profiles.values() for k in p if k != "mask"},
                   key=lambda k: PASS_ORDER.index(k) if k in PASS_ORDER else len(PASS_ORDER))
    print("\ndeferred passes of a still full-resolution frame, CPU ms (Renderer.pass_seconds; each "
          "pass ends in a finish, so the sum exceeds the frame):")
    print(f"{'scene':10s} {'mask px':>8s} " + " ".join(f"{n:>8s}" for n in names))
    for label, p in profiles.items():
        print(f"{label:10s} {p['mask']:8d} " + " ".join(f"{p.get(n, 0.0):8.1f}" for n in names))
    return 0


PASS_ORDER = ["sky", "setup", "primary", "depth", "shadow", "ao", "light", "resolve"]


if __name__ == "__main__":
    sys.exit(main())
