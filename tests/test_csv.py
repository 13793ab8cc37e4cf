"""The original Table 1 CSV: exact round trip, clear errors, legacy subtract, fuzzing."""
import errno
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sdfcore import csvio, primitives as prims
from sdfcore.scene import Camera, Op, Scene, SceneError, Shape

HEADER = ("filename,shape,operation,a,b,c,d,e,f,g,h,i,j,k,l,hue,sat,val,"
          "rot_x,rot_y,rot_z,pos_x,pos_y,pos_z")
ORIGINAL_ROW = "shape_7.png,2,0,3.1,0,0,0,0,0,0,0,0,0,0,0,0.42,1,1,0,0,0,0,0,0"

finite = st.floats(-50, 50, allow_nan=False, allow_infinity=False)
unit = st.floats(0, 1, allow_nan=False)


@st.composite
def shapes(draw):
    p = draw(st.sampled_from(prims.PRIMITIVES))
    dims = [0.0] * 12
    for s in p.slots:
        dims[s.index] = draw(st.floats(s.lo, min(s.hi, 50.0), allow_nan=False))
    return Shape(index=p.index, op=Op(draw(st.integers(0, 3))), blend=draw(unit),
                 position=tuple(draw(finite) for _ in range(3)),
                 rotation=tuple(draw(st.floats(-360, 360)) for _ in range(3)),
                 dims=tuple(dims), hsv=tuple(draw(unit) for _ in range(3)),
                 visible=draw(st.booleans()))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.lists(shapes(), min_size=1, max_size=4), min_size=1, max_size=3),
       st.booleans())
def test_round_trip_is_exact(images, with_camera):
    scenes = {f"img_{i}.png": Scene(list(s), name=f"img_{i}.png") for i, s in enumerate(images)}
    if with_camera:
        scenes["img_0.png"].camera = Camera(position=(1.5, 2.25, -7.125), fov_y=45.5)
    text = csvio.format_scenes(scenes)
    back = csvio.parse(text)
    assert list(back) == list(scenes)
    for name in scenes:
        assert back[name].shapes == scenes[name].shapes
        assert back[name].camera == scenes[name].camera
    assert csvio.format_scenes(back) == text


def test_header_is_the_original_table_1_plus_blend(tmp_path):
    path = tmp_path / "s.csv"
    csvio.write_scene(path, Scene([Shape.of(2)]), filename="a.png")
    assert path.read_text().splitlines()[0] == HEADER + ",blend"


def test_reads_an_original_row_without_blend(tmp_path):
    path = tmp_path / "orig.csv"
    path.write_text(HEADER + "\n" + ORIGINAL_ROW + "\n")
    scene = csvio.read_scene(path)
    (s,) = scene.shapes
    assert (s.index, s.op, s.blend) == (2, Op.UNION, 0.0)
    assert s.dims[0] == 3.1 and s.hsv == (0.42, 1.0, 1.0)
    assert scene.camera == Camera()


def test_multi_image_file_groups_rows_by_filename_in_order(tmp_path):
    rows = [ORIGINAL_ROW.replace("shape_7", n) for n in ("b", "a", "b")]
    path = tmp_path / "m.csv"
    path.write_text(HEADER + "\n" + "\n".join(rows) + "\n")
    scenes = csvio.read_scenes(path)
    assert list(scenes) == ["b.png", "a.png"]
    assert [len(s.shapes) for s in scenes.values()] == [2, 1]
    assert csvio.read_scene(path, 1).name == "a.png"
    assert csvio.read_scene(path, "b.png").name == "b.png"
    with pytest.raises(SceneError, match="no image 'c.png'"):
        csvio.read_scene(path, "c.png")


def test_legacy_subtract_reads_the_original_reversed_meaning():
    text = HEADER + "\n" + ORIGINAL_ROW + "\n" + ORIGINAL_ROW.replace(",2,0,", ",13,2,") + "\n"
    assert csvio.parse(text)["shape_7.png"].shapes[1].op == Op.SUBTRACT
    legacy = csvio.parse(text, legacy_subtract=True)["shape_7.png"]
    assert legacy.shapes[1].op == Op.SUBTRACT_REVERSED
    out = csvio.format_scenes({"shape_7.png": legacy}, legacy_subtract=True)
    assert out.splitlines()[2].split(",")[2] == "2"


@pytest.mark.parametrize("row, column, message", [
    (ORIGINAL_ROW.replace(",2,0,", ",99,0,"), "shape", "unknown shape index 99; known indices are 0..47"),
    (ORIGINAL_ROW.replace("shape_7.png", " "), "filename", "filename is empty"),
    (ORIGINAL_ROW.replace(",2,0,", ",2,7,"), "operation", "unknown operation 7"),
    (ORIGINAL_ROW.replace(",3.1,", ",nan,"), "a", "not a finite number"),
    (ORIGINAL_ROW.replace(",3.1,", ",-3.1,"), "a", "outside"),
    (ORIGINAL_ROW.replace(",3.1,", ",abc,"), "a", "'abc' is not a number"),
    (ORIGINAL_ROW.replace(",0.42,", ",1.5,"), "hue", "outside \\[0, 1\\]"),
    (ORIGINAL_ROW.replace(",2,0,", ",2.5,0,"), "shape", "not a whole number"),
    (ORIGINAL_ROW + ",1,2", None, None),        # ragged: more fields than the header
])
def test_errors_name_row_and_column(row, column, message):
    text = HEADER + "\n" + ORIGINAL_ROW + "\n" + row + "\n"
    if message is None:   # ragged row: the parser's own message, still a SceneError
        with pytest.raises(SceneError):
            csvio.parse(text)
        return
    with pytest.raises(SceneError, match=message) as e:
        csvio.parse(text)
    assert "row 2" in str(e.value) and f"column '{column}'" in str(e.value)
    assert e.value.row == 2 and e.value.column == column


@pytest.mark.parametrize("text, message", [
    ("", "empty"),
    (HEADER + "\n", "no rows"),
    ("filename,shape\nx.png,2\n", "lacks column"),
    (HEADER + ",cam_x\n" + ORIGINAL_ROW + ",1\n", "camera columns must all be present"),
    # pandas once read a too-long row by shifting every column right (filename became "0")
    (HEADER + "\n" + ORIGINAL_ROW + ",9,9\n", "row 1 has 26 fields, the header 24"),
    (HEADER + ",hue\n" + ORIGINAL_ROW + ",0.5\n", "repeats column"),
    (HEADER + '\n"bottle.png,0,0\n', "malformed"),
    # a quoted field with more after its closing quote: a lax reader would read '"1"3' as 13
    (HEADER + "\n" + ORIGINAL_ROW.replace(",2,0,", ',"1"3,0,') + "\n", "malformed"),
])
def test_file_level_errors(text, message):
    with pytest.raises(SceneError, match=message):
        csvio.parse(text)


CAMERA_HEADER = HEADER + ",blend,cam_x,cam_y,cam_z,cam_tx,cam_ty,cam_tz,cam_fov"


@pytest.mark.parametrize("camera, column, message", [
    ("nan,2,-8,0,0,0,60", "cam_x", "not a finite number"),
    ("1,2,-8,0,inf,0,60", "cam_ty", "not a finite number"),
    ("1,2,-8,0,0,0,0.5", "cam_fov", "field of view 0.5 outside"),
    ("1,2,-8,0,0,0,179", "cam_fov", "field of view 179.0 outside"),
    ("1,2,-8,1,2,-8,60", "cam_x", "camera position equals its target"),
])
def test_camera_columns_are_checked(camera, column, message):
    with pytest.raises(SceneError, match=message) as e:
        csvio.parse(CAMERA_HEADER + "\n" + ORIGINAL_ROW + ",0," + camera + "\n")
    assert (e.value.row, e.value.column) == (1, column)


def test_camera_columns_at_their_limits_are_read():
    for fov in ("1", "178.5"):
        sc = csvio.parse(CAMERA_HEADER + "\n" + ORIGINAL_ROW + ",0,1,2,-8,0,0.5,0," + fov + "\n")["shape_7.png"]
        assert sc.camera == Camera(position=(1.0, 2.0, -8.0), target=(0.0, 0.5, 0.0), fov_y=float(fov))


def test_unknown_columns_warn_and_known_optional_ones_do_not():
    with pytest.warns(UserWarning, match=r"ignoring unknown column\(s\) extra"):
        csvio.parse(HEADER + ",extra\n" + ORIGINAL_ROW + ",5\n")
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        csvio.parse(CAMERA_HEADER + ",visible\n" + ORIGINAL_ROW + ",0.5,1,2,-8,0,0,0,60,0\n")


def test_numbers_are_written_in_the_original_form(tmp_path):
    """Whole numbers without a decimal point (as the original files), others in the shortest
    round-trip form."""
    shape = Shape(index=13, dims=(1.5,) + (0.0,) * 11, hsv=(0.25, 1.0, 1.0), rotation=(0.0, 45.0, 0.0),
                  position=(1.0, -2.0, 0.1), blend=0.0)
    row = csvio.format_scenes({"a.png": Scene([shape])}).splitlines()[1]
    assert row == "a.png,13,0,1.5,0,0,0,0,0,0,0,0,0,0,0,0.25,1,1,0,45,0,1,-2,0.1,0"


def test_picking_an_image_by_name_position_or_digits(tmp_path):
    rows = [ORIGINAL_ROW.replace("shape_7", n) for n in ("b", "a")]
    path = tmp_path / "m.csv"
    path.write_text(HEADER + "\n" + "\n".join(rows) + "\n")
    assert csvio.read_scene(path, "1").name == "a.png"          # the CLI's --image 1
    assert csvio.read_scene(path, 0).name == "b.png"
    for bad in (2, -1, "2"):
        with pytest.raises(SceneError, match=r"holds 2 image\(s\); index (2|-1) is out of range"):
            csvio.read_scene(path, bad)
    digits = tmp_path / "d.csv"                                  # an image named by digits
    digits.write_text(HEADER + "\n" + ORIGINAL_ROW.replace("shape_7.png", "7") + "\n")
    assert csvio.read_scene(digits, "7").name == "7"


def test_a_missing_image_lists_the_first_five_names(tmp_path):
    for count, tail in ((5, "e.png"), (6, "e.png ...")):
        path = tmp_path / f"{count}.csv"
        path.write_text(HEADER + "\n" + "\n".join(ORIGINAL_ROW.replace("shape_7", n) for n in "abcdef"[:count]) + "\n")
        with pytest.raises(SceneError) as e:
            csvio.read_scene(path, "z.png")
        assert str(e.value).endswith("has no image 'z.png'; it has a.png, b.png, c.png, d.png, " + tail)


def test_spaces_after_commas_and_quoted_fields_read_as_plain_ones():
    """As spreadsheets export: ', ' between fields, every field quoted."""
    spaced = ", ".join(f'"{c}"' for c in ORIGINAL_ROW.split(","))
    assert csvio.parse(HEADER.replace(",", ", ") + "\n" + spaced + "\n") == csvio.parse(HEADER + "\n" + ORIGINAL_ROW + "\n")


def test_the_usual_subtract_is_the_default_both_ways(tmp_path):
    path = tmp_path / "s.csv"
    path.write_text(HEADER + "\n" + ORIGINAL_ROW + "\n" + ORIGINAL_ROW.replace(",2,0,", ",13,2,") + "\n")
    assert csvio.read_scenes(path)["shape_7.png"].shapes[1].op == Op.SUBTRACT
    assert csvio.read_scene(path).shapes[1].op == Op.SUBTRACT
    out = tmp_path / "out.csv"
    csvio.write_scenes(out, csvio.read_scenes(path))
    assert out.read_text().splitlines()[2].split(",")[2] == "2"
    with pytest.raises(SceneError, match="reversed-subtract convention"):
        csvio.format_scenes(csvio.read_scenes(path), legacy_subtract=True)


def test_missing_file_folder_and_binary_file(tmp_path):
    with pytest.raises(SceneError, match="no such file"):
        csvio.read_scenes(tmp_path / "nope.csv")
    with pytest.raises(SceneError, match="is a folder, not a CSV file"):
        csvio.read_scenes(tmp_path)
    bad = tmp_path / "bad.csv"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe\x00")
    with pytest.raises(SceneError):
        csvio.read_scenes(bad)


def _same_scenes(a: dict, b: dict) -> bool:
    return list(a) == list(b) and all(a[n].shapes == b[n].shapes and a[n].camera == b[n].camera
                                      for n in a)


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.text(max_size=400),
                 st.builds(lambda body: HEADER + "\n" + body, st.text(max_size=300)),
                 st.builds(lambda cells: HEADER + ",blend\n" + ",".join(cells), st.lists(
                     st.one_of(st.sampled_from(["0", "1", "2", "0.5", "x.png", "", "nan", '"']),
                               st.text(max_size=4)), min_size=20, max_size=27))))
def test_fuzzed_text_is_rejected_with_scene_error_or_read_whole(text):
    """Any text, with the real header in front two times out of three (so the row reader, not
    only the header check, meets it): parse raises SceneError and nothing else, or what it
    accepts validates and writes back to text that reads to the same scenes."""
    try:
        scenes = csvio.parse(text)
    except SceneError as e:
        assert str(e)
        return
    for sc in scenes.values():
        sc.validate()
    assert _same_scenes(csvio.parse(csvio.format_scenes(scenes)), scenes)


JUNK = ["2", "-1", "x", "", "nan", "1e400", "0.5", "3", "13", '"', ","]


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(shapes(), st.lists(st.tuples(st.integers(0, 40), st.sampled_from(JUNK)), max_size=3))
def test_fuzzed_cells_of_a_valid_row(shape, edits):
    """A valid row (any primitive, written by format_scenes) with up to three cells replaced by
    junk. Unchanged, it reads back exactly. Changed, it is either accepted, and then the shape
    holds exactly the numbers its cells say (read back through the writer, cell by cell), or
    rejected by a SceneError that names row 1 and a changed cell's column: a slot column may
    also be blamed when the shape index changed (the new type's ranges), and where a junk ','
    or '"' moved the field boundaries, any SceneError will do."""
    text = csvio.format_scenes({"x.png": Scene([shape])})
    header, row = (line.split(",") for line in text.splitlines())
    cells = list(row)
    for k, junk in edits:
        cells[k % len(cells)] = junk
    changed = {header[i] for i in range(len(cells)) if cells[i] != row[i]}
    structural = any(c in ('"', ",") for c in cells)
    try:
        back = csvio.parse(",".join(header) + "\n" + ",".join(cells) + "\n")
    except SceneError as e:
        assert changed, f"an unchanged valid row was rejected: {e}"
        if not structural:
            blamed = changed | (set(prims.SLOT_KEYS) if "shape" in changed else set())
            assert e.row == 1 and e.column in blamed, (str(e), changed)
        return
    (name, scene), = back.items()
    (got,) = scene.shapes
    cell = dict(zip(header, cells))
    num = {c: float(cell[c]) for c in header if c not in ("filename", "visible", "blend")}
    num["blend"] = float(cell["blend"] or 0)          # an empty blend means 0
    assert name == cell["filename"].strip()
    assert (got.index, int(got.op), got.blend) == (num["shape"], num["operation"], num["blend"])
    assert got.dims == tuple(num[k] for k in prims.SLOT_KEYS)
    assert got.hsv == (num["hue"], num["sat"], num["val"])
    assert got.rotation == tuple(num["rot_" + a] for a in "xyz")
    assert got.position == tuple(num["pos_" + a] for a in "xyz")
    assert got.visible == (cell.get("visible", "1") != "0")
    if not changed:
        assert got == shape


def test_failed_save_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "scene.csv"
    csvio.write_scene(path, Scene([Shape.of(2)]), filename="a.png")
    before = path.read_text()

    def disk_full(*_a, **_k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("pathlib.Path.write_text", disk_full)
    with pytest.raises(OSError, match="No space"):
        csvio.write_scene(path, Scene([Shape.of(13)]), filename="a.png")
    assert path.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["scene.csv"]


def test_invalid_scene_is_not_written(tmp_path):
    path = tmp_path / "scene.csv"
    with pytest.raises(SceneError, match="not a finite number"):
        csvio.write_scene(path, Scene([Shape.of(2, position=(math.nan, 0, 0))]))
    assert not path.exists()
