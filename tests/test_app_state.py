"""Editor state and commands without a window: undo/redo, drags, reorder, clipboard, files."""
import time

import pytest

from app.state import EditorState, carry_dims
from sdfcore import csvio
from sdfcore import primitives as prims
from sdfcore.scene import Op, Scene, Shape


@pytest.fixture
def state(tmp_path):
    scene = Scene(shapes=[Shape.of(2, slots={"a": 1.0}), Shape.of(0, position=(2.0, 0.0, 0.0))],
                  name="t.png")
    return EditorState(scene, state_dir=tmp_path / "state")


def snapshot(state):
    return [s.copy() for s in state.scene.shapes]


def test_undo_redo_sequence_restores_every_step(state):
    steps = [snapshot(state)]
    state.add_primitive(2)
    steps.append(snapshot(state))
    state.edit_shape(2, position=(1.0, 2.0, 3.0))
    steps.append(snapshot(state))
    state.select(0)
    state.delete_selected()
    steps.append(snapshot(state))
    state.edit_shape(0, op=Op.SUBTRACT, blend=0.4)
    steps.append(snapshot(state))
    assert len(state.scene.shapes) == 2 and state.scene.shapes[0].op == Op.SUBTRACT
    for expected in reversed(steps[:-1]):
        state.undo()
        assert snapshot(state) == expected
    state.undo()                       # nothing left: a no-op
    assert snapshot(state) == steps[0]
    for expected in steps[1:]:
        state.redo()
        assert snapshot(state) == expected
    assert not state.history.redo_stack


def test_new_edit_after_undo_drops_redo(state):
    state.edit_shape(0, position=(1.0, 0.0, 0.0))
    state.undo()
    state.edit_shape(0, position=(0.0, 5.0, 0.0))
    state.redo()
    assert state.scene.shapes[0].position == (0.0, 5.0, 0.0)
    assert len(state.history.undo_stack) == 1


def test_slider_drag_is_one_undo_step(state):
    for v in (1.1, 1.3, 1.7, 2.25):
        state.set_dim(0, 0, v, continuous=True)
    state.end_drag()
    state.set_dim(0, 0, 3.0, continuous=True)   # a second drag: its own step
    state.end_drag()
    assert len(state.history.undo_stack) == 2
    state.undo()
    assert state.scene.shapes[0].dims[0] == pytest.approx(2.25)
    state.undo()
    assert state.scene.shapes[0].dims[0] == pytest.approx(1.0)


def test_different_fields_in_one_drag_do_not_merge(state):
    state.set_dim(0, 0, 1.5, continuous=True)
    state.edit_shape(0, continuous=True, position=(0.0, 1.0, 0.0))
    state.end_drag()
    assert len(state.history.undo_stack) == 2


def test_reorder_changes_order_and_undoes(state):
    first, second = state.scene.shapes
    state.select(0)
    state.move_selected(+1)
    assert state.scene.shapes == [second, first] and state.selection == 1
    state.move_selected(+1)             # already last: nothing happens
    assert len(state.history.undo_stack) == 1
    state.undo()
    assert state.scene.shapes == [first, second] and state.selection == 0


def test_copy_paste_and_duplicate(state):
    state.select(1)
    state.copy_selected()
    state.select(0)
    state.paste()
    assert len(state.scene.shapes) == 3
    assert state.scene.shapes[1] == state.scene.shapes[2] and state.selection == 1
    state.edit_shape(1, position=(9.0, 0.0, 0.0))
    assert state.clipboard[0].position == (2.0, 0.0, 0.0)     # the clipboard holds a copy
    state.duplicate_selected()
    assert state.scene.shapes[2].position == pytest.approx((9.5, 0.0, 0.0))
    state.undo()
    state.undo()
    state.undo()
    assert len(state.scene.shapes) == 2


def test_change_primitive_keeps_matching_dimensions(state):
    state.set_dim(1, 0, 2.5)                 # cylinder radius
    state.change_primitive(1, 2)             # sphere: 'radius' carries over
    s = state.scene.shapes[1]
    assert s.index == 2 and s.dims[0] == pytest.approx(2.5)
    assert all(v == 0.0 for v in s.dims[1:])
    dims = carry_dims(2, s.dims, 13)          # box has no 'radius': its default
    assert dims[0] == pytest.approx(prims.get(13).slots[0].default)
    state.undo()
    assert state.scene.shapes[1].index == 0 and state.scene.shapes[1].dims[1] == pytest.approx(1.5)


def test_hide_is_an_undoable_edit(state):
    state.toggle_visible(0)
    assert not state.scene.shapes[0].visible and len(state.scene.visible_shapes()) == 1
    state.undo()
    assert state.scene.shapes[0].visible


def test_settings_edit_and_drag_merge(state):
    for steps in (100, 120, 140):
        state.edit_settings("settings", continuous=True, max_steps=steps)
    state.end_drag()
    state.edit_settings("light", direction=(0.0, -1.0, 0.0))
    assert state.scene.settings.max_steps == 140 and len(state.history.undo_stack) == 2
    state.undo()
    state.undo()
    assert state.scene.settings.max_steps == 225
    assert state.scene.light.direction == (0.5, -0.707, 0.5)


def test_save_load_equality_and_dirty_flag(state, tmp_path):
    state.edit_shape(0, position=(0.25, -1.5, 3.0), rotation=(10.0, 20.0, 30.0), blend=0.3,
                     hsv=(0.1, 0.5, 0.75))
    state.set_dim(1, 1, 2.75)
    assert state.dirty
    path = tmp_path / "scene.csv"
    assert state.save(path)
    assert not state.dirty and state.path == path
    other = EditorState(state_dir=tmp_path / "state")
    assert other.open(path)
    assert other.scene.shapes == state.scene.shapes
    assert csvio.format_scenes({"t.png": other.scene}) == path.read_text()
    assert state.recent()[0] == path.resolve()
    state.edit_shape(0, blend=0.0)
    assert state.dirty
    state.undo()
    assert not state.dirty               # back at the saved position


def test_open_bad_file_reports_and_keeps_scene(state, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("filename,shape\nx.png,999\n")
    before = snapshot(state)
    assert not state.open(bad)
    assert state.error and "bad.csv" in state.error
    assert snapshot(state) == before


def test_save_refuses_non_csv_and_keeps_dirty(state, tmp_path):
    state.edit_shape(0, position=(1.0, 1.0, 1.0))
    assert not state.save(tmp_path / "scene.txt")
    assert state.dirty and not (tmp_path / "scene.txt").exists()


def test_autosave_recovery_roundtrip(state, tmp_path):
    state.edit_shape(0, position=(4.0, 0.0, 0.0))
    assert state.autosave_due(now=time.monotonic() + 100)
    state.autosave()
    assert not state.autosave_due(now=time.monotonic() + 100)
    # a new editor after a crash finds the recovery file and restores it
    fresh = EditorState(state_dir=tmp_path / "state")
    fresh.check_recovery()
    assert fresh.recovery_offer is not None
    fresh.restore_recovery()
    assert fresh.scene.shapes[0].position == (4.0, 0.0, 0.0) and fresh.dirty
    # saving clears the recovery file
    fresh.save(tmp_path / "saved.csv")
    again = EditorState(state_dir=tmp_path / "state")
    again.check_recovery()
    assert again.recovery_offer is None


def test_quit_guard(state):
    assert state.request_quit() and state.quit_requested
    state.quit_requested = False
    state.edit_shape(0, position=(1.0, 0.0, 0.0))
    assert not state.request_quit() and state.confirm_quit and not state.quit_requested
    state.quit_without_saving()
    assert state.quit_requested


def test_job_runner_progress_cancel_and_callback(state):
    from sdfcore.jobs import check
    seen = []

    def work(progress, cancel):
        for i in range(5):
            check(cancel)
            progress((i + 1) / 5, f"step {i}")
        return 42

    job = state.jobs.submit("count", work, on_done=lambda j: seen.append(j.result))
    state.jobs.wait(10)
    assert job.status == "done" and job.fraction == 1.0 and job.result == 42
    assert seen == []                     # callbacks run on the UI thread, in poll()
    state.jobs.poll()
    assert seen == [42]

    def slow(progress, cancel):
        for _ in range(1000):
            check(cancel)
            time.sleep(0.005)

    job = state.jobs.submit("slow", slow)
    time.sleep(0.02)
    job.cancel()
    state.jobs.wait(10)
    assert job.status == "cancelled"

    job = state.jobs.submit("boom", lambda p, c: 1 / 0)
    state.jobs.wait(10)
    assert job.status == "failed" and "ZeroDivisionError" in job.error


def test_jobs_run_on_one_thread_for_the_editors_lifetime(state):
    """A GL context a job creates is current only on its thread: every job must get that one."""
    import threading
    names = []
    for _ in range(2):
        state.jobs.submit("where", lambda p, c: names.append(threading.get_ident()))
        state.jobs.wait(10)
        time.sleep(0.05)
    assert len(names) == 2 and names[0] == names[1]


def test_multi_image_csv_opens_any_image_and_save_keeps_the_others(tmp_path):
    # a dataset CSV: three images of one to three shapes each
    scenes = {f"shape_{k}.png": Scene(shapes=[Shape.of(0, slots={"a": 0.5 + 0.25 * j},
                                                        position=(float(k), float(j), 0.0))
                                               for j in range(k + 1)], name=f"shape_{k}.png")
              for k in range(3)}
    path = tmp_path / "dataset.csv"
    csvio.write_scenes(path, scenes)
    original = path.read_text()
    state = EditorState(state_dir=tmp_path / "state")
    assert state.open(path, "shape_1.png")
    assert state.images == list(scenes) and state.image == "shape_1.png"
    assert len(state.scene.shapes) == 2 and state.scene.shapes[1].position == (1.0, 1.0, 0.0)
    assert "2 of 3" in state.status
    assert state.open_image(2) and len(state.scene.shapes) == 3 and state.image == "shape_2.png"
    assert state.open_image(1)
    state.edit_shape(1, position=(9.0, 8.0, 7.0))
    assert state.save()
    back = csvio.read_scenes(path)
    assert list(back) == list(scenes)                      # the other images, in order
    assert back["shape_0.png"].shapes == scenes["shape_0.png"].shapes
    assert back["shape_2.png"].shapes == scenes["shape_2.png"].shapes
    assert back["shape_1.png"].shapes[1].position == (9.0, 8.0, 7.0)
    assert path.read_text().count("\n") == original.count("\n")
    # save as elsewhere writes just the edited image; the dataset file is left as it was
    saved = path.read_text()
    assert state.save(tmp_path / "one.csv")
    assert list(csvio.read_scenes(tmp_path / "one.csv")) == ["shape_1.png"]
    assert path.read_text() == saved and state.images == []
    # an out-of-range image is a clear error that keeps the scene
    assert not state.open(path, 7)
    assert "index 7 is out of range" in state.error
