"""ms per frame of the specialised (generated) shader against one interpreter for every scene.

    python bench/render.py [--quick]

Prints a table with the machine named. Both shaders come from the same GLSL library; each
cell is measured in the same run, so compare ratios rather than absolute numbers across runs.
"first" is program creation plus the first frame (llvmpipe compiles lazily at the first draw).
Times are CPU milliseconds (process time, all llvmpipe threads together), not wall time: on a
shared 2-core machine wall time mostly measures the neighbours. Wall time is about CPU time
divided by the cores llvmpipe gets.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("MESA_SHADER_CACHE_DISABLE", "true")   # time compiles honestly

from sdfcore import codegen  # noqa: E402
from sdfcore.render import Renderer, gl_context  # noqa: E402
from sdfcore.scene import Camera, Op, Scene, Shape  # noqa: E402

MAX_SHAPES = 64


def scene_of(n: int, seed: int = 0) -> Scene:
    """n shapes of the original dataset's common types spread over a field the camera frames."""
    rng = np.random.default_rng(seed)
    side = max(1, int(np.ceil(np.sqrt(n))))
    spacing = 10.0 / side
    shapes = []
    for i in range(n):
        x, z = (i % side - (side - 1) / 2) * spacing, (i // side - (side - 1) / 2) * spacing
        index = int(rng.choice([0, 1, 2, 13]))
        s = Shape.of(index, position=(x, rng.uniform(-0.5, 0.5), z),
                     rotation=tuple(rng.uniform(0, 60, 3)), rgb=tuple(rng.uniform(0.2, 1, 3)),
                     op=Op.UNION, blend=float(rng.choice([0.0, 0.3])))
        s.dims = tuple(v * min(1.0, spacing / 4.5) for v in s.dims)
        shapes.append(s)
    return Scene(shapes, camera=Camera(position=(9, 9, -14)))


def time_frames(draw, finish, frames: int) -> tuple[float, float]:
    """(first frame ms, best steady frame ms) in CPU time of this process and its llvmpipe
    threads: on a shared, loaded machine CPU time moves far less than wall time does."""
    t0 = time.process_time()
    draw()
    finish()
    first = time.process_time() - t0
    times = []
    for _ in range(frames):
        t0 = time.process_time()
        draw()
        finish()
        times.append(time.process_time() - t0)
    # the minimum, not the median: other processes on a shared machine only ever add time
    return first * 1e3, min(times) * 1e3


def bench_specialised(ctx, scene, w, h, frames, cull=None):
    r = Renderer(ctx, cull=cull)
    fbo = ctx.framebuffer([ctx.texture((w, h), 4), ctx.texture((w, h), 4, dtype="f4")])
    return time_frames(lambda: r.draw(scene, fbo, w, h), ctx.finish, frames)


def bench_interpreter(ctx, scene, w, h, frames):
    fbo = ctx.framebuffer([ctx.texture((w, h), 4), ctx.texture((w, h), 4, dtype="f4")])
    state = {}
    helper = Renderer(ctx)

    def draw():
        if "prog" not in state:
            state["prog"] = ctx.program(vertex_shader=codegen.VERTEX_SOURCE,
                                        fragment_shader=codegen.interpreter_source(MAX_SHAPES))
            state["vao"] = ctx.vertex_array(state["prog"], [])
        prog = state["prog"]
        helper.set_uniforms(prog, scene, w, h)
        prog["u_count"].value = len(scene.shapes)
        ubo = ctx.buffer(codegen.pack_interpreter(scene, MAX_SHAPES).tobytes())
        prog["Shapes"].binding = 0
        ubo.bind_to_uniform_block(0)
        fbo.use()
        fbo.viewport = (0, 0, w, h)
        state["vao"].render(vertices=3)
        ubo.release()

    return time_frames(draw, ctx.finish, frames)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer frames, 512x512 only")
    ap.add_argument("--frames", type=int, default=3)
    args = ap.parse_args()
    ctx = gl_context()
    print(f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} CPUs; "
          f"GL: {ctx.info['GL_RENDERER']}")
    sizes = [(512, 512)] if args.quick else [(512, 512), (1280, 720)]
    print(f"{'size':>9} {'shapes':>6} | {'specialised first':>17} {'steady':>8} | "
          f"{'+ culling':>9} | {'interpreter first':>17} {'steady':>8} | {'speed-up':>8}")
    for w, h in sizes:
        for n in (1, 4, 16, 64):
            scene = scene_of(n)
            s_first, s_ms = bench_specialised(ctx, scene, w, h, args.frames, cull=False)
            _, c_ms = bench_specialised(ctx, scene, w, h, args.frames, cull=True)
            i_first, i_ms = bench_interpreter(ctx, scene, w, h, args.frames)
            print(f"{w}x{h:<4} {n:>6} | {s_first:>14.0f} ms {s_ms:>5.0f} ms | {c_ms:>6.0f} ms | "
                  f"{i_first:>14.0f} ms {i_ms:>5.0f} ms | {i_ms / s_ms:>7.1f}x", flush=True)


if __name__ == "__main__":
    main()
