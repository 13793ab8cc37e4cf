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

    def _ensure(self, w: int, h: int) -> None:
        if self._tex_size == (w, h):
            return
        import moderngl
        old = (self.fbo, self.colour, self.data)
        self.colour = self.ctx.texture((w, h), 4)
        self.colour.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self.data = self.ctx.texture((w, h), 4, dtype="f4")
        self.data.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.fbo = self.ctx.framebuffer([self.colour, self.data])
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

    def update(self, scene: Scene, camera, revision: int, width: int, height: int,
               interacting: bool = False, adaptive: bool = True) -> bool:
        """Draw if anything shown changed; True when a new image was drawn."""
        width, height = max(int(width), 1), max(int(height), 1)
        scale = self.choose_scale(width, height, interacting, adaptive)
        cam_key = (tuple(camera.position), tuple(camera.target), tuple(camera.up), camera.fov_y)
        key = (revision, cam_key, width, height, scale)
        if key == self._key:
            return False
        w, h = max(1, round(width * scale)), max(1, round(height * scale))
        self._ensure(w, h)
        shown = Scene(shapes=scene.shapes, camera=camera, light=scene.light,
                      settings=scene.settings, name=scene.name)
        t0 = time.perf_counter()
        self.fbo.clear(0.0, 0.0, 0.0, 1.0)
        self.drawn_scene = self.renderer.draw(shown, self.fbo, w, h)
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
        rgb = np.frombuffer(self.colour.read(), np.uint8).reshape(h, w, 4)[::-1, :, :3]
        return np.ascontiguousarray(rgb)

    def release(self) -> None:
        for obj in (self.fbo, self.colour, self.data):
            if obj is not None:
                obj.release()
        self.fbo = self.colour = self.data = None
        self._tex_size = (0, 0)
