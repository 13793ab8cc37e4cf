"""The 3D viewport's image: the generated raymarcher drawn into the editor's own framebuffer.

Lazy: a new image is drawn only when what it shows changes (scene revision, view camera,
size, resolution scale, selection). Adaptive: while the user drags (camera or shape), the
image is drawn at a reduced scale chosen from the measured cost per pixel so a drag stays near
``target_seconds``, and upscaled with bilinear filtering. When things are still, the
full-resolution image is drawn progressively, a band of rows per UI frame (a scissor rectangle
around the same full-screen draw), into a second target that replaces the shown one when
complete: the UI never waits for a whole full-resolution frame. Each target has the
raymarcher's two outputs: colour, and (distance, shape id, hit, depth), which picking reads.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Optional

import numpy as np

from sdfcore.scene import Scene


# Composites the raymarched colour with an outline around the selected shapes, found from the
# shape-id target (no distance function here: those live only in shaders/ and sdf_torch).
MAX_OUTLINED = 32                # a larger multi-selection outlines its first 32 shapes
OUTLINE_FRAGMENT = """#version 330 core
#define MAX_OUTLINED """ + str(MAX_OUTLINED) + """
uniform sampler2D u_colour;
uniform sampler2D u_data;
uniform float u_selected[MAX_OUTLINED];
uniform int u_count;
uniform vec2 u_texel;
in vec2 v_uv;
out vec4 f_colour;
bool isSelected(vec2 uv) {
    vec4 d = texture(u_data, uv);
    if (d.z < 0.5) return false;
    for (int k = 0; k < u_count; k++)
        if (abs(d.y - u_selected[k]) < 0.5) return true;
    return false;
}
void main() {
    vec3 c = texture(u_colour, v_uv).rgb;
    bool inside = isSelected(v_uv);
    // eight taps, two pixels out: a 2-3 pixel outline for a third of a 5x5 kernel's cost
    const vec2 taps[8] = vec2[8](vec2(2, 0), vec2(-2, 0), vec2(0, 2), vec2(0, -2),
                                 vec2(1, 1), vec2(-1, 1), vec2(1, -1), vec2(-1, -1));
    bool edge = false;
    for (int i = 0; i < 8; i++)
        if (isSelected(v_uv + taps[i] * u_texel) != inside) edge = true;
    if (edge) c = mix(c, vec3(1.0, 0.62, 0.15), 0.85);
    f_colour = vec4(c, 1.0);
}
"""


@dataclass
class FrameStats:
    seconds: float = 0.0                    # cost of the last image (all bands together)
    scale: float = 1.0
    width: int = 0
    height: int = 0
    bands: int = 1


class Target:
    """Colour + data attachments and the outlined display copy, at one size."""

    def __init__(self, ctx, w: int, h: int):
        import moderngl
        self.size = (w, h)
        self.colour = ctx.texture((w, h), 4)
        self.colour.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self.data = ctx.texture((w, h), 4, dtype="f4")
        self.data.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.fbo = ctx.framebuffer([self.colour, self.data])
        self.display = ctx.texture((w, h), 4)
        self.display.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self.display_fbo = ctx.framebuffer([self.display])
        # bind the new one before anything old is released: moderngl re-binds the last bound
        # framebuffer after creating one, and a deleted one is a GL error
        self.fbo.use()
        self.shown = self.colour
        self.drawn_scene: Optional[Scene] = None

    def release(self) -> None:
        for obj in (self.fbo, self.display_fbo, self.colour, self.data, self.display):
            obj.release()


class Viewport:
    MIN_SCALE = 0.125                   # 1280x720 -> 160x90 at most
    BAND_SECONDS = 0.12                 # a full-resolution band's cost: the UI's frame while refining

    def __init__(self, ctx, renderer, target_seconds: float = 1 / 40):
        self.ctx, self.renderer = ctx, renderer
        self.target_seconds = target_seconds
        self.front: Optional[Target] = None     # shown
        self.back: Optional[Target] = None      # being refined, band by band
        self._key = None
        self._refine = None                     # (key, next band, bands, seconds so far)
        self.progressive = True
        self.scale = 1.0
        self.stats = FrameStats()
        self.frames_drawn = 0
        self.error: Optional[str] = None
        # cost model, measured: seconds = fixed_cost + pixel_cost * pixels (llvmpipe has a
        # per-draw overhead that dominates small frames, so one ratio would mislead)
        self.pixel_cost: Optional[float] = None
        self.fixed_cost = 0.0
        self._outline = None
        self.depth = None                   # a cached read of the data target (the grid uses it)

    # the shown target's parts, for picking, the grid and tests
    colour = property(lambda self: self.front.colour if self.front else None)
    data = property(lambda self: self.front.data if self.front else None)
    fbo = property(lambda self: self.front.fbo if self.front else None)
    shown = property(lambda self: self.front.shown if self.front else None)
    drawn_scene = property(lambda self: self.front.drawn_scene if self.front else None)

    @property
    def refining(self) -> bool:
        return self._refine is not None

    def _target(self, which: str, w: int, h: int) -> Target:
        t = getattr(self, which)
        if t is None or t.size != (w, h):
            new = Target(self.ctx, w, h)
            if t is not None:
                t.release()
            setattr(self, which, new)
            t = new
        return t

    def choose_scale(self, width: int, height: int, interacting: bool, adaptive: bool,
                     budget_seconds: Optional[float] = None) -> float:
        if self.frames_drawn == 0 and adaptive:
            return 0.5                      # the very first frame: show the editor sooner
        if not (interacting and adaptive) or self.pixel_cost is None:
            return 1.0
        budget = (budget_seconds or self.target_seconds) - self.fixed_cost
        if budget <= 0:
            return self.MIN_SCALE
        want = budget / max(self.pixel_cost * width * height, 1e-12)
        scale = math.sqrt(min(want, 1.0))
        # quantise so small cost jitter does not re-render at a slightly different size
        return max(self.MIN_SCALE, math.floor(scale * 20) / 20)

    def _composite(self, t: Target, selected: tuple) -> None:
        if not selected:
            t.shown = t.colour               # nothing to outline: show the render as it is
            return
        if self._outline is None:
            from sdfcore.codegen import VERTEX_SOURCE
            prog = self.ctx.program(vertex_shader=VERTEX_SOURCE, fragment_shader=OUTLINE_FRAGMENT)
            self._outline = (prog, self.ctx.vertex_array(prog, []))
        prog, vao = self._outline
        w, h = t.size
        t.colour.use(0)
        t.data.use(1)
        prog["u_colour"].value, prog["u_data"].value = 0, 1
        prog["u_selected"].value = [float(v) for v in selected] + [-1.0] * (MAX_OUTLINED - len(selected))
        prog["u_count"].value = len(selected)
        prog["u_texel"].value = (1.0 / w, 1.0 / h)
        t.display_fbo.use()
        t.display_fbo.viewport = (0, 0, w, h)
        vao.render(vertices=3)
        t.shown = t.display

    def _draw(self, t: Target, scene: Scene, rows=None) -> None:
        """The raymarcher into target t; `rows` (y0, y1) limits it to a band via the scissor."""
        w, h = t.size
        if rows is None:
            t.fbo.scissor = None
            t.fbo.clear(0.0, 0.0, 0.0, 1.0)
        else:
            t.fbo.scissor = (0, rows[0], w, rows[1] - rows[0])
        t.drawn_scene = self.renderer.draw(scene, t.fbo, w, h)
        t.fbo.scissor = None
        self.error = self.renderer.error

    SMALL = 40_000                          # frames below this many pixels teach the fixed cost

    def predict(self, pixels: int) -> float:
        return self.fixed_cost + (self.pixel_cost or 0.0) * pixels

    def _learn(self, seconds: float, pixels: int) -> None:
        # a frame of a new structure includes the shader compile: do not learn from it
        if self.pixel_cost is not None and seconds > 2 * self.predict(pixels) + 0.05:
            return
        setups = getattr(self.renderer, "compiles", 0) + getattr(self.renderer, "allocations", 0)
        if setups != getattr(self, "_setups_seen", 0):  # nor from one that compiled or allocated
            self._setups_seen = setups
            return
        if pixels < self.SMALL:
            fixed = max(seconds - (self.pixel_cost or 0.0) * pixels, 0.0)
            self.fixed_cost = 0.5 * (self.fixed_cost + fixed)
            return
        cost = max(seconds - self.fixed_cost, 0.1 * seconds) / pixels
        self.pixel_cost = cost if self.pixel_cost is None else 0.5 * (self.pixel_cost + cost)

    def update(self, scene: Scene, camera, revision: int, width: int, height: int,
               interacting: bool = False, adaptive: bool = True, selected=None) -> bool:
        """Draw what changed; True when a new image is ready to show. `selected`: the scene
        index (or indices) of the shapes to outline. While a progressive image is incomplete, each call draws
        one more band and returns False until the last."""
        width, height = max(int(width), 1), max(int(height), 1)
        scale = self.choose_scale(width, height, interacting, adaptive)
        cam_key = (tuple(camera.position), tuple(camera.target), tuple(camera.up), camera.fov_y)
        if selected is None or isinstance(selected, int):
            selected = () if selected is None else (selected,)
        selected = tuple(selected)
        key = (revision, cam_key, width, height, scale, selected)
        if key == self._key:
            return False
        w, h = max(1, round(width * scale)), max(1, round(height * scale))
        view_scene = Scene(shapes=scene.shapes, camera=camera, light=scene.light,
                           settings=scene.settings, name=scene.name)
        visible = [i for i, s in enumerate(scene.shapes) if s.visible]
        outline = tuple(visible.index(i) for i in selected if i in visible)[:MAX_OUTLINED]
        estimate = self.predict(w * h) if self.pixel_cost is not None else 0.0
        progressive = (self.progressive and scale == 1.0 and self.front is not None
                       and estimate > 1.5 * self.BAND_SECONDS)
        if not progressive:
            self._refine = None
            t = self._target("front", w, h)
            t0 = time.perf_counter()
            self._draw(t, view_scene)
            self._composite(t, outline)
            self.ctx.finish()               # honest timing, and the image is ready to show
            seconds = time.perf_counter() - t0
            self._learn(seconds, w * h)
            self._shown(key, FrameStats(seconds, scale, w, h, 1))
            return True
        if self._refine is None or self._refine[0] != key:
            bands = min(32, max(2, math.ceil(estimate / self.BAND_SECONDS)))
            self._refine = (key, 0, bands, 0.0)
            # show the change at once at a reduced scale (a few drag frames' worth); bands follow
            quick = self.choose_scale(width, height, True, True, budget_seconds=4 * self.target_seconds)
            if quick < 1.0:
                qw, qh = max(1, round(width * quick)), max(1, round(height * quick))
                t = self._target("front", qw, qh)
                t0 = time.perf_counter()
                self._draw(t, view_scene)
                self._composite(t, outline)
                self.ctx.finish()
                self._learn(time.perf_counter() - t0, qw * qh)
                self.stats = FrameStats(time.perf_counter() - t0, quick, qw, qh, 1)
                self.frames_drawn += 1
                self.depth = None
                return True
        _key, band, bands, spent = self._refine
        t = self._target("back", w, h)
        y0, y1 = h * band // bands, h * (band + 1) // bands
        t0 = time.perf_counter()
        self._draw(t, view_scene, (y0, y1))
        self.ctx.finish()
        band_seconds = time.perf_counter() - t0
        self._learn(band_seconds, w * (y1 - y0))
        spent += band_seconds
        if band + 1 < bands:
            self._refine = (key, band + 1, bands, spent)
            return False
        self._composite(t, outline)
        self.front, self.back = t, self.front
        self._refine = None
        self._shown(key, FrameStats(spent, scale, w, h, bands))
        return True

    def _shown(self, key, stats: FrameStats) -> None:
        self.stats, self.scale, self._key = stats, stats.scale, key
        self.frames_drawn += 1
        self.depth = None

    def invalidate(self) -> None:
        self._key = None
        self._refine = None

    def pick(self, scene: Scene, u: float, v: float) -> Optional[int]:
        """Scene index of the shape under (u, v) in [0, 1] (v from the top), or None."""
        if self.front is None:
            return None
        w, h = self.front.size
        x = min(max(int(u * w), 0), w - 1)
        y = min(max(int((1 - v) * h), 0), h - 1)
        raw = self.front.fbo.read(viewport=(x, y, 1, 1), components=4, attachment=1, dtype="f4")
        dist, sid, hit, _depth = np.frombuffer(raw, np.float32)
        if hit < 0.5 or sid < 0:
            return None
        drawn = self.drawn_scene or scene
        visible = [i for i, s in enumerate(scene.shapes) if s.visible]
        k = int(round(float(sid)))
        if len(drawn.visible_shapes()) != len(visible) or not 0 <= k < len(visible):
            return None                     # the image is of an older structure
        return visible[k]

    def read_colour(self) -> np.ndarray:
        w, h = self.front.size
        rgb = np.frombuffer(self.front.shown.read(), np.uint8).reshape(h, w, 4)[::-1, :, :3]
        return np.ascontiguousarray(rgb)

    def release(self) -> None:
        rest = getattr(self.renderer, "bind_resting_framebuffer", None)
        if rest is not None:
            rest()                      # never release the bound framebuffer (see there)
        for t in (self.front, self.back):
            if t is not None:
                t.release()
        if self._outline is not None:
            for obj in reversed(self._outline):
                obj.release()
            self._outline = None
        self.front = self.back = None
        self._refine = None
