"""Features owned by other modules, wired in as jobs: render to file, mesh export, dataset
generation (image to model has its own module, ``image_to_model``).

Each core function is imported inside its handler (torch loads only when a feature is used).
Whether a module is installed is decided from its source text, without importing it, so the
menus can show a missing feature disabled ("not installed") at no start-up cost.
"""
from __future__ import annotations

import copy
import dataclasses
import importlib.util
import math
import os
import shutil
import tempfile
import typing
from pathlib import Path

import numpy as np
from imgui_bundle import imgui

from sdfcore import primitives as prims

NOT_INSTALLED = "not installed"


def _has(module: str, name: str) -> bool:
    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError):
        return False
    if spec is None or not spec.origin or not os.path.exists(spec.origin):
        return False
    try:
        text = Path(spec.origin).read_text(errors="replace")
    except OSError:
        return False
    return f"def {name}" in text or f"class {name}" in text or f" {name}" in text


class Features:
    """Which integrations exist; checked lazily and cached (re-checked on demand)."""

    def __init__(self):
        self._cache: dict[str, bool] = {}

    def _get(self, key, module, name):
        if key not in self._cache:
            self._cache[key] = _has(module, name)
        return self._cache[key]

    def refresh(self):
        self._cache.clear()

    @property
    def mesh(self):
        return self._get("mesh", "sdfcore.mesh", "export_mesh")

    @property
    def predict(self):
        return self._get("predict", "sdfcore.learn.predict", "predict_image")

    @property
    def dataset(self):
        return (self._get("dataset", "sdfcore.dataset", "generate")
                and self._get("dataset_opts", "sdfcore.dataset", "DatasetOptions"))


class Dialog:
    """Options of one feature, kept between openings."""

    def __init__(self, **values):
        self.open = False
        self.__dict__.update(values)


def _dialogs(app):
    if not hasattr(app, "feature_dialogs"):
        app.feature_dialogs = {
            "render": Dialog(width=1920, height=1080, views=1, path="", default=""),
            "mesh": Dialog(path="", default="", resolution=0, voxel=0.0, triangles=0,
                           sharp=False, report=True),
        }
    for key, d in app.feature_dialogs.items():
        # beside the scene file, named after it, in full; kept once the user typed another
        stem = app.state.path.stem if app.state.path else "scene"
        default = str(app.output_folder() / (f"{stem}.obj" if key == "mesh" else f"{stem}_render.png"))
        if d.path in ("", d.default):
            d.path = default
        d.default = default
    return app.feature_dialogs


def _item(label, enabled, tooltip=""):
    clicked = imgui.menu_item(label, "", False, enabled)[0]
    if not enabled and imgui.is_item_hovered(imgui.HoveredFlags_.allow_when_disabled):
        imgui.set_tooltip(NOT_INSTALLED)
    elif tooltip and imgui.is_item_hovered():
        imgui.set_tooltip(tooltip)
    return clicked


def file_menu_items(state, app) -> None:
    if _item("Export mesh...", app.features.mesh, "marching cubes on the scene's distance field"):
        _dialogs(app)["mesh"].open = True
    from . import image_to_model, mark
    if _item("Load image (image to model)...", app.features.predict,
             "predict a scene from a picture; the picture shows beside the viewport"):
        image_to_model.open_options(app)
    mark(app, "file.load_image")


def open_render_dialog(state, app) -> None:
    _dialogs(app)["render"].open = True


# --- render to file (the editor's own job) ----------------------------------------------------
def render_views(scene, path: str, width: int, height: int, views: int, progress, cancel):
    """Render `views` images orbiting the target (1 = just this view) with the EGL renderer."""
    from sdfcore.jobs import check
    from sdfcore.render import default_renderer
    from sdfcore.io_utils import save_png
    from ..camera import orbit
    renderer = default_renderer()        # its EGL context lives on the job thread
    out = Path(path)
    names = [out] if views == 1 else [out.with_name(f"{out.stem}_{k:03d}{out.suffix}") for k in range(views)]
    written = []
    try:
        for k, name in enumerate(names):
            check(cancel)
            progress(k / views, f"view {k + 1}/{views}")
            shown = copy.copy(scene)
            shown.camera = orbit(scene.camera, 360.0 * k / views / 0.3, 0.0)
            result = renderer.render(shown, width, height)
            save_png(name, result.colour)
            written.append(name)
    except BaseException:
        for name in written:             # cancelled or failed: leave nothing partial
            name.unlink(missing_ok=True)
        raise
    progress(1.0, f"wrote {len(written)} image(s)")
    return [str(n) for n in written]


def start_render(state, app, d) -> None:
    scene = copy.deepcopy(state.document)    # not a live preview's shapes
    scene.camera = copy.deepcopy(state.view.camera)
    w, h, views, path = int(d.width), int(d.height), max(1, int(d.views)), str(app.output_path(d.path))

    def done(job):
        if job.status == "done":
            job.summary = f"wrote {', '.join(job.result[:3])}" + (" ..." if len(job.result) > 3 else "")
            state.status = f"rendered {job.result[0]}" + (" ..." if len(job.result) > 1 else "")
    app.select_tab = "Jobs"
    state.jobs.submit(f"render {w}x{h} x{views}",
                      lambda p, c: render_views(scene, path, w, h, views, p, c), done)


# --- mesh export -------------------------------------------------------------------------------
def start_export(state, app, d) -> None:
    scene = copy.deepcopy(state.document)    # not a live preview's shapes
    path = str(app.output_path(d.path))
    kw = dict(resolution=int(d.resolution) or None, voxel=float(d.voxel) or None,
              triangles=int(d.triangles) or None, sharp=bool(d.sharp),
              report_path=str(Path(path).with_suffix(".json")) if d.report else None)

    def work(progress, cancel):
        from sdfcore.mesh import export_mesh
        return export_mesh(scene, path, progress=progress, cancel=cancel, **kw)

    def done(job):
        if job.status == "done" and isinstance(job.result, dict):
            keys = [k for k in job.result if isinstance(job.result[k], (int, float, str, bool))][:8]
            job.summary = f"{path}: " + ", ".join(f"{k}={_short(job.result[k])}" for k in keys)
            state.status = f"exported {path}"
    app.select_tab = "Jobs"
    state.jobs.submit(f"export {Path(path).name}", work, done)


def _short(v):
    return f"{v:.4g}" if isinstance(v, float) else str(v)


# --- option windows -------------------------------------------------------------------------------
def draw_dialogs(state, app) -> None:
    dlg = _dialogs(app)
    d = dlg["render"]
    if d.open:
        imgui.set_next_window_size((380, 0), imgui.Cond_.first_use_ever)
        imgui.set_next_window_pos((300, 80), imgui.Cond_.first_use_ever)
        keep, d.open = imgui.begin("Render image", d.open)
        if keep:
            _, (d.width, d.height) = imgui.input_int2("size", [d.width, d.height])
            d.width, d.height = max(16, min(d.width, 8192)), max(16, min(d.height, 8192))
            _, d.views = imgui.slider_int("views (turntable)", d.views, 1, 72)
            _, d.path = imgui.input_text("file", d.path)
            if imgui.button("Render"):
                start_render(state, app, d)
                d.open = False
        imgui.end()
    d = dlg["mesh"]
    if d.open:
        imgui.set_next_window_size((400, 0), imgui.Cond_.first_use_ever)
        imgui.set_next_window_pos((320, 260), imgui.Cond_.first_use_ever)
        keep, d.open = imgui.begin("Export mesh", d.open)
        if keep:
            imgui.push_item_width(-150)
            _, d.path = imgui.input_text("file", d.path)
            from . import mark
            mark(app, "export.path")
            if imgui.is_item_hovered():
                imgui.set_tooltip(".obj .stl .ply .glb")
            _, d.resolution = imgui.input_int("resolution (0 auto)", d.resolution)
            _, d.voxel = imgui.input_float("voxel (0 auto)", d.voxel, 0.0, 0.0, "%.4f")
            _, d.triangles = imgui.input_int("triangles (0 keep)", d.triangles)
            imgui.pop_item_width()
            _, d.sharp = imgui.checkbox("sharp features", d.sharp)
            _, d.report = imgui.checkbox("write quality report (.json)", d.report)
            if imgui.button("Export"):
                start_export(state, app, d)
                d.open = False
        imgui.end()


# --- dataset tab ------------------------------------------------------------------------------------
class DatasetPanel:
    def __init__(self):
        from sdfcore.dataset import DatasetOptions
        self.options = DatasetOptions(size=100)
        self.out_dir = str(Path.cwd() / "datasets")
        self.preview_key = None
        self.preview_options = None          # the options previewed, with their seed fixed
        self.previews = []
        self.error = None


def _option_widget(name, value, hint):
    """A widget for one DatasetOptions field, chosen from its type; returns (changed, value)."""
    label = name.replace("_", " ")
    if name == "shapes":
        return _shapes_widget(value)
    if name == "operations":
        from sdfcore.scene import OP_NAMES, Op
        out, changed = list(value), False
        for op in (0, 1, 2):
            c, on = imgui.checkbox(f"{OP_NAMES[Op(op)]}##op", op in out)
            imgui.same_line() if op < 2 else None
            if c:
                changed = True
                out = sorted(set(out) | {op}) if on else [o for o in out if o != op]
        return changed, tuple(out) if out else value
    if isinstance(value, bool):
        return imgui.checkbox(label, value)
    if isinstance(value, int):
        return imgui.input_int(label, value)
    if isinstance(value, float):
        return imgui.input_float(label, value, 0.0, 0.0, "%.4g")
    if isinstance(value, str):
        from sdfcore.dataset import options as options_module
        choices = getattr(options_module, name.upper(), None) or getattr(options_module, name.upper() + "S", None)
        if choices and value in choices:
            choices = list(choices)
            c, k = imgui.combo(label, choices.index(value), choices)
            return c, choices[k]
        return imgui.input_text(label, value)
    if value is None and "int" in str(hint):
        c, on = imgui.checkbox(f"{label}: fixed", False)
        return c, (0 if on else None)
    if isinstance(value, tuple) and len(value) == 2 and all(isinstance(v, int) for v in value):
        c, v = imgui.input_int2(label, list(value))
        return c, tuple(v)
    if isinstance(value, tuple) and len(value) == 2:
        c, v = imgui.input_float2(label, list(value), "%.3g")
        return c, tuple(float(x) for x in v)
    if isinstance(value, tuple) and all(isinstance(v, int) for v in value) and len(value) <= 4:
        c, v = getattr(imgui, f"input_int{len(value)}")(label, list(value))
        return c, tuple(v)
    imgui.text(f"{label}: {value}")
    return False, value


def _shapes_widget(value):
    changed, out = False, set(value)
    if imgui.tree_node(f"shapes ({len(out)} of {len(prims.PRIMITIVES)})"):
        if imgui.small_button("dataset 17"):
            out, changed = set(prims.DATASET_SHAPES), True
        imgui.same_line()
        if imgui.small_button("all"):
            out, changed = {p.index for p in prims.PRIMITIVES}, True
        for p in sorted(prims.PRIMITIVES, key=lambda p: p.index):
            c, on = imgui.checkbox(f"{p.name} ({p.index})", p.index in out)
            if c:
                changed = True
                out = out | {p.index} if on else out - {p.index}
        imgui.tree_pop()
    return changed, tuple(sorted(out)) if out else value


def draw_dataset(state, app) -> None:
    if not app.features.dataset:
        imgui.text_disabled(f"Dataset generator: {NOT_INSTALLED}")
        return
    if not hasattr(app, "dataset_panel"):
        try:
            app.dataset_panel = DatasetPanel()
        except Exception as e:  # noqa: BLE001 - the module exists but does not import
            imgui.text_colored((1, 0.4, 0.4, 1), f"dataset module failed to load: {e}")
            return
    panel = app.dataset_panel
    opts = panel.options
    hints = typing.get_type_hints(type(opts))
    for f in dataclasses.fields(opts):
        value = getattr(opts, f.name)
        changed, new = _option_widget(f.name, value, hints.get(f.name))
        if changed:
            try:
                panel.options = opts = dataclasses.replace(opts, **{f.name: new})
                panel.error = None
            except (ValueError, TypeError) as e:
                panel.error = str(e)
    if panel.error:
        imgui.text_colored((1, 0.4, 0.4, 1), panel.error)
    _previews(state, app, panel)
    _, panel.out_dir = imgui.input_text("output folder", panel.out_dir)
    generate_clicked = imgui.button("Generate")
    from . import mark
    mark(app, "dataset.generate")
    if generate_clicked:
        options, out_dir = panel.preview_options or opts, panel.out_dir

        def work(progress, cancel):
            from sdfcore.dataset import generate
            return generate(options, out_dir, progress=progress, cancel=cancel)

        def done(job):
            if job.status == "done":
                job.summary = f"dataset written: {job.result}"
        state.jobs.submit(f"dataset {opts.size} images", work, done)


def _previews(state, app, panel, count: int = 8, side: int = 72) -> None:
    """The first images of the dataset as it would be generated, re-rendered on change."""
    key = repr(panel.options)
    if key != panel.preview_key:
        panel.preview_key = key
        for tex in panel.previews:
            app.ui.remove_texture(tex)
            tex.release()
        panel.previews = []
        try:
            # a random seed is drawn once here, so Generate makes the images previewed
            resolve = getattr(panel.options, "resolved", None)
            panel.preview_options = resolve() if resolve else panel.options
            from sdfcore.dataset import sample_scene
            from sdfcore.render import Renderer
            renderer = getattr(app, "preview_renderer", None) or Renderer(app.ctx)
            app.preview_renderer = renderer
            res = panel.options.resolution
            w, h = (min(res[0], 128), min(res[1], 128))
            for k in range(min(count, int(getattr(panel.options, "size", count)))):
                scene = sample_scene(panel.preview_options, k)
                colour = renderer.render(scene, w, h).colour
                rgba = np.dstack([colour, np.full(colour.shape[:2], 255, np.uint8)])
                panel.previews.append(app.ctx.texture((w, h), 4, np.ascontiguousarray(rgba).tobytes()))
        except Exception as e:  # noqa: BLE001 - bad options show as a message, not a crash
            panel.error = f"preview: {e}"
    seed = getattr(panel.preview_options, "seed", None)
    imgui.text(f"Preview (first images, seed {seed}):")
    for k, tex in enumerate(panel.previews):
        if k % 4:
            imgui.same_line()
        imgui.image(imgui.ImTextureRef(app.ui.register_texture(tex)), (side, side))
