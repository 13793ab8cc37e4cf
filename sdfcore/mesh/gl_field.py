"""The scene as a distance field evaluated by the viewport's own generated GLSL, on compute shaders.

The programs are ``codegen.scene_map`` (the uniform block of shape records and mapD / mapDC the
viewport marches) followed by ``shaders/mesh_field.glsl``, so a mesh exported through this field
is the surface the viewport shows, and no primitive is written a third time. Nothing here
imports torch: ``sdfnet export`` pays numpy, moderngl and an EGL context (~0.05 s) instead of
torch's 2-2.5 s. The torch evaluator (``field.SceneField``) stays the twin for gradients and
tests; ``tests/test_mesh_gl.py`` holds the two to 1e-4 at band points.

Numbers are float32 throughout (the shader's precision): ``precise=True`` callers get float64
arrays of float32 values. Gradients are the viewport's four tetrahedral taps
(``march.glsl: normalTap``) at a reach of ``tap`` (set by the mesher to a twentieth of a voxel:
small against any feature the grid resolves, large against float32 rounding of the distance).
Points are never culled: every evaluation is the full fold (on llvmpipe the bound tests cost
what they save, see ``render.culling_pays``), so every value is exact, not only near the surface.
"""
from __future__ import annotations

import ctypes
import os
import threading
from contextlib import contextmanager

import numpy as np

from .. import codegen
from ..scene import Op, Scene, SceneError

GLSL_VERSION = "#version 430 core\n"
GROUP = 64                    # local_size_x of mesh_field.glsl
MAX_GROUPS_X = 65535          # the least GL_MAX_COMPUTE_WORK_GROUP_COUNT[0] GL 4.3 guarantees
BATCH = 1 << 22               # points per dispatch: 48 MB of points, bounded memory

_CONTEXT = None
_LOCK = threading.Lock()
_IN_USE = threading.RLock()   # one thread at a time: an EGL context is current in one thread


class GLUnavailable(RuntimeError):
    """No OpenGL 4.3 context (compute shaders) could be made: use the torch field instead."""


def mesh_context():
    """The process's standalone GL 4.3+ context for meshing (EGL unless SDFNET_GL_BACKEND says
    otherwise): its own, made current only around each call (``current``), so an export on a
    job thread never holds it against the next job's thread, and a renderer's context in the
    same thread is current again afterwards."""
    global _CONTEXT
    with _LOCK:
        if _CONTEXT is None:
            import moderngl
            backend = os.environ.get("SDFNET_GL_BACKEND", "egl")
            saved = _egl_current()
            try:
                _CONTEXT = moderngl.create_standalone_context(backend=backend, require=430)
            except Exception as e:  # noqa: BLE001 - the driver's words are the useful part
                raise GLUnavailable(f"no OpenGL 4.3 context through {backend}: {e}") from e
            finally:
                _egl_restore(saved, _CONTEXT)     # creating it made it current
        return _CONTEXT


_EGL = None


def _egl_lib():
    global _EGL
    if _EGL is None:
        try:
            lib = ctypes.CDLL("libEGL.so.1")
        except OSError:
            lib = False
        if lib:
            for name in ("eglGetCurrentDisplay", "eglGetCurrentContext", "eglGetCurrentSurface"):
                getattr(lib, name).restype = ctypes.c_void_p
            lib.eglGetCurrentSurface.argtypes = [ctypes.c_int]
            lib.eglMakeCurrent.argtypes = [ctypes.c_void_p] * 4
        _EGL = lib
    return _EGL


def _egl_current():
    """(display, draw, read, context) current in this thread through EGL, or None."""
    if os.environ.get("SDFNET_GL_BACKEND", "egl") != "egl" or not _egl_lib():
        return None
    lib = _EGL
    return (lib.eglGetCurrentDisplay(), lib.eglGetCurrentSurface(0x3059),   # EGL_DRAW
            lib.eglGetCurrentSurface(0x305A), lib.eglGetCurrentContext())   # EGL_READ


def _egl_restore(saved, ctx) -> None:
    """Make `saved` current again; with nothing saved, release ctx from this thread.
    (glcontext's own exit leaves no context current at all.)"""
    if saved and saved[3]:
        _EGL.eglMakeCurrent(*saved)
    elif ctx is not None:
        ctx.__exit__(None, None, None)


@contextmanager
def current(ctx):
    """ctx current for the block, and what was current before it afterwards."""
    with _IN_USE:
        saved = _egl_current()
        ctx.__enter__()
        try:
            yield ctx
        finally:
            _egl_restore(saved, ctx)


def program_source(scene: Scene, mode: str, side: int = 0) -> str:
    """The compute program of `mode` (POINTS, CELLS or ATTRIBUTES) for the scene."""
    defines = f"#define MODE_{mode}\n" + (f"#define SIDE {int(side)}\n" if side else "")
    return (GLSL_VERSION + defines + codegen.select(codegen.used_functions(scene)) + "\n"
            + codegen.scene_map(scene, cull=False) + "\n" + codegen.shader_text("mesh_field.glsl"))


class GLField:
    """Distances, colours and gradients of one scene on the GPU (llvmpipe: the CPU's cores).

    Offers what the mesher asks of ``field.SceneField``: distance, distance_runs, plan,
    attributes, attributes_planned, shape_evals, samples, full_fold, close; plus ``cells``.
    """

    def __init__(self, scene: Scene, ctx=None, tap: float | None = None):
        self.scene = scene
        self.shapes = scene.visible_shapes()
        if not self.shapes:
            raise SceneError("the scene is empty: it has no visible shapes to mesh")
        self.ctx = ctx or mesh_context()
        self.ops = [Op(int(s.op)) for s in self.shapes]
        self.full_fold = tuple((i, int(op)) for i, op in enumerate(self.ops))
        self.samples = 0
        self.shape_evals = 0
        self.tap = float(tap) if tap else 1e-4 * _scene_size(scene)
        self._programs: dict[tuple, object] = {}
        with current(self.ctx):
            self._ubo = self.ctx.buffer(codegen.pack_shapes(scene).tobytes())
            # compiled now, so a scene the shader cannot take (past the uniform block's 455
            # shapes) falls back to the torch field before any work (api.make_field)
            self._program("POINTS")

    # --- programs and dispatch ---------------------------------------------------------------
    def _program(self, mode: str, side: int = 0):
        key = (mode, side)
        if key not in self._programs:
            try:
                prog = self.ctx.compute_shader(program_source(self.scene, mode, side))
            except Exception as e:  # noqa: BLE001 - a compile error is the driver's log
                raise GLUnavailable(f"the mesh field's {mode} program did not compile: {e}") from e
            if "Shapes" in prog:
                prog["Shapes"].binding = 0
            self._programs[key] = prog
        return self._programs[key]

    def _dispatch(self, prog, n: int, inputs, outputs) -> list[np.ndarray]:
        """Run prog over n invocations: inputs bound at 1.. (bytes-like), outputs (bytes per
        invocation) after them; returns each output's bytes as a flat float32 array."""
        bufs = [self.ctx.buffer(np.ascontiguousarray(a).tobytes()) for a in inputs]
        outs = [self.ctx.buffer(reserve=max(n * size, 4)) for size in outputs]
        try:
            for i, b in enumerate(bufs + outs):
                b.bind_to_storage_buffer(1 + i)
            self._ubo.bind_to_uniform_block(0)
            prog["u_n"].value = n
            groups = -(-n // GROUP)
            x = min(groups, MAX_GROUPS_X)
            prog.run(x, -(-groups // x))
            return [np.frombuffer(o.read(), np.float32)[:n * size // 4].copy()
                    for o, size in zip(outs, outputs)]
        finally:
            for b in bufs + outs:
                b.release()

    # --- evaluation ----------------------------------------------------------------------------
    def distance(self, points: np.ndarray, precise: bool = False) -> np.ndarray:
        """Distances (N,) of the whole scene at world points (N, 3); float32 (float64 arrays of
        float32 values when precise: the shader has no double distance)."""
        pts = np.ascontiguousarray(np.asarray(points).reshape(-1, 3), np.float32)
        out = np.empty(len(pts), np.float32)
        with current(self.ctx):
            prog = self._program("POINTS")
            for a in range(0, len(pts), BATCH):
                b = min(a + BATCH, len(pts))
                (out[a:b],) = self._dispatch(prog, b - a, [pts[a:b]], [4])
        self.samples += len(pts)
        self.shape_evals += len(pts) * len(self.shapes)
        return out.astype(np.float64) if precise else out

    def distance_runs(self, points, starts, folds) -> np.ndarray:
        """As ``SceneField.distance_runs``; every fold here is the full one (see plan)."""
        return self.distance(points)

    def cells(self, corners: np.ndarray, side: int, lo, h: float) -> np.ndarray:
        """(K, side, side, side) float32: the distance at sample corners[k] + (i, j, l) of the
        grid with origin lo and voxel h, for 0 <= i, j, l < side (corners in voxels, int)."""
        corners = np.ascontiguousarray(corners, np.int32).reshape(-1, 3)
        per = side ** 3
        out = np.empty((len(corners), per), np.float32)
        step = max(1, BATCH // per)
        with current(self.ctx):
            prog = self._program("CELLS", side)
            prog["u_lo"].value = tuple(float(v) for v in lo)
            prog["u_h"].value = float(h)
            for a in range(0, len(corners), step):
                b = min(a + step, len(corners))
                (flat,) = self._dispatch(prog, (b - a) * per, [corners[a:b]], [4])
                out[a:b] = flat.reshape(b - a, per)
        self.samples += out.size
        self.shape_evals += out.size * len(self.shapes)
        return out.reshape(len(corners), side, side, side)

    def attributes(self, points: np.ndarray, precise: bool = True, colour: bool = True):
        """(distance (N,), colour (N, 3) in [0, 1] or None, gradient (N, 3)), float64 arrays;
        the gradient by the viewport's tetrahedral central differences at reach ``tap``."""
        pts = np.ascontiguousarray(np.asarray(points).reshape(-1, 3), np.float32)
        dc = np.empty((len(pts), 4), np.float32)
        grad = np.empty((len(pts), 4), np.float32)
        with current(self.ctx):
            prog = self._program("ATTRIBUTES")
            prog["u_tap"].value = self.tap
            for a in range(0, len(pts), BATCH):
                b = min(a + BATCH, len(pts))
                out = self._dispatch(prog, b - a, [pts[a:b]], [16, 16])
                dc[a:b], grad[a:b] = out[0].reshape(-1, 4), out[1].reshape(-1, 4)
        self.samples += 5 * len(pts)
        c = np.clip(dc[:, 1:4], 0.0, 1.0).astype(np.float64) if colour else None
        return dc[:, 0].astype(np.float64), c, grad[:, :3].astype(np.float64)

    def colours_normals(self, points: np.ndarray):
        """(colour (N, 3) float32 in [0, 1], unit normal (N, 3) float32) at points."""
        _, c, g = self.attributes(points)
        n = g / np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-12)
        return c.astype(np.float32), n.astype(np.float32)

    def attributes_planned(self, points, plan, origin, block, blocks):
        """As ``SceneField.attributes_planned`` (no plan is needed: nothing is culled)."""
        return self.colours_normals(points)

    def plan(self, box_lo, box_hi, reach, cull: bool = True):
        """One group for every box: the full fold (see the module doc)."""
        from .field import Plan
        return Plan(np.zeros(len(box_lo), np.int64), [self.full_fold])

    def close(self) -> None:
        with current(self.ctx):
            for prog in self._programs.values():
                prog.release()
            self._programs.clear()
            if self._ubo is not None:
                self._ubo.release()
                self._ubo = None


def _scene_size(scene: Scene) -> float:
    """A length of the scene's size: its bounding box's longest side where finite, else 1."""
    try:
        from .grid import scene_bounds
        lo, hi = scene_bounds(scene)
        return float(np.max(hi - lo))
    except (ValueError, SceneError):
        return 1.0
