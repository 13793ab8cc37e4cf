"""Dear ImGui 1.92 draw data rendered with moderngl.

moderngl-window 3.1.1's imgui integration predates Dear ImGui 1.92, where the font atlas
became a dynamic texture the renderer must create, update and destroy on request
(``BackendFlags_.renderer_has_textures``); it fails on imgui-bundle >= 1.92. This is a port of
imgui-bundle's ``python_backends/opengl_base_backend.py`` protocol to moderngl: each frame walk
``platform_io.textures`` and honour want_create / want_updates / want_destroy, then draw each
command with its own texture (``cmd.tex_ref.get_tex_id()``) from ``cmd.idx_offset``.
User textures (the viewport image) are registered by their GL name.
"""
from __future__ import annotations

import ctypes

import moderngl
import numpy as np
from imgui_bundle import imgui

VERTEX = """
#version 330
uniform mat4 ProjMtx;
in vec2 Position;
in vec2 UV;
in vec4 Color;
out vec2 Frag_UV;
out vec4 Frag_Color;
void main() {
    Frag_UV = UV;
    Frag_Color = Color;
    gl_Position = ProjMtx * vec4(Position.xy, 0.0, 1.0);
}
"""

FRAGMENT = """
#version 330
uniform sampler2D Texture;
in vec2 Frag_UV;
in vec4 Frag_Color;
out vec4 Out_Color;
void main() {
    Out_Color = Frag_Color * texture(Texture, Frag_UV.st);
}
"""


class ImguiRenderer:
    def __init__(self, ctx: moderngl.Context):
        if not imgui.get_current_context():
            raise RuntimeError("create the ImGui context (imgui.create_context()) first")
        self.ctx = ctx
        self.io = imgui.get_io()
        self.prog = ctx.program(vertex_shader=VERTEX, fragment_shader=FRAGMENT)
        self.prog["Texture"].value = 0
        self._vbo = ctx.buffer(reserve=imgui.VERTEX_SIZE * 65536, dynamic=True)
        self._ibo = ctx.buffer(reserve=imgui.INDEX_SIZE * 65536, dynamic=True)
        self._vao = ctx.vertex_array(self.prog, [(self._vbo, "2f 2f 4f1", "Position", "UV", "Color")],
                                     index_buffer=self._ibo, index_element_size=imgui.INDEX_SIZE)
        self.textures: dict[int, moderngl.Texture] = {}
        self._owned: set[int] = set()        # atlas textures this renderer created
        self.io.backend_flags |= imgui.BackendFlags_.renderer_has_textures
        size = ctx.info["GL_MAX_TEXTURE_SIZE"]
        pio = imgui.get_platform_io()
        pio.renderer_texture_max_width = size
        pio.renderer_texture_max_height = size

    # --- textures ---------------------------------------------------------------------------
    def register_texture(self, texture: moderngl.Texture) -> int:
        self.textures[texture.glo] = texture
        return texture.glo

    def remove_texture(self, texture: moderngl.Texture) -> None:
        self.textures.pop(texture.glo, None)

    def update_textures(self) -> None:
        for tex in imgui.get_platform_io().textures:
            if tex.status != imgui.ImTextureStatus.ok:
                self._update_texture(tex)

    def _update_texture(self, tex) -> None:
        status = tex.status
        if status == imgui.ImTextureStatus.want_create:
            if tex.format != imgui.ImTextureFormat.rgba32:
                raise RuntimeError(f"ImGui asked for texture format {tex.format}; only RGBA32 is supported")
            pixels = np.ascontiguousarray(tex.get_pixels_array(), dtype=np.uint8)
            gl_tex = self.ctx.texture((tex.width, tex.height), 4, pixels.tobytes())
            # bilinear sampling: ImGui bakes anti-aliased lines into the atlas
            gl_tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            gl_tex.repeat_x = gl_tex.repeat_y = False
            self.textures[gl_tex.glo] = gl_tex
            self._owned.add(gl_tex.glo)
            tex.set_tex_id(gl_tex.glo)
            tex.status = imgui.ImTextureStatus.ok
        elif status == imgui.ImTextureStatus.want_updates:
            gl_tex = self.textures[tex.tex_id]
            full = np.asarray(tex.get_pixels_array(), dtype=np.uint8).reshape(tex.height, tex.width, 4)
            for r in tex.updates:
                block = np.ascontiguousarray(full[r.y:r.y + r.h, r.x:r.x + r.w])
                gl_tex.write(block.tobytes(), viewport=(r.x, r.y, r.w, r.h))
            tex.status = imgui.ImTextureStatus.ok
        elif status == imgui.ImTextureStatus.want_destroy:
            gl_tex = self.textures.pop(tex.tex_id, None)
            if gl_tex is not None:
                self._owned.discard(gl_tex.glo)
                gl_tex.release()
            tex.set_tex_id(0)
            tex.status = imgui.ImTextureStatus.destroyed

    # --- drawing ----------------------------------------------------------------------------
    def render(self, draw_data, fbo=None) -> None:
        self.update_textures()
        fbo = fbo or self.ctx.screen
        dw, dh = draw_data.display_size
        sx, sy = draw_data.framebuffer_scale
        fb_w, fb_h = int(dw * sx), int(dh * sy)
        if fb_w <= 0 or fb_h <= 0:
            return
        ox, oy = draw_data.display_pos
        l, r, t, b = ox, ox + dw, oy, oy + dh
        self.prog["ProjMtx"].write(np.array([
            2.0 / (r - l), 0, 0, 0,
            0, 2.0 / (t - b), 0, 0,
            0, 0, -1, 0,
            (r + l) / (l - r), (t + b) / (b - t), 0, 1], np.float32).tobytes())
        fbo.use()
        fbo.viewport = (0, 0, fb_w, fb_h)
        self.ctx.enable_only(moderngl.BLEND)
        self.ctx.blend_equation = moderngl.FUNC_ADD
        self.ctx.blend_func = (moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA,
                               moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA)
        for cmd_list in draw_data.cmd_lists:
            vtx_bytes = cmd_list.vtx_buffer.size() * imgui.VERTEX_SIZE
            idx_bytes = cmd_list.idx_buffer.size() * imgui.INDEX_SIZE
            if vtx_bytes > self._vbo.size:
                self._vbo.orphan(vtx_bytes * 2)
            if idx_bytes > self._ibo.size:
                self._ibo.orphan(idx_bytes * 2)
            self._vbo.write((ctypes.c_byte * vtx_bytes).from_address(cmd_list.vtx_buffer.data_address()))
            self._ibo.write((ctypes.c_byte * idx_bytes).from_address(cmd_list.idx_buffer.data_address()))
            for cmd in cmd_list.cmd_buffer:
                tex = self.textures.get(cmd.tex_ref.get_tex_id())
                if tex is None:
                    continue                  # a texture released this frame: skip, never crash
                x0, y0, x1, y1 = cmd.clip_rect
                x0, y0 = (x0 - ox) * sx, (y0 - oy) * sy
                x1, y1 = (x1 - ox) * sx, (y1 - oy) * sy
                if x1 <= x0 or y1 <= y0:
                    continue
                fbo.scissor = (int(x0), int(fb_h - y1), int(x1 - x0), int(y1 - y0))
                tex.use(0)
                self._vao.render(moderngl.TRIANGLES, vertices=cmd.elem_count, first=cmd.idx_offset)
        fbo.scissor = None
        self.ctx.disable(moderngl.BLEND)

    def shutdown(self) -> None:
        for glo in list(self._owned):
            self.textures.pop(glo).release()
        self._owned.clear()
        for tex in imgui.get_platform_io().textures:
            tex.set_tex_id(0)
            tex.status = imgui.ImTextureStatus.destroyed
        for obj in (self._vao, self._vbo, self._ibo, self.prog):
            obj.release()
        self.io.backend_flags &= ~imgui.BackendFlags_.renderer_has_textures
