"""Image to model in the editor: the options window, the job with its live preview, and the
input picture with the confidence banner beside the viewport.

The core (``sdfcore.learn.predict.predict_image``) runs on the job thread. Each time it has a
better scene it calls ``on_update(scene)`` there; the scene goes into a ``Latest`` slot and the
UI thread shows the newest one at the start of each frame as a preview (``EditorState.
show_preview``: outside the history, never saved). When the job ends the document gets the
final scene as one undoable step and the camera frames it. Stop (a budget "until I stop it",
or cutting a timed one short) keeps the best scene so far; Cancel discards it.
"""
from __future__ import annotations

import copy
import math
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np
from imgui_bundle import imgui

from ..jobs import DONE, Job, Latest

# (label, refine seconds, tooltip); math.inf runs until the job's stop event is set
BUDGETS = (
    ("none", 0.0, "the CNN's proposal only: fastest, roughest"),
    ("0.5 s", 0.5, "a short refinement against the picture"),
    ("2 s", 2.0, "the usual refinement against the picture"),
    ("until I stop it", math.inf, "refine while you watch the preview; Stop keeps the best fit so far"),
)
DEFAULT_BUDGET = 2
GOOD_BUDGET = 2.0        # the advice's "longer refinement" is at least this


@dataclass
class Options:
    """The options window's choices, kept for the next image (also a dropped one)."""
    budget: int = DEFAULT_BUDGET         # index into BUDGETS
    max_shapes: int = 0                  # 0: the model decides
    folder: str = ""
    open: bool = False

    @property
    def refine_seconds(self) -> float:
        return BUDGETS[self.budget][1]


@dataclass
class Run:
    """One image-to-model job and what the UI thread keeps of it."""
    path: str
    refine_seconds: float
    stop: threading.Event = field(default_factory=threading.Event)
    updates: Latest = field(default_factory=Latest)
    job: Optional[Job] = None
    previews: int = 0                    # preview scenes shown in the viewport so far


def options(app) -> Options:
    if not hasattr(app, "predict_options"):
        app.predict_options = Options(folder=str(Path.cwd()))
    return app.predict_options


def open_options(app) -> None:
    options(app).open = True


def _core_predict(app):
    """The core's predict_image, or the one a test put on ``app.predict_image``."""
    fn = getattr(app, "predict_image", None)
    if fn is None:
        from sdfcore.learn.predict import predict_image as fn   # torch loads here, on the job thread
    return fn


def start_predict(state, app, image_path) -> Job:
    """Predict a scene from the picture at `image_path` with the remembered options, as a job."""
    opts = options(app)
    if state.image_run is not None:
        state.image_run.job.cancel()     # one fit at a time: the newer picture replaces it
        state.image_run = None
    state.end_preview()
    run = Run(str(image_path), opts.refine_seconds)
    max_shapes = int(opts.max_shapes) or None

    def on_update(scene):
        # the core may keep changing its scene after this call: hand over a copy of it
        run.updates.offer(copy.deepcopy(scene))

    def work(progress, cancel):
        predict = _core_predict(app)
        return predict(run.path, refine_seconds=run.refine_seconds, max_shapes=max_shapes,
                       progress=progress, cancel=cancel, stop=run.stop, on_update=on_update)

    budget = next(label for label, s, _ in BUDGETS if s == run.refine_seconds)
    run.job = state.jobs.submit(f"image to model {Path(run.path).name} (refine {budget})", work,
                                lambda job: _finish(state, app, run, job),
                                stop=run.stop if run.refine_seconds > 0 else None)
    state.image_run = run
    state.image_overlay = _overlay(run.path, run=run)
    app.select_tab = "Jobs"
    return run.job


def poll(state, app) -> None:
    """Each frame on the UI thread: show the newest scene the running fit offered."""
    run = state.image_run
    if run is None or run.job is None or not run.job.active:
        return
    scene = run.updates.take()
    if scene is None or not scene.shapes:
        return
    first = state.preview_before is None
    state.show_preview(scene.shapes)
    run.previews += 1
    if first or not _in_view(state, app):
        app.nav.frame_all(state)         # the fit may sit anywhere: bring it into view


def _in_view(state, app) -> bool:
    """Whether the centre of the shapes shown projects inside the viewport."""
    from ..camera import project
    try:
        lo, hi = state.scene.world_bounds()
    except Exception:  # noqa: BLE001 - nothing visible: nothing to bring into view
        return True
    _x, _y, w, h = app.viewport_rect
    px = project(state.view.camera, (lo + hi) / 2, w, h)
    return px is not None and 0 <= px[0] <= w and 0 <= px[1] <= h


def _finish(state, app, run: Run, job: Job) -> None:
    if state.image_run is not run:
        return                           # a newer picture or another document replaced it
    state.image_run = None
    state.end_preview()
    if job.status != DONE:
        state.image_overlay = None       # cancelled (nothing changes) or failed (the job says why)
        return
    scene, info = job.result
    message = str(info.get("message", "") or "")
    if not scene.shapes:
        state.image_overlay = None
        state.error = f"Image to model found no shapes in {run.path}: {message}"
        job.summary = message
        return
    from sdfcore.learn.cli import tidy
    from ..commands import ReplaceShapes
    state.push(ReplaceShapes(tidy(scene).shapes, label="image to model"))
    app.nav.frame_all(state)
    conf = float(info.get("confidence", 0.0))
    low = bool(info.get("low_confidence", conf < 0.5))
    silhouette = info.get("silhouette")
    advice = editor_advice(info, run.refine_seconds) if low else ""
    state.image_overlay = _overlay(run.path, mask=silhouette if silhouette is not None else info.get("mask"),
                                   confidence=conf, low=low, message=message, advice=advice)
    stopped = " (stopped)" if run.stop.is_set() else ""
    job.message = "stopped: the best fit so far" if stopped else "done"
    job.summary = (f"{len(scene.shapes)} shapes{stopped}, {'LOW ' if low else ''}confidence {conf:.2f}"
                   + (f": {message}" if message else "") + (f"\n{advice}" if advice else ""))
    state.status = f"image to model: {len(scene.shapes)} shapes (Ctrl+Z brings the previous scene back)"


def editor_advice(info, refine_seconds: float) -> str:
    """What to do about a low-confidence fit, in the editor's terms: the core's advice (or its
    message) first, then the editor's own ways out."""
    core = str(info.get("advice") or "").strip() or str(info.get("message") or "").strip()
    tips = []
    if refine_seconds < GOOD_BUDGET:
        tips.append("Run again with a longer refinement: File > Load image, budget 2 s or "
                    "'until I stop it'.")
    elif math.isfinite(refine_seconds):
        tips.append("Run again with 'until I stop it' (File > Load image) and press Stop when "
                    "the preview matches the picture.")
    else:
        tips.append("Run again (File > Load image, 'until I stop it') and let it refine longer "
                    "before pressing Stop.")
    tips.append("Edit the shapes in the Inspector; Ctrl+Z brings the previous scene back.")
    if "background" not in core.lower():
        tips.append("Use a render or photo of the object on a plain, even background.")
    return "\n".join(([core] if core else []) + tips)


def _overlay(path, run=None, mask=None, confidence=0.0, low=False, message="", advice="") -> dict:
    try:
        from PIL import Image
        image = np.asarray(Image.open(path).convert("RGB"))
    except (OSError, ValueError):
        image = None                     # the core says what is wrong with it
    return {"image": image, "mask": mask, "confidence": confidence, "low": low, "message": message,
            "advice": advice, "path": str(path), "run": run, "texture": None}


# --- drawing --------------------------------------------------------------------------------------
def _texture(app, ov):
    """The overlay's GL texture, made once; the previous overlay's is released."""
    shown = getattr(app, "overlay_shown", None)
    if shown is not None and shown is not ov and shown.get("texture") is not None:
        app.ui.remove_texture(shown["texture"])
        shown["texture"].release()
        shown["texture"] = None
    app.overlay_shown = ov
    if ov is None or ov["image"] is None:
        return None
    if ov["texture"] is None:
        img = ov["image"].astype(np.float32)
        mask = ov.get("mask")
        if mask is not None:
            mask = np.asarray(mask, bool)
            if mask.shape != img.shape[:2]:
                from PIL import Image
                mask = np.asarray(Image.fromarray(mask.astype(np.uint8) * 255).resize(
                    (img.shape[1], img.shape[0]))) > 127
            # the prediction's silhouette: tint inside, bright edge
            img[mask] = img[mask] * 0.6 + np.array([255, 140, 0]) * 0.4
            edge = mask ^ np.roll(mask, 1, 0) | mask ^ np.roll(mask, 1, 1)
            img[edge] = (255, 200, 0)
        rgba = np.dstack([img.clip(0, 255).astype(np.uint8), np.full(img.shape[:2], 255, np.uint8)])
        ov["texture"] = app.ctx.texture((rgba.shape[1], rgba.shape[0]), 4, np.ascontiguousarray(rgba).tobytes())
    return ov["texture"]


def draw_overlay(state, app, x, y, w, h) -> None:
    """The input picture in the viewport's lower right; below it the run's progress with Stop
    and Cancel, or, once done, the confidence banner (its tooltip: what to try)."""
    from . import mark
    ov = state.image_overlay
    tex = _texture(app, ov)
    if ov is None:
        return
    side = min(220.0, h * 0.35, w * 0.3)
    iw = side * (tex.size[0] / tex.size[1]) if tex is not None else side
    run = ov.get("run")
    running = run is not None and run.job is not None and run.job.active
    style = imgui.get_style()
    rows = 2 if running else 1
    pad = 6.0
    cw = max(iw, 230.0) + 2 * pad      # room for the banner beside "hide"
    ch = (side + style.item_spacing.y if tex is not None else 0.0) \
        + rows * (imgui.get_frame_height() + style.item_spacing.y) + 2 * pad - style.item_spacing.y
    imgui.set_cursor_screen_pos((x + w - cw - 10, y + h - ch - 10))
    # a dark panel: the sky behind it is near white, the buttons' text is white
    imgui.push_style_color(imgui.Col_.child_bg, (0.08, 0.08, 0.1, 0.8))
    imgui.push_style_var(imgui.StyleVar_.window_padding, (pad, pad))
    imgui.begin_child("##image_overlay", (cw, ch), imgui.ChildFlags_.always_use_window_padding,
                      imgui.WindowFlags_.no_scrollbar | imgui.WindowFlags_.no_scroll_with_mouse)
    inner = cw - 2 * pad
    if tex is not None:
        imgui.set_cursor_pos_x(pad + (inner - iw) / 2)
        imgui.image(imgui.ImTextureRef(app.ui.register_texture(tex)), (iw, side))
    if running:
        job = run.job
        imgui.progress_bar(job.fraction, (inner, 0), (job.message[:28] or f"{job.fraction:.0%}")
                           + (f"  preview {run.previews}" if run.previews else ""))
        if job.stop is not None:
            if imgui.small_button("Stop"):
                job.stop.set()
            mark(app, "overlay.stop")
            if imgui.is_item_hovered():
                imgui.set_tooltip("finish now and keep the best fit so far")
            imgui.same_line()
        if imgui.small_button("Cancel"):
            job.cancel()
        mark(app, "overlay.cancel")
        if imgui.is_item_hovered():
            imgui.set_tooltip("stop and keep the scene as it was")
    else:
        if imgui.small_button("hide"):
            state.image_overlay = None
        imgui.same_line()
        if ov["low"]:
            imgui.text_colored((1.0, 0.7, 0.2, 1.0), f"LOW confidence {ov['confidence']:.2f} (?)")
        else:
            imgui.text(f"confidence {ov['confidence']:.2f}")
        mark(app, "overlay.banner")
        tip = "\n\n".join(t for t in (ov["message"], ov["advice"]) if t)
        if tip and imgui.is_item_hovered():
            imgui.set_tooltip(tip)
    imgui.end_child()
    imgui.pop_style_var()
    imgui.pop_style_color()


def draw_options(state, app) -> None:
    """File > Load image: the refinement budget, then the file dialog."""
    from . import mark
    opts = options(app)
    if not opts.open:
        return
    imgui.set_next_window_size((340, 0), imgui.Cond_.first_use_ever)
    imgui.set_next_window_pos((340, 120), imgui.Cond_.first_use_ever)
    keep, opts.open = imgui.begin("Load image (image to model)", opts.open)
    if keep:
        imgui.text("Refinement against the picture:")
        for k, (label, _seconds, tip) in enumerate(BUDGETS):
            if imgui.radio_button(label, opts.budget == k):
                opts.budget = k
            mark(app, f"predict.budget.{k}")
            if imgui.is_item_hovered():
                imgui.set_tooltip(tip)
        imgui.set_next_item_width(120)
        _, opts.max_shapes = imgui.input_int("max shapes (0: any)", opts.max_shapes)
        opts.max_shapes = max(0, opts.max_shapes)
        if imgui.button("Choose image..."):
            opts.open = False

            def chosen(path):
                opts.folder = str(Path(path).parent)
                start_predict(state, app, path)
            app.dialogs.ask("open", "Load image", "image", chosen, opts.folder)
        mark(app, "predict.choose")
        imgui.same_line()
        if imgui.button("Cancel"):
            opts.open = False
        imgui.text_disabled("A picture dropped on the window uses these too.")
    imgui.end()
