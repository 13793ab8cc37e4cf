"""The 3D viewport's image: the generated raymarcher drawn into the editor's own framebuffer.

Lazy: a new image is drawn only when what it shows changes (scene revision, view camera,
size or resolution scale). Adaptive: while the user drags (camera or shape), the image is
drawn at a reduced scale chosen from the measured cost of the last frame so a drag stays near
``target_seconds``, and upscaled with bilinear filtering; when things are still, one
full-resolution frame follows. The framebuffer has the raymarcher's two outputs: colour, and
(distance, shape id, hit, depth), which picking reads one pixel of.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Optional

import numpy as np

from sdfcore.scene import Scene


# Composites the raymarched colour with an outline around the selected shape, found from the
# shape-id target (no distance function here: those live only in shaders/ and sdf_torch).
OUTLINE_FRAGMENT = """#version 330 core
uniform sampler2D u_colour;
uniform sampler2D u_data;
uniform float u_selected;
uniform vec2 u_texel;
in vec2 v_uv;
out vec4 f_colour;
bool isSelected(vec2 uv) {
    vec4 d = texture(u_data, uv);
    return d.z > 0.5 && abs(d.y - u_selected) < 0.5;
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
    seconds: float = 0.0
    scale: float = 1.0
    width: int = 0
    height: int = 0


class Viewport:
    MIN_SCALE = 0.125                   # 1280x720 -> 160x90 at most

    def __init__(self, ctx, renderer, target_seconds: float = 1 / 40):
        self.ctx, self.renderer = ctx, renderer
        self.target_seconds = target_seconds
        self.colour = None
        self.data = None
        self.fbo = None
        self._tex_size = (0, 0)
        self._key = None
        self.scale = 1.0
        self.stats = FrameStats()
        self.frames_drawn = 0
        self.error: Optional[str] = None
        self.drawn_scene: Optional[Scene] = None
        self.pixel_cost = None              # seconds per pixel, measured (for the adaptive scale)
        self.display = None                 # colour + selection outline
        self.shown = None                   # what the editor shows: display or colour
        self._display_fbo = None
        self._outline = None

    def _ensure(self, w: int, h: int) -> None:
        if self._tex_size == (w, h):
            return
        import moderngl
        old = (self.fbo, self.colour, self.data, self._display_fbo, self.display)
        self.colour = self.ctx.texture((w, h), 4)
        self.colour.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self.data = self.ctx.texture((w, h), 4, dtype="f4")
        self.data.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.fbo = self.ctx.framebuffer([self.colour, self.data])
        self.display = self.ctx.texture((w, h), 4)
        self.display.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self._display_fbo = self.ctx.framebuffer([self.display])
        # bind the new one before releasing the old: moderngl re-binds the last bound
        # framebuffer after creating one, and a deleted one is a GL error
        self.fbo.use()
        for obj in old:
            if obj is not None:
                obj.release()
        self._tex_size = (w, h)

    def choose_scale(self, width: int, height: int, interacting: bool, adaptive: bool) -> float:
        if self.frames_drawn == 0 and adaptive:
            return 0.5                      # the very first frame: show the editor sooner
        if not (interacting and adaptive) or self.pixel_cost is None:
            return 1.0
        want = self.target_seconds / max(self.pixel_cost * width * height, 1e-9)
        scale = math.sqrt(min(want, 1.0))
        # quantise so small cost jitter does not re-render at a slightly different size
        return max(self.MIN_SCALE, math.floor(scale * 20) / 20)

    def _composite(self, selected: Optional[int]) -> None:
        if self._outline is None:
            from sdfcore.codegen import VERTEX_SOURCE
            prog = self.ctx.program(vertex_shader=VERTEX_SOURCE, fragment_shader=OUTLINE_FRAGMENT)
            self._outline = (prog, self.ctx.vertex_array(prog, []))
        prog, vao = self._outline
        w, h = self._tex_size
        self.colour.use(0)
        self.data.use(1)
        prog["u_colour"].value, prog["u_data"].value = 0, 1
        prog["u_selected"].value = float(selected) if selected is not None else -10.0
        prog["u_texel"].value = (1.0 / w, 1.0 / h)
        self._display_fbo.use()
        self._display_fbo.viewport = (0, 0, w, h)
        vao.render(vertices=3)

    def update(self, scene: Scene, camera, revision: int, width: int, height: int,
               interacting: bool = False, adaptive: bool = True, selected: Optional[int] = None) -> bool:
        """`selected`: scene index of the shape to outline (None: no outline)."""
        """Draw if anything shown changed; True when a new image was drawn."""
        width, height = max(int(width), 1), max(int(height), 1)
        scale = self.choose_scale(width, height, interacting, adaptive)
        cam_key = (tuple(camera.position), tuple(camera.target), tuple(camera.up), camera.fov_y)
        key = (revision, cam_key, width, height, scale, selected)
        if key == self._key:
            return False
        w, h = max(1, round(width * scale)), max(1, round(height * scale))
        self._ensure(w, h)
        view_scene = Scene(shapes=scene.shapes, camera=camera, light=scene.light,
                      settings=scene.settings, name=scene.name)
        t0 = time.perf_counter()
        self.fbo.clear(0.0, 0.0, 0.0, 1.0)
        self.drawn_scene = self.renderer.draw(view_scene, self.fbo, w, h)
        visible = [i for i, s in enumerate(scene.shapes) if s.visible]
        if selected in visible:
            self._composite(visible.index(selected))
            self.shown = self.display
        else:
            self.shown = self.colour         # nothing to outline: show the render as it is
        self.ctx.finish()                   # honest timing, and the image is ready to show
        seconds = time.perf_counter() - t0
        self.error = self.renderer.error
        cost = seconds / (w * h)
        # the first frame of a new structure includes the shader compile: do not learn from it
        if self.pixel_cost is None or seconds < 2 * self.pixel_cost * w * h + 0.05:
            self.pixel_cost = cost if self.pixel_cost is None else 0.5 * (self.pixel_cost + cost)
        self.stats = FrameStats(seconds, scale, w, h)
        self.scale = scale
        self._key = key
        self.frames_drawn += 1
        return True

    def invalidate(self) -> None:
        self._key = None

    def pick(self, scene: Scene, u: float, v: float) -> Optional[int]:
        """Scene index of the shape under (u, v) in [0, 1] (v from the top), or None."""
        if self.fbo is None:
            return None
        w, h = self._tex_size
        x = min(max(int(u * w), 0), w - 1)
        y = min(max(int((1 - v) * h), 0), h - 1)
        raw = self.fbo.read(viewport=(x, y, 1, 1), components=4, attachment=1, dtype="f4")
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
        w, h = self._tex_size
        rgb = np.frombuffer(self.shown.read(), np.uint8).reshape(h, w, 4)[::-1, :, :3]
        return np.ascontiguousarray(rgb)

    def release(self) -> None:
        for obj in (self.fbo, self.colour, self.data, self._display_fbo, self.display):
            if obj is not None:
                obj.release()
        if self._outline is not None:
            for obj in reversed(self._outline):
                obj.release()
            self._outline = None
        self.fbo = self.colour = self.data = self._display_fbo = self.display = self.shown = None
        self._tex_size = (0, 0)
