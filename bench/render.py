"""ms per frame of the specialised (generated) shader against one interpreter for every scene.

    python bench/render.py [--quick] [--branching]

The "hard" columns draw the same scene with every blend at 0, once with the single-pass shader
and once deferred (one draw per shape, shaders/deferred.glsl): the default for such scenes.
--branching measures what a branch saves on this driver: one 64-shape scene map evaluated at 32
points per pixel, plain, with every shape behind an `if` that is false for every lane (a
uniform), behind a per-pixel bounding-sphere test, or inside a loop of zero trips, against a
map of one shape. On Mesa 22.3's llvmpipe none of them saves anything.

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
from sdfcore.scene import EMPTY, Camera, Op, Scene, Shape  # noqa: E402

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


def bench_specialised(ctx, scene, w, h, frames, cull=None, deferred=False):
    r = Renderer(ctx, cull=cull, deferred=deferred)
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


BRANCH_POINTS = 32


def branching_source(scene: Scene, wrap: str, count: int | None = None) -> str:
    """A probe shader: the scene map (library code only), each shape wrapped as `wrap` says."""
    shapes = scene.visible_shapes()[:count]
    bodies = []
    for i, s in enumerate(shapes):
        code = codegen._shape_code(i, s, False, False)
        bound = f"u_shapes[{i}].bound"
        bodies.append({
            "plain": code,
            "uniform if": f"    if (u_flag != 0) {{\n{code}\n    }}",
            "sphere if": f"    if (length(p - {bound}.xyz) < {bound}.w + 0.5) {{\n{code}\n    }}",
            "zero-trip loop": f"    for (int j = 0; j < u_flag; j++) {{\n{code}\n    }}",
        }[wrap])
    n = len(scene.visible_shapes())
    return (codegen.GLSL_VERSION + "precision highp float;\n"
            + codegen.select(codegen.used_functions(scene))
            + codegen.shapes_block(n) + "uniform int u_flag;\n"
            "float mapD(vec3 p) {\n    float acc = %.1f; vec3 q; float d; vec2 r;\n" % EMPTY
            + "\n".join(bodies) + "\n    return acc;\n}\n"
            "in vec2 v_uv;\nout vec4 f_out;\nvoid main() {\n"
            "    vec3 p = vec3(v_uv * 12.0 - 6.0, -6.0);\n    float sum = 0.0;\n"
            f"    for (int i = 0; i < {BRANCH_POINTS}; i++) {{ sum += mapD(p); p.z += 0.375; }}\n"
            "    f_out = vec4(sum);\n}\n")


def bench_branching(ctx, frames: int) -> None:
    scene = scene_of(64)
    w, h = 320, 180
    fbo = ctx.framebuffer([ctx.texture((w, h), 4, dtype="f4")])
    ubo = ctx.buffer(codegen.pack_shapes(scene).tobytes())
    print(f"\nbranching: a 64-shape map at {BRANCH_POINTS} points per pixel, {w}x{h}, CPU ms")
    base = None
    for label, wrap, count in (("all 64 shapes", "plain", None), ("behind a uniform false if", "uniform if", None),
                               ("behind a bounding-sphere if", "sphere if", None),
                               ("in a zero-trip loop", "zero-trip loop", None), ("one shape only", "plain", 1)):
        prog = ctx.program(vertex_shader=codegen.VERTEX_SOURCE,
                           fragment_shader=branching_source(scene, wrap, count))
        prog["Shapes"].binding = 0
        if "u_flag" in prog:
            prog["u_flag"].value = 0
        vao = ctx.vertex_array(prog, [])

        def draw():
            ubo.bind_to_uniform_block(0)
            fbo.use()
            vao.render(vertices=3)
        _, ms = time_frames(draw, ctx.finish, frames)
        base = base or ms
        print(f"  {label:30s} {ms:8.0f} ms  {ms / base:5.2f}x", flush=True)
        vao.release()
        prog.release()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer frames, 512x512 only")
    ap.add_argument("--branching", action="store_true", help="only the branching measurement")
    ap.add_argument("--frames", type=int, default=3)
    args = ap.parse_args()
    ctx = gl_context()
    print(f"machine: {platform.node()} {platform.machine()}, {os.cpu_count()} CPUs, load average "
          f"{os.getloadavg()[0]:.1f}; GL: {ctx.info['GL_RENDERER']}")
    if args.branching:
        bench_branching(ctx, args.frames)
        return
    sizes = [(512, 512)] if args.quick else [(512, 512), (1280, 720)]
    print(f"{'size':>9} {'shapes':>6} | {'specialised first':>17} {'steady':>8} | "
          f"{'+ culling':>9} | {'interpreter first':>17} {'steady':>8} | {'speed-up':>8} | "
          f"{'hard: single':>12} {'deferred':>8}")
    for w, h in sizes:
        for n in (1, 4, 16, 64):
            scene = scene_of(n)
            s_first, s_ms = bench_specialised(ctx, scene, w, h, args.frames, cull=False)
            _, c_ms = bench_specialised(ctx, scene, w, h, args.frames, cull=True)
            i_first, i_ms = bench_interpreter(ctx, scene, w, h, args.frames)
            hard = scene_of(n)
            for shape in hard.shapes:
                shape.blend = 0.0
            _, hs_ms = bench_specialised(ctx, hard, w, h, args.frames, cull=False)
            _, hd_ms = bench_specialised(ctx, hard, w, h, args.frames, deferred=True)
            print(f"{w}x{h:<4} {n:>6} | {s_first:>14.0f} ms {s_ms:>5.0f} ms | {c_ms:>6.0f} ms | "
                  f"{i_first:>14.0f} ms {i_ms:>5.0f} ms | {i_ms / s_ms:>7.1f}x | "
                  f"{hs_ms:>9.0f} ms {hd_ms:>5.0f} ms", flush=True)
    print(f"load average after: {os.getloadavg()[0]:.1f}")
    bench_branching(ctx, args.frames)


if __name__ == "__main__":
    main()
