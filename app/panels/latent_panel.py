"""The Latent tab: a picture through the FactorVAE, its ten latents as sliders, decoded live.

Pick a picture (a file, or the viewport rendered at 128x128 with the view camera), encode it
(the encoder's mean), and the tab shows the input, the reconstruction and one slider per
latent, labelled with the factor that latent follows most (the score's majority vote, kept in
the model's metadata). Moving a slider decodes on the UI thread: a 64x64 decoder forward is
~1-3 ms here, so the image follows the slider within the frame (``last_ms`` says how long
decode + upload took). torch loads with the model on the first use of the tab, never before.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
from imgui_bundle import imgui

SLIDER_RANGE = 3.0
SIDE = 104                   # on-screen size of each 64x64 image: three fit the tab's width


@dataclass
class LatentPanel:
    weights: str = ""                    # "" : the shipped model
    model: object = None
    meta: dict = field(default_factory=dict)
    error: Optional[str] = None
    source: Optional[np.ndarray] = None  # the 64x64 input picture
    code: Optional[list] = None          # the encoder's mean
    z: Optional[list] = None             # the sliders
    decoded: Optional[np.ndarray] = None
    reconstruction: Optional[np.ndarray] = None
    textures: dict = field(default_factory=dict)
    last_ms: float = 0.0                 # decode + texture upload of the last slider move
    decodes: int = 0


def panel(app) -> LatentPanel:
    if getattr(app, "latent_panel", None) is None:
        app.latent_panel = LatentPanel()
    return app.latent_panel


def labels(p: LatentPanel) -> list:
    from sdfcore.vae.figures import latent_label
    lab = p.meta.get("labels")
    n = p.model.cfg.latent if p.model is not None else 0
    return [latent_label(lab, j) for j in range(n)]


def ensure_model(p: LatentPanel) -> bool:
    if p.model is not None:
        return True
    try:
        import torch
        torch.set_num_threads(1)         # the editor's frame, not a benchmark: leave a core
        from sdfcore.vae.runs import load_vae
        p.model, p.meta = load_vae(p.weights or None)
        p.error = None
    except (OSError, ValueError, ImportError) as e:
        p.error = f"Could not load the VAE: {e}"
    return p.model is not None


def encode(app, p: LatentPanel, image) -> bool:
    """Encode a picture (path or RGB array of any size): the sliders start at its code."""
    if not ensure_model(p):
        return False
    import torch

    from sdfcore.vae.data import load_image64
    try:
        p.source = load_image64(image)
    except (OSError, ValueError) as e:
        p.error = f"Could not read the picture: {e}"
        return False
    x = torch.from_numpy(p.source.copy()).permute(2, 0, 1)[None].float() / 255
    with torch.no_grad():
        mu = p.model.encode(x)[0][0]
    p.code = [float(v) for v in mu]
    p.z = list(p.code)
    p.reconstruction = _decode(p.model, p.z)
    _upload(app, p, "input", p.source)
    _upload(app, p, "recon", p.reconstruction)
    decode(app, p)
    return True


def _decode(model, z) -> np.ndarray:
    import torch
    with torch.no_grad():
        img = model.image(torch.tensor([z], dtype=torch.float32))[0]
    return (img.permute(1, 2, 0).numpy() * 255).round().clip(0, 255).astype(np.uint8)


def decode(app, p: LatentPanel) -> None:
    t0 = time.perf_counter()
    p.decoded = _decode(p.model, p.z)
    _upload(app, p, "decoded", p.decoded)
    p.last_ms = (time.perf_counter() - t0) * 1000
    p.decodes += 1


def _upload(app, p: LatentPanel, name: str, rgb: np.ndarray) -> None:
    rgba = np.ascontiguousarray(np.dstack([rgb, np.full(rgb.shape[:2], 255, np.uint8)]))
    tex = p.textures.get(name)
    if tex is None or tex.size != (rgb.shape[1], rgb.shape[0]):
        if tex is not None:
            app.ui.remove_texture(tex)
            tex.release()
        tex = app.ctx.texture((rgb.shape[1], rgb.shape[0]), 4, rgba.tobytes())
        p.textures[name] = tex
    else:
        tex.write(rgba.tobytes())


def viewport_picture(state, app) -> np.ndarray:
    """The scene as the viewport's camera sees it, rendered square for the encoder."""
    from sdfcore.scene import Scene
    s = state.scene
    view = Scene(shapes=s.shapes, camera=state.view.camera, light=s.light, settings=s.settings,
                 name=s.name)
    return app.renderer.render(view, 128, 128).colour


def draw(state, app) -> None:
    from . import mark
    p = panel(app)
    imgui.text_wrapped("FactorVAE: encode a picture, move a latent, see it decoded.")
    if imgui.button("Encode viewport"):
        encode(app, p, viewport_picture(state, app))
    mark(app, "latent.encode_viewport")
    imgui.same_line()
    if imgui.button("Encode image..."):
        app.dialogs.ask("open", "Encode image", "image", lambda path: encode(app, p, path))
    mark(app, "latent.encode_image")
    if p.error:
        imgui.text_colored((1, 0.4, 0.4, 1), p.error)
    if p.model is None or p.z is None:
        imgui.text_disabled("The shipped model, trained on the factors grid (docs/vae.md).")
        return
    for k, (name, caption) in enumerate((("input", "input"), ("recon", "reconstruction"),
                                         ("decoded", "decoded"))):
        if k:
            imgui.same_line()
        imgui.begin_group()
        imgui.image(imgui.ImTextureRef(app.ui.register_texture(p.textures[name])), (SIDE, SIDE))
        imgui.text_disabled(caption)
        imgui.end_group()
        mark(app, f"latent.{name}")
    names = labels(p)
    moved = False
    for j in range(len(p.z)):
        imgui.set_next_item_width(-110)
        changed, v = imgui.slider_float(f"z{j} {names[j]}##latent{j}", p.z[j],
                                        -SLIDER_RANGE, SLIDER_RANGE, "%.2f")
        mark(app, f"latent.slider.{j}")
        if changed:
            p.z[j] = float(v)
            moved = True
    if moved:
        decode(app, p)
    if imgui.button("Reset to the code"):
        p.z = list(p.code)
        decode(app, p)
    mark(app, "latent.reset")
    imgui.same_line()
    imgui.text_disabled(f"decode {p.last_ms:.1f} ms")
