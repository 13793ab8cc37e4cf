"""Headless rendering of a scene with the generated GLSL, through EGL (Mesa llvmpipe works).

One ``Renderer`` owns a program cache keyed by the scene's structure: a parameter edit is a
uniform upload, a structural edit compiles once, and a failed compile keeps the last good
program (the error is kept in ``Renderer.error``) so a live view never goes black.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from . import codegen, deferred_codegen
from .scene import EMPTY, Scene

_CONTEXT = None


class ShaderError(RuntimeError):
    """A generated shader failed to compile or link; the message holds the driver's log."""


def gl_context():
    """The process-wide standalone context (EGL when there is no display)."""
    global _CONTEXT
    if _CONTEXT is None:
        import moderngl
        backend = os.environ.get("SDFNET_GL_BACKEND", "egl")
        try:
            _CONTEXT = moderngl.create_standalone_context(backend=backend, require=330)
        except Exception as e:  # noqa: BLE001 - the driver's error is the useful part
            raise RuntimeError(
                f"could not create an OpenGL 3.3 context through {backend}: {e}. On Debian, "
                "install libegl1 libegl-mesa0 libgl1-mesa-dri") from e
    return _CONTEXT


@dataclass
class RenderResult:
    colour: np.ndarray       # (H, W, 3) uint8, row 0 at the top
    distance: np.ndarray     # (H, W) float32 ray distance to the hit, 0 where nothing is hit
    depth: np.ndarray        # (H, W) float32 depth along the camera axis, 0 where nothing is hit
    shape_id: np.ndarray     # (H, W) int32 index among visible shapes, -1 for background
    mask: np.ndarray         # (H, W) bool, True where a surface is hit

    def save(self, path: str) -> None:
        from .io_utils import save_png
        save_png(path, self.colour)


def culling_pays(ctx) -> bool:
    """Bounding-sphere culling (codegen.scene_map) pays on GPUs; on Mesa's llvmpipe it costs.

    Measured with bench/render.py on llvmpipe (2 cores): a 64-shape scene drew in 2.5 s of
    CPU per 512^2 frame unculled and 5.3 s culled, 4 shapes 0.16 s against 0.38 s: the bound
    tests cost as much as the cheap primitives they would skip. Set SDFNET_CULL=1/0 to force.
    """
    forced = os.environ.get("SDFNET_CULL")
    if forced is not None:
        return forced not in ("0", "false", "no")
    return "llvmpipe" not in ctx.info.get("GL_RENDERER", "").lower()


def deferred_default() -> bool:
    """Draw eligible scenes shape by shape (deferred_codegen.deferred_eligible); SDFNET_DEFERRED=0 not."""
    return os.environ.get("SDFNET_DEFERRED", "1") not in ("0", "false", "no")


def lighting_scale_default() -> int:
    """G-buffer pixels per shadow and occlusion sample along x and y: 2 (a quarter of the
    pixels, upsampled by shape and distance in the resolve pass); SDFNET_LIGHTING_SCALE=1:
    every pixel."""
    value = os.environ.get("SDFNET_LIGHTING_SCALE", "2")
    if value not in ("1", "2"):
        raise ValueError(f"SDFNET_LIGHTING_SCALE must be 1 or 2, not {value!r}")
    return int(value)


@dataclass
class GBuffer:
    """The deferred path's targets, allocated at the largest size drawn so far; the shadow and
    occlusion ones at 1/scale of it, with their own depth buffer."""
    size: tuple[int, int]
    scale: int
    data: object            # (ray distance, shape id or -1, octahedral normal): deferred.glsl
    depth: object
    shadow: object
    ao0: object
    ao1: object
    light: object           # the light pass's (shadow and occlusion, distance, id, normal)
    low_depth: object       # the G-buffer's depth at the lighting scale, the sky at 0
    geometry: object        # framebuffers: data + depth
    shadows: object         # shadow (+ low_depth, tested, never written)
    occlusion: object       # ao0 + ao1 (+ low_depth, likewise)
    lights: object          # light
    low_depths: object      # low_depth alone

    def release(self) -> None:
        for obj in (self.geometry, self.shadows, self.occlusion, self.lights, self.low_depths,
                    self.data, self.depth, self.shadow, self.ao0, self.ao1, self.light, self.low_depth):
            obj.release()


class Renderer:
    def __init__(self, ctx=None, cull: bool | None = None, deferred: bool | None = None,
                 lighting_scale: int | None = None):
        self.ctx = ctx or gl_context()
        self.cull = culling_pays(self.ctx) if cull is None else cull
        self.deferred = deferred_default() if deferred is None else deferred
        self.lighting_scale = lighting_scale_default() if lighting_scale is None else lighting_scale
        if self.lighting_scale not in (1, 2):
            raise ValueError(f"lighting_scale must be 1 or 2, not {self.lighting_scale!r}")
        self._gbuffer: GBuffer | None = None
        self._failed: dict[str, str] = {}       # deferred programs that did not compile
        self.allocations = 0    # G-buffer (re)allocations: like compiles, a frame's one-off cost
        self._programs: dict[str, object] = {}
        self._good_key: str | None = None
        self._good_scene: Scene | None = None
        self.error: str | None = None
        # which pipeline drew the last frame: "deferred" (one draw per shape) or "single" (the
        # one-pass shader); None before the first. Tests assert it, so a comparison of the two
        # paths cannot silently compare the single pass with itself.
        self.last_pipeline: str | None = None
        self._fbos: dict[tuple[int, int], tuple] = {}
        self._vao_cache: dict[int, object] = {}
        self.compiles = 0
        # a dict to profile the deferred passes: each pass then ends in ctx.finish() and adds
        # its process time (seconds, llvmpipe's threads together) under its name (bench/)
        self.pass_seconds: dict[str, float] | None = None

    # --- programs --------------------------------------------------------------------------
    def _compile(self, scene: Scene, source_fn):
        try:
            prog = self.ctx.program(vertex_shader=codegen.VERTEX_SOURCE,
                                    fragment_shader=source_fn(scene))
        except Exception as e:  # moderngl raises a plain Error with the driver's log
            raise ShaderError(str(e)) from e
        self.compiles += 1
        return prog

    def program_for(self, scene: Scene, source_fn=None, tag: str = "view"):
        """The compiled program for the scene's structure; the last good one if compile fails."""
        if source_fn is None:
            source_fn = lambda s: codegen.fragment_source(s, cull=self.cull)  # noqa: E731
        key = tag + ":" + scene.structure_key()
        if key not in self._programs:
            try:
                self._programs[key] = self._compile(scene, source_fn)
                self.error = None
            except ShaderError as e:
                self.error = str(e)
                if tag == "view" and self._good_key is not None:
                    return self._programs[self._good_key], self._good_scene
                raise
        if tag == "view":
            self._good_key, self._good_scene = key, scene
        return self._programs[key], scene

    def vao_for(self, prog):
        """The (cached) attribute-less vertex array that draws a program's full-screen triangle."""
        vao = self._vao_cache.get(id(prog))
        if vao is None:
            vao = self.ctx.vertex_array(prog, [])
            self._vao_cache[id(prog)] = vao
        return vao

    def bind_resting_framebuffer(self) -> None:
        """Bind a framebuffer that lives as long as the renderer. Releasing the bound one leaves
        the context on a deleted name, and moderngl's next framebuffer creation restores that
        name: GL_INVALID_OPERATION."""
        self._fbo(1, 1)[0].use()

    def _fbo(self, width: int, height: int):
        key = (width, height)
        if key not in self._fbos:
            colour = self.ctx.texture((width, height), 4)
            data = self.ctx.texture((width, height), 4, dtype="f4")
            self._fbos[key] = (self.ctx.framebuffer([colour, data]), colour, data)
        return self._fbos[key]

    @staticmethod
    def _upload_shapes(ctx, prog, scene: Scene, spheres=None):
        if "u_group_sphere" in prog:
            group_spheres, ks = codegen.pack_groups(scene)
            prog["u_group_sphere"].write(group_spheres.tobytes())
            if "u_group_k" in prog:
                prog["u_group_k"].write(ks.tobytes())
        if "Shapes" not in prog:
            return None
        ubo = ctx.buffer(codegen.pack_shapes(scene, spheres).tobytes())
        prog["Shapes"].binding = 0
        ubo.bind_to_uniform_block(0)
        return ubo

    # --- rendering -------------------------------------------------------------------------
    def set_uniforms(self, prog, scene: Scene, width: int, height: int, values=None) -> None:
        """The camera, light and settings uniforms (`values`: uniform_values, computed once)."""
        for name, value in (values or self.uniform_values(scene, width, height)).items():
            member = prog.get(name, None)   # the compiler drops uniforms a program does not use
            if member is not None:          # (get, not `in`: moderngl's `in` walks every name)
                member.value = value

    @staticmethod
    def uniform_values(scene: Scene, width: int, height: int, spheres=None) -> dict:
        cam, light, st = scene.camera, scene.light, scene.settings
        f, r, u = cam.basis()
        values = {
            "u_cam_pos": tuple(cam.position), "u_cam_fwd": tuple(f), "u_cam_right": tuple(r),
            "u_cam_up": tuple(u), "u_tan_half_fov": math.tan(math.radians(cam.fov_y) / 2),
            "u_resolution": (float(width), float(height)),
            "u_light_dir": tuple(light.direction), "u_light_col": tuple(light.colour),
            "u_ambient": light.ambient, "u_max_steps": int(st.max_steps),
            "u_hit_eps": st.hit_epsilon, "u_max_dist": st.max_distance,
            "u_step_scale": codegen.step_scale(scene), "u_shadows": int(st.shadows),
            "u_ao": int(st.ambient_occlusion), "u_original_look": int(st.original_look),
            "u_sky_bottom": tuple(st.sky_bottom), "u_sky_top": tuple(st.sky_top),
            "u_bound": codegen.scene_bound(scene, spheres),
        }
        return values

    def draw(self, scene: Scene, fbo, width: int, height: int) -> Scene:
        """Draw into any framebuffer (the editor passes its own); returns the scene drawn.

        Scenes of hard unions take the deferred path (one draw per shape, see
        shaders/deferred.glsl); everything else, and a deferred program that fails to compile,
        the single-pass shader. Both write the same two outputs (colour; distance, id, hit,
        depth) and honour the framebuffer's scissor (the editor's bands)."""
        failed = None
        geometry = deferred_codegen.deferred_geometry(scene) if self.deferred else None
        if geometry is not None:
            boxes, spheres = geometry
            try:
                self._draw_deferred(scene, fbo, width, height, spheres, boxes)
                self.last_pipeline = "deferred"
                return scene
            except ShaderError as e:
                failed = str(e)
        prog, scene = self.program_for(scene)
        self.error = failed or self.error     # after a failed compile: the last good scene
        spheres = codegen.shape_spheres(scene)      # once: for the bound and for the records
        self.set_uniforms(prog, scene, width, height, self.uniform_values(scene, width, height, spheres))
        ubo = self._upload_shapes(self.ctx, prog, scene, spheres)
        fbo.use()
        fbo.viewport = (0, 0, width, height)
        self.vao_for(prog).render(vertices=3)
        self.last_pipeline = "single"
        if ubo is not None:
            ubo.release()
        return scene

    # --- the deferred path ---------------------------------------------------------------------
    def deferred_program(self, pass_name: str, index: int | None = None, capacity: int = 64):
        """(program, vertex array) of one deferred pass, compiled once per (pass, type, size)."""
        key = f"deferred:{pass_name}:{index}:{capacity}"
        if key in self._failed:             # do not retry a broken program every frame
            raise ShaderError(self._failed[key])
        if key not in self._programs:
            vertex = {"sky": codegen.VERTEX_SOURCE, "depth": codegen.VERTEX_SOURCE,
                      "light": codegen.VERTEX_SOURCE, "resolve": deferred_codegen.TILES_VERTEX,
                      "shadow": deferred_codegen.POLYGON_VERTEX}.get(pass_name, deferred_codegen.IMPOSTOR_VERTEX)
            try:
                prog = self.ctx.program(vertex_shader=vertex, fragment_shader=deferred_codegen.deferred_source(
                    pass_name, index, capacity))
            except Exception as e:  # noqa: BLE001 - moderngl raises a plain Error with the log
                self._failed[key] = str(e)
                raise ShaderError(str(e)) from e
            self.compiles += 1
            self._programs[key] = prog
        prog = self._programs[key]
        return prog, self.vao_for(prog)

    def _targets(self, width: int, height: int) -> GBuffer:
        g, scale = self._gbuffer, self.lighting_scale
        if g is not None and g.size[0] >= width and g.size[1] >= height and g.scale == scale:
            return g
        if g is not None:
            width, height = max(width, g.size[0]), max(height, g.size[1])
            g.release()
        ctx, size = self.ctx, (width, height)
        low = (-(-width // scale), -(-height // scale))
        self.allocations += 1
        data = ctx.texture(size, 4, dtype="f4")
        depth = ctx.depth_renderbuffer(size)
        shadow, ao1 = ctx.texture(low, 1, dtype="f4"), ctx.texture(low, 1, dtype="f4")
        ao0, light = ctx.texture(low, 4, dtype="f4"), ctx.texture(low, 4, dtype="f4")
        low_depth = ctx.depth_renderbuffer(low)
        shadows = ctx.framebuffer([shadow], low_depth)
        occlusion = ctx.framebuffer([ao0, ao1], low_depth)
        shadows.depth_mask = occlusion.depth_mask = False   # their clears keep the depth too
        self._gbuffer = GBuffer(size, scale, data, depth, shadow, ao0, ao1, light, low_depth,
                                ctx.framebuffer([data], depth), shadows, occlusion,
                                ctx.framebuffer([light]),
                                ctx.framebuffer(depth_attachment=low_depth))
        return self._gbuffer

    def _draw_deferred(self, scene: Scene, fbo, width: int, height: int, spheres, boxes) -> None:
        import moderngl
        ctx = self.ctx
        shapes = scene.visible_shapes()
        capacity = deferred_codegen.deferred_capacity(len(shapes))
        programs = {(p, s.index): self.deferred_program(p, s.index, capacity)
                    for p in deferred_codegen.DEFERRED_PASSES for s in shapes}
        resolve, sky = self.deferred_program("resolve", None, capacity)[0], self.deferred_program("sky")
        light, depth = self.deferred_program("light"), self.deferred_program("depth")
        g = self._targets(width, height)
        scale = g.scale
        samplers = {"u_gdata": g.data, "u_shadow": g.shadow, "u_ao0": g.ao0, "u_ao1": g.ao1,
                    "u_light": g.light}
        values = self.uniform_values(scene, width, height, spheres)
        values["u_scale"] = scale
        values["u_light_last"] = ((width - 1) // scale, (height - 1) // scale)
        unique = {id(p): p for p, _ in programs.values()}      # one per pass and shape type
        for prog in list(unique.values()) + [resolve, sky[0], light[0], depth[0]]:
            self.set_uniforms(prog, scene, width, height, values)
            if prog.get("Shapes", None) is not None:
                prog["Shapes"].binding = 0
            if prog.get("Boxes", None) is not None:
                prog["Boxes"].binding = 1
            for unit, name in enumerate(samplers):
                if prog.get(name, None) is not None:
                    prog[name].value = unit
        ctx.disable(moderngl.BLEND | moderngl.DEPTH_TEST)   # whatever the caller left on
        clock = _PassClock(ctx, self.pass_seconds)
        fbo.use()
        fbo.viewport = (0, 0, width, height)
        sky[1].render(vertices=3)                   # the whole band; shapes' tiles follow
        clock("sky")

        rects = deferred_codegen.impostor_rects(scene, width, height, spheres, boxes)
        hulls = rects["shadow_polygon"].astype(np.float32)
        tiles = deferred_codegen.covered_tiles(rects["primary"], width, height)
        bands = deferred_codegen.pass_bands(tiles, fbo.scissor, width, height, scale)
        if bands is None:                   # nothing of a shape inside the caller's scissor
            return
        work, low_size, low_band = bands
        ubo = ctx.buffer(codegen.pack_shapes(scene, spheres, capacity, boxes[2:]).tobytes())
        ubo.bind_to_uniform_block(0)
        box_ubo = ctx.buffer(deferred_codegen.pack_boxes(scene, boxes, capacity).tobytes())
        box_ubo.bind_to_uniform_block(1)
        st = scene.settings

        def use(target, size, scissor, clear=None, depth=1.0, sample=True) -> None:
            target.viewport = (0, 0) + size
            target.scissor = scissor
            if clear is not None:
                target.clear(*clear, depth=depth, viewport=scissor)
            target.use()
            for unit, tex in enumerate(samplers.values() if sample else ()):
                tex.use(unit)

        def draw_pass(pass_name: str) -> None:
            for i, s in enumerate(shapes):
                x0, y0, x1, y1 = rects[pass_name][i]
                if x0 >= x1 or y0 >= y1:
                    continue
                prog, vao = programs[(pass_name, s.index)]
                prog["u_index"].value = i
                if pass_name == "shadow":   # the swept sphere's hull, inside its rectangle
                    prog["u_polygon"].write(hulls[i].tobytes())
                    prog["u_depth"].value = rects["shadow_depth"][i]
                    vao.render(moderngl.TRIANGLE_FAN, vertices=8)
                    continue
                prog["u_rect"].value = (x0, y0, x1, y1)
                if pass_name == "ao":       # (the primary pass writes its own depth)
                    prog["u_depth"].value = rects["ao_depth"][i]
                vao.render(moderngl.TRIANGLE_STRIP, vertices=4)

        vbo = ctx.buffer(deferred_codegen.tile_vertices(tiles, width, height).tobytes())
        vao = ctx.vertex_array(resolve, [(vbo, "2f", "in_pos")])
        extra = not st.original_look and (st.shadows or st.ambient_occlusion)
        try:
            # (the primary pass writes the G-buffer: it samples nothing; id -1 is sky)
            use(g.geometry, (width, height), work, (0.0, -1.0, 0.0, 0.0), sample=False)
            clock("setup")
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.depth_func = "<"
            draw_pass("primary")
            clock("primary")
            if extra:                       # the G-buffer's depth at the samples, the sky at 0
                use(g.low_depths, low_size, low_band, (0.0,) * 4, depth=0.0)
                ctx.depth_func = "1"        # always
                depth[1].render(vertices=3)
                clock("depth")
            # each shadow and occlusion outline lies at the nearest depth it can matter at:
            # where the G-buffer holds a nearer surface, or sky (depth 0), the early depth test
            # drops its fragments before the shader runs
            ctx.depth_func = "<"
            ctx.blend_equation = moderngl.MIN
            ctx.enable(moderngl.BLEND)
            if extra and st.shadows:
                use(g.shadows, low_size, low_band, (1.0, 1.0, 1.0, 1.0))
                draw_pass("shadow")
                clock("shadow")
            if extra and st.ambient_occlusion:
                use(g.occlusion, low_size, low_band, (EMPTY,) * 4)
                draw_pass("ao")
                clock("ao")
            ctx.disable(moderngl.BLEND | moderngl.DEPTH_TEST)
            if extra:
                use(g.lights, low_size, low_band)
                light[1].render(vertices=3)
                clock("light")
        finally:
            ctx.disable(moderngl.BLEND | moderngl.DEPTH_TEST)
            ctx.blend_equation = moderngl.FUNC_ADD
            ctx.depth_func = "<"
        fbo.use()                           # the caller's scissor: the band it asked for
        fbo.viewport = (0, 0, width, height)
        for unit, tex in enumerate(samplers.values()):
            tex.use(unit)
        vao.render()
        clock("resolve")
        for obj in (vao, vbo, ubo, box_ubo):
            obj.release()

    def render(self, scene: Scene, width: int = 512, height: int = 512) -> RenderResult:
        fbo, colour, data = self._fbo(width, height)
        fbo.clear(0.0, 0.0, 0.0, 0.0)
        self.draw(scene, fbo, width, height)
        rgb = np.frombuffer(colour.read(), np.uint8).reshape(height, width, 4)[::-1, :, :3]
        d = np.frombuffer(data.read(), np.float32).reshape(height, width, 4)[::-1]
        hit = d[..., 2] > 0.5
        return RenderResult(colour=np.ascontiguousarray(rgb),
                            distance=np.ascontiguousarray(d[..., 0]),
                            depth=np.ascontiguousarray(d[..., 3]),
                            shape_id=np.where(hit, d[..., 1], -1).astype(np.int32),
                            mask=hit)

    # --- evaluating at points (the parity test's GL path) -----------------------------------
    def evaluate(self, scene: Scene, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance (N,) and blended colour (N, 3) of the scene at points (N, 3), on the GPU."""
        pts = np.asarray(points, np.float32).reshape(-1, 3)
        n = len(pts)
        width = min(n, 1024)
        height = -(-n // width)
        buf = np.zeros((height * width, 4), np.float32)
        buf[:n, :3] = pts
        prog, _ = self.program_for(scene, codegen.probe_source, tag="probe")
        tex = self.ctx.texture((width, height), 4, buf.tobytes(), dtype="f4")
        tex.filter = (self.ctx.NEAREST, self.ctx.NEAREST)
        out = self.ctx.texture((width, height), 4, dtype="f4")
        ids = self.ctx.texture((width, height), 4, dtype="f4")
        fbo = self.ctx.framebuffer([out, ids])
        try:
            tex.use(0)
            if "u_points" in prog:
                prog["u_points"].value = 0
            ubo = self._upload_shapes(self.ctx, prog, scene)
            fbo.use()
            fbo.viewport = (0, 0, width, height)
            self.vao_for(prog).render(vertices=3)
            res = np.frombuffer(out.read(), np.float32).reshape(-1, 4)[:n]
            if ubo is not None:
                ubo.release()
        finally:
            self.bind_resting_framebuffer()
            for obj in (fbo, out, ids, tex):
                obj.release()
        return res[:, 0].copy(), res[:, 1:4].copy()


class _PassClock:
    """Adds each pass's process time to `seconds` (when it is a dict; else does nothing)."""

    def __init__(self, ctx, seconds: dict | None):
        import time
        self.ctx, self.seconds, self.now = ctx, seconds, time.process_time
        if seconds is not None:
            ctx.finish()
            self.t = self.now()

    def __call__(self, name: str) -> None:
        if self.seconds is not None:
            self.ctx.finish()
            t = self.now()
            self.seconds[name] = self.seconds.get(name, 0.0) + t - self.t
            self.t = t


_DEFAULT: Renderer | None = None


def default_renderer() -> Renderer:
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = Renderer()
    return _DEFAULT


def render(scene: Scene, width: int = 512, height: int = 512) -> RenderResult:
    return default_renderer().render(scene, width, height)
