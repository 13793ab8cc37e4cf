"""The editor bench's machinery (bench/editor.py): a few frames of the real editor under Xvfb.

It asserts that the bench measures something real (frames counted, drags engaged through the
X pointer, a scale in (0, 1], render times above zero, the table's rows), never how fast:
speed targets live in the bench and docs/editor.md, not in tests.
"""
import sys

from test_gui_editor import ROOT, display  # noqa: F401  (the session's Xvfb fixture)

sys.path.insert(0, str(ROOT))


def test_bench_drives_the_editor_and_reports_its_frames(display, gl_ctx):  # noqa: F811
    from bench.editor import format_table, goals, renderer_rows, run_editor_scene, summarise
    from sdfcore import csvio
    path = ROOT / "examples" / "csg_union.csv"
    raw = run_editor_scene(path, display, rounds=1, drag_frames=6, timeout=150)
    assert raw["window"] == [1280, 800]
    assert raw["gl"]["GL_RENDERER"] and raw["gl"]["GL_VERSION"]        # named in the bench's output
    s = summarise(raw, warm=2)
    vw, vh = s["viewport"]
    assert 0 < vw < 1280 and 0 < vh < 800
    for kind in ("orbit", "gizmo"):
        r = s[kind]
        assert r["engaged"], f"the {kind} drag did not take hold: {raw['engaged']}"
        assert r["frames"] == 6 - 2 and r["drawn"] >= 1        # every counted frame is a drag frame
        assert 0 < r["scale"] <= 1
        assert 0 < r["size"][0] <= vw and 0 < r["size"][1] <= vh
        assert r["render_ms"] > 0 and r["frame_ms"] > 0 and r["fps"] > 0 and r["loop_ms"] >= 0
        assert r["ui_ms"] < r["frame_ms"]
        assert r["pipeline"] in ("single", "deferred")
        assert r["stills"] >= 1 and r["still_ms"] > 0 and r["still_bands"] >= 1
    # the orbit moved the camera and the gizmo drag a shape: each drag's frames redrew
    phases = [f["phase"] for f in raw["frames"] if f["drew"]]
    assert "orbit" in phases and "gizmo" in phases
    rows = renderer_rows(csvio.read_scene(path), (int(vw), int(vh)), frames=4, stills=1, ctx=gl_ctx)
    assert rows["still"]["ms"] > 0 and 0 < rows["drag camera"]["scale"] <= 1
    table = format_table([("csg_union.csv", s)], {"csg_union.csv": rows}).splitlines()
    assert [line.split()[2] for line in table[1:3]] == ["orbit", "gizmo"]
    assert sum(line.startswith("csg_union.csv") for line in table) == 3
    assert goals([("csg_union.csv", s)]) == []               # no goal names this example


def test_mixed_scenes_are_reproducible_and_mixed():
    from bench.editor_scenes import mixed_scene
    from sdfcore.scene import Op
    a, b = mixed_scene(7), mixed_scene(7)
    assert a.shapes == b.shapes and a.shapes != mixed_scene(8).shapes
    ops = {s.op for s in a.shapes}
    assert len(a.shapes) == 64 and {Op.UNION, Op.SUBTRACT, Op.INTERSECT} <= ops
    assert sum(s.blend > 0 for s in a.shapes) >= 10
    a.validate()
    xs = [s.position[0] for s in a.shapes]
    assert max(xs) - min(xs) > 8                                 # spread over the lattice


def test_bench_scene_list(tmp_path):
    from bench.editor_scenes import scene_files
    seed = 3
    plan = scene_files(tmp_path, seeds=(seed,))
    names = [name for name, _, _ in plan]
    assert "showcase.csv" in names and "blend.csv [blend_0.93]" in names
    assert f"64 mixed, seed {seed}" in names and "4 unions (lattice square)" in names
    assert all(path.exists() for _, path, _ in plan)
