"""Render many hypotheses of one image at once, in a window around the object, with the real GLSL.

Hypotheses are scored by the program the user's renders come from: ``dataset.batch_render``'s
slot programs (the same library functions as the viewport's generated shader), drawn as tiles of
one atlas and read back once. Each tile shows only the object's window of the camera's frame
(an off-axis view: the camera's forward vector is moved to the window's centre and its field
of view narrowed), so a 48x48 tile sees a small object at 48x48, not as a few pixels of a
full frame.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ... import codegen
from ...dataset.batch_render import BatchRenderer, SlotProgramKey, screen_rect
from ...scene import Scene
from .hypothesis import scene_of


@dataclass(frozen=True)
class Window:
    """A square part of the camera's view: centre (ox, oy) and half side h in tangent units
    (a tile ray at tile NDC (x, y) goes along f + (ox + x h) r + (oy + y h) u)."""
    ox: float
    oy: float
    h: float

    @classmethod
    def from_pixels(cls, x0: float, y0: float, side: float, width: int, height: int,
                    fov_y: float) -> "Window":
        """The window of image pixels [x0, x0 + side) x [y0, y0 + side) (row 0 at the top) of a
        width x height frame seen with vertical field of view fov_y."""
        tan = math.tan(math.radians(fov_y) / 2)
        px = 2 * tan / height                       # tangent units per pixel
        cx, cy = x0 + side / 2, y0 + side / 2
        return cls((cx - width / 2) * px, (height / 2 - cy) * px, side / 2 * px)

    def pixel_rays(self, res: int) -> np.ndarray:
        """Tangent coordinates (res, res, 2) of the tile's pixel centres, row 0 at the top."""
        c = (np.arange(res) + 0.5) / res * 2 - 1
        x = self.ox + c[None, :] * self.h
        y = self.oy - c[:, None] * self.h
        return np.stack(np.broadcast_arrays(x, y), -1)


class WindowRenderer(BatchRenderer):
    """A BatchRenderer whose tiles show `window` of each scene's camera frame."""

    def __init__(self, window: Window, renderer=None):
        super().__init__(renderer)
        self.window = window
        self._shared: dict = {}
        self._basis = None

    def tile_parts(self, scene: Scene, width: int, height: int):
        # hypotheses of one image share camera, light and settings objects: their uniforms are
        # computed once (camera.basis alone was a fifth of the search's time), and the same
        # dict makes them one draw
        from .packed import PackedScene
        key = (scene.camera, scene.light, scene.settings, width, self.window)
        shared = self._shared.get("values")
        if shared is None or any(a is not b for a, b in zip(key, self._shared["key"])):
            bare = PackedScene(scene.camera, scene.light, scene.settings, [])
            shared = self.renderer.uniform_values(bare, width, height)
            del shared["u_step_scale"], shared["u_bound"]      # per tile, below
            f, r, u = scene.camera.basis()
            w = self.window
            shared["u_cam_fwd"] = tuple(f + w.ox * r + w.oy * u)
            shared["u_tan_half_fov"] = w.h       # square tiles: the window's half side
            self._shared = {"key": key, "values": shared}
        if isinstance(scene, PackedScene):
            return shared, scene.step_scale, scene.bound
        return shared, codegen.step_scale(scene), codegen.scene_bound(scene)

    def _sky(self, pkey, scene, width: int, height: int) -> np.ndarray:
        # hypotheses are compared on their shapes' pixels only: no sky pass, no sky copy
        key = ("blank", width, height)
        sky = self._skies.get(key)
        if sky is None:
            sky = self._skies[key] = np.zeros((height, width, 3), np.uint8)
        return sky

    def tile_rect(self, scene: Scene, width: int, height: int):
        w = self.window
        if self._basis is None or self._basis[0] is not scene.camera:
            self._basis = (scene.camera, scene.camera.basis())
        return screen_rect(scene, width, height, window=(w.ox, w.oy, w.h * width / height, w.h),
                           basis=self._basis[1])


_RENDERERS: dict = {}


def window_renderer(window: Window) -> WindowRenderer:
    """One WindowRenderer per process (programs and framebuffers are shared per GL context)."""
    r = _RENDERERS.get("default")
    if r is None:
        r = _RENDERERS["default"] = WindowRenderer(window)
    r.window = window
    return r


def render_packed(batches, window: Window):
    """Render packed atlas passes (``packed.pack_batch``), yielding (colour, ids) per pass.
    `batches` is an iterator: the next pass is packed while llvmpipe renders this one (one
    atlas framebuffer, so a pass is collected before the next is submitted)."""
    r = window_renderer(window)
    it = iter(batches)
    b = next(it, None)
    while b is not None:
        r.submit(b)
        try:
            nxt = next(it, None)
        except BaseException:
            r.discard(b)
            raise
        yield r.collect(b)
        b = nxt


def render_hypotheses(scenes: list[Scene], window: Window, res: int,
                      key: SlotProgramKey) -> tuple[np.ndarray, np.ndarray]:
    """(colour (B, res, res, 3) uint8, ids (B, res, res) uint8: shape index + 1, 0 = miss)."""
    if not scenes:
        return (np.zeros((0, res, res, 3), np.uint8), np.zeros((0, res, res), np.uint8))
    return window_renderer(window).render(scenes, res, res, key, masks=True)


def warm_up(types, slots: int = 4) -> None:
    """Compile and JIT the programs a search draws (llvmpipe compiles a program at its first
    draw, tens of milliseconds each): one per type, one per set of type blocks; once per
    process, before a budget counts."""
    import itertools
    from ...dataset.sampling import ORIGINAL_LIGHT
    from ...scene import Camera, Light
    from .hypothesis import ShapeHyp, sized_dims
    from .search import EXACT_TYPES
    base = Scene(camera=Camera(), light=Light(direction=ORIGINAL_LIGHT))
    z = float(np.linalg.norm(np.asarray(base.camera.position) - np.asarray(base.camera.target)))
    key = SlotProgramKey(tuple(sorted(types)), (0, 1, 2), slots, blocks=4,
                         exact_up_to=EXACT_TYPES)
    n = max(1, min(key.blocks, len(key.types) // 4))
    blocks = [key.types[b::n] for b in range(n)]
    sets = [(t,) for t in key.types] + [tuple(b[:2]) for b in blocks if len(b) > 1] + [
        tuple(blocks[b][0] for b in combo) for k in range(2, min(n, slots) + 1)
        for combo in itertools.combinations(range(n), k)]

    def hyp(t):
        return ShapeHyp(t, 0.0, 0.0, z, np.array([1.0, 0, 0, 0]), sized_dims(t, 1.0))
    scenes = [scene_of([hyp(t) for t in ts], base, lambda k: (0.0, 1.0, 1.0)) for ts in sets]
    render_hypotheses(scenes, Window(0.0, 0.0, 0.5), 8, key)
