"""File > Load image (image to model) in the editor: the refinement budget, the live preview,
Stop against Cancel, one undo step, camera framing, and the input picture and confidence
banner going away with the document they belong to.

The state-level tests need no window. The GUI scenarios drive the real editor window under
Xvfb (helpers from test_gui_editor); one puts a fake core predict_image on the app
(deterministic: it offers preview scenes when the test says so and honours stop and cancel),
the other runs sdfcore's real predict_image on a small render of examples/bottle.csv.
"""
import copy
import math
import threading
import time
from pathlib import Path

import numpy as np

from test_gui_editor import ROOT, centre, click, display, frames, key, run_scenario, save  # noqa: F401

THIS = Path(__file__).resolve()
SCREENSHOT = Path("/tmp/sdfnet_predict_live_preview.png")


# --- no window ----------------------------------------------------------------------------------
def _state(tmp_path):
    from app.state import EditorState
    from sdfcore.scene import Scene, Shape
    scene = Scene(shapes=[Shape.of(2, slots={"a": 1.0}), Shape.of(0, position=(2.0, 0.0, 0.0))],
                  name="t.png")
    return EditorState(scene, state_dir=tmp_path / "state")


def _preview_shapes():
    from sdfcore.scene import Shape
    return [Shape.of(2, slots={"a": 0.5}, position=(3.0, 1.0, 0.0))]


def test_preview_stays_out_of_history_save_and_autosave(tmp_path):
    from sdfcore import csvio
    st = _state(tmp_path)
    st.edit_shape(0, position=(0.0, 1.0, 0.0))          # unsaved work under the preview
    doc = [s.copy() for s in st.scene.shapes]
    steps = len(st.history.undo_stack)
    st.show_preview(_preview_shapes())
    st.show_preview(_preview_shapes() * 2)               # a second, better fit
    assert len(st.scene.shapes) == 2 and st.scene.shapes[0].position == (3.0, 1.0, 0.0)
    assert len(st.history.undo_stack) == steps and st.document.shapes == doc
    st.select(0)                                          # a preview shape is not editable
    assert st.selection is None and "preview" in st.status
    st.autosave()
    assert csvio.read_scene(tmp_path / "state" / "recovery.csv").shapes == doc
    st.save(tmp_path / "saved.csv")
    assert csvio.read_scene(tmp_path / "saved.csv").shapes == doc
    assert st.scene.shapes[0].position == (3.0, 1.0, 0.0)   # saving kept the preview showing
    st.end_preview()
    assert st.scene.shapes == doc and st.preview_before is None


def test_an_edit_or_undo_during_a_preview_applies_to_the_document(tmp_path):
    st = _state(tmp_path)
    doc = [s.copy() for s in st.scene.shapes]
    st.show_preview(_preview_shapes())
    st.edit_shape(1, position=(5.0, 0.0, 0.0))
    assert st.preview_before is None and len(st.scene.shapes) == 2
    assert st.scene.shapes[1].position == (5.0, 0.0, 0.0) and st.scene.shapes[0] == doc[0]
    st.show_preview(_preview_shapes())
    st.undo()
    assert st.scene.shapes == doc


def test_replacing_the_document_drops_overlay_preview_and_running_fit(tmp_path):
    from app.jobs import Job
    from app.panels.image_to_model import Run
    for replace in ("new", "open", "restore"):
        st = _state(tmp_path / replace)
        if replace == "restore":
            st.edit_shape(0, position=(1.0, 1.0, 1.0))
            st.autosave()                                 # the recovery file to restore
        st.show_preview(_preview_shapes())
        job = Job("image to model", lambda p, c: None)
        st.image_run = Run("x.png", math.inf, job=job)
        st.image_overlay = {"image": None, "low": True}
        if replace == "new":
            st.new()
        elif replace == "open":
            assert st.open(ROOT / "examples" / "csg_union.csv")
        else:
            st.restore_recovery()
            assert st.scene.shapes[0].position == (1.0, 1.0, 1.0)
        assert st.image_overlay is None and st.preview_before is None, replace
        assert st.image_run is None and job.cancel_token.is_set(), replace


def test_latest_slot_gives_only_the_newest_value_once():
    from app.jobs import Latest
    slot = Latest()
    assert slot.take() is None
    worker = threading.Thread(target=lambda: [slot.offer(k) for k in range(100)])
    worker.start()
    worker.join()
    assert slot.take() == 99 and slot.take() is None and slot.offered == 100


def test_low_confidence_advice_is_the_cores_then_the_editors():
    from app.panels.image_to_model import editor_advice
    short = editor_advice({"advice": "Two shapes overlap in the picture.", "message": "m"}, 0.5)
    lines = short.splitlines()
    assert lines[0] == "Two shapes overlap in the picture."
    assert any("File > Load image" in t and "2 s" in t for t in lines[1:])
    assert any("Inspector" in t for t in lines) and any("background" in t for t in lines)
    assert editor_advice({"advice": "", "message": "no object"}, 2.0).startswith("no object")
    long = editor_advice({"advice": "Use a plain background."}, 2.0)
    assert "until I stop it" in long and long.count("background") == 1
    endless = editor_advice({}, math.inf)
    assert "longer refinement" not in endless and "refine longer before pressing Stop" in endless


# --- the fake core, run inside the editor process -----------------------------------------------
class FakeCore:
    """predict_image's contract, deterministic: offers scenes[0] at once; with an endless budget
    it waits for `step`, offers scenes[1] and refines until `stop` (or cancel) is set."""

    def __init__(self, scenes):
        self.scenes, self.calls, self.step = scenes, [], threading.Event()

    def __call__(self, path, *, refine_seconds=2.0, progress=None, cancel=None, stop=None,
                 on_update=None, max_shapes=None, **kw):
        from sdfcore.jobs import check
        self.calls.append({"path": str(path), "refine_seconds": refine_seconds,
                           "stop": stop is not None, "on_update": on_update is not None})
        progress(0.1, "proposal")
        best = copy.deepcopy(self.scenes[0])
        on_update(best)
        if math.isinf(refine_seconds):
            while not self.step.wait(0.01):
                check(cancel)
            best = copy.deepcopy(self.scenes[1])
            on_update(best)
        end = time.monotonic() + (refine_seconds if math.isfinite(refine_seconds) else 60.0)
        while time.monotonic() < end and not (stop is not None and stop.is_set()):
            check(cancel)
            progress(0.5, "refining")
            time.sleep(0.01)
        assert math.isfinite(refine_seconds) or stop.is_set(), "an endless fit ran 60 s unstopped"
        check(cancel)
        from PIL import Image
        w, h = Image.open(path).size
        mask = np.zeros((h, w), bool)
        mask[h // 4:3 * h // 4, w // 4:3 * w // 4] = True
        return best, {"confidence": 0.31, "low_confidence": True, "mask": mask, "silhouette": mask,
                      "message": "the fit covers 70% of the object",
                      "advice": "Two shapes may overlap in the picture.", "timings": {"total": 0.1}}


def _fake_scenes():
    from sdfcore.scene import Scene, Shape
    red = (0.9, 0.1, 0.1)
    one = Scene(shapes=[Shape.of(2, slots={"a": 0.7}, position=(3.0, 1.5, 2.0), rgb=red)])
    two = Scene(shapes=[Shape.of(2, slots={"a": 0.9}, position=(-2.0, 2.0, 1.0), rgb=red),
                        Shape.of(0, position=(-2.0, 0.5, 1.0), rgb=(0.1, 0.3, 0.9))])
    return one, two


def _wait(app, until, seconds=30):
    end = time.monotonic() + seconds
    while not until() and time.monotonic() < end:
        yield
    yield from frames(2)


def _centre_pixel(app):
    x, y, w, h = app.viewport_rect
    img = app.read_window()
    patch = img[int(y + h / 2) - 3:int(y + h / 2) + 3, int(x + w / 2) - 3:int(x + w / 2) + 3]
    return [int(v) for v in patch.reshape(-1, 3).mean(0)]


def _round(shapes):
    return [[s.index, *[round(v, 3) for v in s.position]] for s in shapes]


def scenario_fake_core(app, out):
    from imgui_bundle import imgui
    from app.panels import image_to_model
    io, st, r = imgui.get_io(), app.state, {}
    scenes = _fake_scenes()
    fake = app.predict_image = FakeCore(scenes)
    app.features._cache["predict"] = True           # the fake is the core: the menu item is on
    image = str(Path(out) / "input.png")
    st.view.show_overlay = False
    yield from frames(4)
    from sdfcore.io_utils import save_png
    save_png(image, app.viewport.read_colour())
    before = _round(st.scene.shapes)
    steps = len(st.history.undo_stack)
    r["default_budget"] = image_to_model.options(app).refine_seconds
    # File > Load image: the options window, "until I stop it", then the (injected) file dialog
    yield from click(io, centre(app, "menu.file"))
    yield from click(io, centre(app, "file.load_image"))
    r["options_open"] = image_to_model.options(app).open
    yield from click(io, centre(app, "predict.budget.3"))
    app.dialogs.inject(image)
    yield from click(io, centre(app, "predict.choose"))
    job = st.jobs.jobs[-1]
    yield from _wait(app, lambda: st.preview_before is not None)
    yield from frames(6)
    r["first_preview"] = [job.active, _round(st.scene.shapes), len(st.history.undo_stack) - steps,
                          _round(st.document.shapes) == before, st.dirty]
    r["first_preview_pixel"] = _centre_pixel(app)
    fake.step.set()
    yield from _wait(app, lambda: len(st.scene.shapes) == 2)
    yield from frames(6)
    r["second_preview"] = [job.active, _round(st.scene.shapes), len(st.history.undo_stack) - steps]
    app.screenshot(str(SCREENSHOT))
    yield from frames(2)
    # Stop (the jobs panel): the job ends with the best scene so far
    yield from click(io, centre(app, "jobs.stop.0"))
    yield from _wait(app, lambda: not job.active)
    r["calls"] = fake.calls
    r["job"] = [job.status, job.error, getattr(job, "summary", "")]
    r["applied"] = _round(st.scene.shapes)
    r["undo_steps"] = len(st.history.undo_stack) - steps
    lo, hi = st.scene.world_bounds()
    r["bounds_centre"] = list((lo + hi) / 2)
    r["camera_target"] = list(st.view.camera.target)
    ov = st.image_overlay
    r["overlay"] = [ov is not None and ov["low"], ov and ov["advice"], ov and ov["texture"] is not None]
    yield from frames(3)
    r["final_pixel"] = _centre_pixel(app)
    st.undo()
    r["after_undo"] = _round(st.scene.shapes) == before
    st.redo()
    # File > New (Ctrl+N, then Don't save) takes the picture and the banner away
    yield from key(io, imgui.Key.n, ctrl=True)
    yield from click(io, centre(app, "modal.dont_save"))
    yield from frames(2)
    r["after_new"] = [st.image_overlay is None, getattr(app, "overlay_shown", "?") is None,
                      len(st.scene.shapes)]
    # budget 0.5 s through the options window; the choice is remembered for a dropped picture
    yield from click(io, centre(app, "menu.file"))
    yield from click(io, centre(app, "file.load_image"))
    yield from click(io, centre(app, "predict.budget.1"))
    app.dialogs.inject(image)
    yield from click(io, centre(app, "predict.choose"))
    yield from _wait(app, lambda: not st.jobs.jobs[-1].active)
    r["half_second"] = [fake.calls[-1]["refine_seconds"], st.jobs.jobs[-1].status,
                        st.image_overlay is not None, _round(st.scene.shapes) == _round(scenes[0].shapes)]
    # File > Open of a CSV takes them away
    app.dialogs.inject(str(ROOT / "examples" / "csg_union.csv"))
    yield from key(io, imgui.Key.o, ctrl=True)
    yield from click(io, centre(app, "modal.dont_save"))
    yield from frames(2)
    r["after_open"] = [st.image_overlay is None, st.path.name if st.path else None]
    # a dropped picture uses the remembered budget; Cancel discards the fit
    app.drop_files([image])
    yield from _wait(app, lambda: not st.jobs.jobs[-1].active)
    r["dropped"] = [fake.calls[-1]["refine_seconds"], st.image_overlay is not None]
    image_to_model.options(app).budget = 3
    fake.step.clear()
    steps = len(st.history.undo_stack)
    shapes = _round(st.scene.shapes)
    image_to_model.start_predict(st, app, image)
    yield from _wait(app, lambda: st.preview_before is not None)
    yield from click(io, centre(app, "overlay.cancel"))
    yield from _wait(app, lambda: not st.jobs.jobs[-1].active)
    r["cancelled"] = [st.jobs.jobs[-1].status, _round(st.scene.shapes) == shapes,
                      len(st.history.undo_stack) - steps, st.image_overlay is None]
    # dropping a CSV takes the picture away as well
    st.image_overlay = image_to_model._overlay(image)
    app.drop_files([str(ROOT / "examples" / "bottle.csv")])
    yield from frames(3)
    if st.confirm_quit:
        yield from click(io, centre(app, "modal.dont_save"))
    r["after_drop_csv"] = [st.image_overlay is None, st.path.name if st.path else None]
    save(out, r)


def test_load_image_budget_live_preview_stop_undo_frame_and_clear(display, tmp_path):
    from app.panels.image_to_model import BUDGETS
    SCREENSHOT.unlink(missing_ok=True)
    r, out = run_scenario("scenario_fake_core", display, tmp_path,
                          scene=ROOT / "examples" / "bottle.csv", timeout=240, module=THIS)
    one, two = (_round(s.shapes) for s in _fake_scenes())
    assert r["default_budget"] == 2.0 and r["options_open"]
    # the choice reached the core: "until I stop it" is math.inf with a stop event
    assert r["calls"][0]["refine_seconds"] == math.inf == BUDGETS[3][1]
    assert r["calls"][0]["stop"] and r["calls"][0]["on_update"]
    # live preview: each offered scene shows while the job runs, outside the history and file
    assert r["first_preview"] == [True, one, 0, True, False], r["first_preview"]
    red = r["first_preview_pixel"]
    assert red[0] > 120 and red[0] > 2 * red[1] and red[0] > 2 * red[2], red   # the red sphere, framed
    assert r["second_preview"] == [True, two, 0], r["second_preview"]
    # Stop keeps the last scene offered, as one undo step, and the camera frames it
    assert r["job"][0] == "done" and "(stopped)" in r["job"][2], r["job"]
    assert "Two shapes may overlap" in r["job"][2] and "File > Load image" in r["job"][2]
    assert r["applied"] == two and r["undo_steps"] == 1 and r["after_undo"]
    assert np.allclose(r["camera_target"], r["bounds_centre"], atol=1e-6), r
    assert not np.allclose(r["bounds_centre"], [0, 0, 0], atol=0.5)        # it did move
    assert r["overlay"][0] and "Inspector" in r["overlay"][1] and r["overlay"][2]
    assert r["after_new"] == [True, True, 2]
    assert r["half_second"] == [0.5, "done", True, True], r["half_second"]
    assert r["after_open"] == [True, "csg_union.csv"]
    assert r["dropped"] == [0.5, True]
    assert r["cancelled"] == ["cancelled", True, 0, True], r["cancelled"]
    assert r["after_drop_csv"] == [True, "bottle.csv"]
    assert SCREENSHOT.exists()


# --- the real core ---------------------------------------------------------------------------------
def scenario_real_core(app, out):
    from imgui_bundle import imgui
    from app.panels import image_to_model
    io, st, r = imgui.get_io(), app.state, {}
    yield from frames(3)
    steps, shapes_before = len(st.history.undo_stack), _round(st.scene.shapes)
    yield from click(io, centre(app, "menu.file"))
    yield from click(io, centre(app, "file.load_image"))
    yield from click(io, centre(app, "predict.budget.0"))
    app.dialogs.inject(str(Path(out).parent / "bottle_128.png"))
    yield from click(io, centre(app, "predict.choose"))
    job = st.jobs.jobs[-1]
    yield from _wait(app, lambda: not job.active, seconds=180)
    r["job"] = [job.status, job.error, getattr(job, "summary", ""), job.stop is None]
    r["shapes"] = len(st.scene.shapes)
    r["error_shown"] = st.error
    r["overlay"] = st.image_overlay is not None and st.image_overlay["texture"] is not None
    r["undo_steps"] = len(st.history.undo_stack) - steps
    lo, hi = st.scene.world_bounds()
    r["framed"] = bool(np.allclose(st.view.camera.target, (lo + hi) / 2, atol=1e-6))
    st.undo()
    r["after_undo"] = _round(st.scene.shapes) == shapes_before
    save(out, r)


def test_real_core_on_a_render_of_the_bottle(display, tmp_path, renderer):
    from sdfcore import csvio
    from sdfcore.io_utils import save_png
    scene = csvio.read_scene(ROOT / "examples" / "bottle.csv")
    save_png(tmp_path / "bottle_128.png", renderer.render(scene, 128, 128).colour)
    r, _ = run_scenario("scenario_real_core", display, tmp_path,
                        scene=ROOT / "examples" / "csg_union.csv", timeout=240, module=THIS)
    assert r["job"][0] == "done", r["job"]
    assert r["job"][3]                      # budget none: nothing to stop
    # the weights are shipped (sdfcore/learn/weights): "not found" is a failure, not a pass
    assert not r["error_shown"] and "not found" not in r["job"][2], r
    assert r["shapes"] >= 1 and r["overlay"] and r["framed"], r
    assert r["undo_steps"] == 1 and r["after_undo"], r
