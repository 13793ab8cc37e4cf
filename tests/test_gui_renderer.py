"""The moderngl renderer for Dear ImGui 1.92's texture protocol, on the session's EGL context."""
import numpy as np
import pytest


@pytest.fixture(scope="module")
def target(gl_ctx):
    """One framebuffer for the module, never released: releasing a bound framebuffer makes
    moderngl re-bind a deleted one on the next framebuffer creation (a GL error)."""
    colour = gl_ctx.texture((320, 200), 4)
    return gl_ctx.framebuffer([colour]), colour


@pytest.fixture
def imgui_frame(gl_ctx, target):
    from imgui_bundle import imgui
    from app.imgui_renderer import ImguiRenderer
    ctx = imgui.create_context()
    io = imgui.get_io()
    io.set_ini_filename("")
    io.display_size = (320, 200)
    io.delta_time = 1 / 60
    renderer = ImguiRenderer(gl_ctx)
    fbo, colour = target

    def draw(body):
        imgui.new_frame()
        imgui.set_next_window_pos((0, 0))
        imgui.set_next_window_size((320, 200))
        imgui.begin("test", None, imgui.WindowFlags_.no_title_bar)
        body(imgui)
        imgui.end()
        imgui.render()
        fbo.clear(0.0, 0.0, 0.0, 1.0)
        renderer.render(imgui.get_draw_data(), fbo)
        return np.frombuffer(colour.read(), np.uint8).reshape(200, 320, 4)[::-1, :, :3].astype(int)

    yield draw, renderer
    renderer.shutdown()
    imgui.destroy_context(ctx)


def _ink(img, box):
    x0, y0, x1, y1 = box
    region = img[y0:y1, x0:x1]
    background = np.median(region.reshape(-1, 3), axis=0)
    return int((np.abs(region - background).sum(-1) > 200).sum())


def test_text_is_drawn_with_the_font_atlas(imgui_frame):
    from imgui_bundle import imgui
    draw, renderer = imgui_frame
    img = None
    for _ in range(2):
        img = draw(lambda ui: ui.text("Hello SDFNet"))
    atlas = [t for t in imgui.get_platform_io().textures if t.status == imgui.ImTextureStatus.ok]
    assert atlas and all(t.tex_id in renderer.textures for t in atlas)   # created on request
    assert _ink(img, (4, 4, 120, 24)) > 40            # light glyph pixels on the dark window
    assert _ink(img, (150, 100, 320, 200)) == 0       # and none where nothing was written


def test_new_glyph_sizes_update_the_atlas(imgui_frame):
    from imgui_bundle import imgui
    draw, renderer = imgui_frame
    draw(lambda ui: ui.text("small"))

    def big(ui):
        ui.push_font(None, 48.0)                       # 1.92 bakes new sizes on demand
        ui.text("BIG")
        ui.pop_font()
    img = None
    for _ in range(3):
        img = draw(big)
    assert all(t.status in (imgui.ImTextureStatus.ok, imgui.ImTextureStatus.destroyed)
               for t in imgui.get_platform_io().textures)
    assert _ink(img, (4, 4, 120, 64)) > 400           # 48-pixel glyphs: many more pixels


def test_user_texture_is_drawn_by_its_id(imgui_frame, gl_ctx):
    from imgui_bundle import imgui
    draw, renderer = imgui_frame
    red = np.zeros((16, 16, 4), np.uint8)
    red[..., 0], red[..., 3] = 255, 255
    tex = gl_ctx.texture((16, 16), 4, red.tobytes())
    try:
        tex_id = renderer.register_texture(tex)
        img = draw(lambda ui: ui.image(imgui.ImTextureRef(tex_id), (64, 64)))
        x, y = 8 + 32, 8 + 32                          # window padding + half the image
        assert img[y, x].tolist() == [255, 0, 0]
    finally:
        renderer.remove_texture(tex)
        tex.release()


def test_a_released_viewport_leaves_a_live_framebuffer_bound(gl_ctx):
    """Releasing the viewport's targets while one is bound left the context on a deleted name,
    and the next framebuffer created restored it: GL_INVALID_OPERATION in whatever drew next."""
    from app.viewport import Viewport
    from sdfcore.render import Renderer
    from sdfcore.scene import Scene, Shape
    gl_ctx.error                                            # start from a clean error flag
    vp = Viewport(gl_ctx, Renderer(gl_ctx))
    scene = Scene(shapes=[Shape.of(2)])
    vp.update(scene, scene.camera, 1, 64, 48)
    vp.release()
    tex = gl_ctx.texture((8, 8), 4)
    fbo = gl_ctx.framebuffer([tex])
    assert gl_ctx.error == "GL_NO_ERROR"
    fbo.release()
    tex.release()
