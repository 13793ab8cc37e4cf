"""The CSV reader given odd and big files (issue 13 items 2, 9, 11, 15): old Mac line endings
read, numbers only as ASCII decimals, control characters in names refused, one image of a big
file read without building the others, a whole file streamed image by image."""
import pytest

from sdfcore import csvio
from sdfcore.cli import main
from sdfcore.scene import Scene, SceneError, Shape

HEADER = ",".join(csvio.COLUMNS)
ROW = "shape_7.png,2,0,1.5,0,0,0,0,0,0,0,0,0,0,0,0.5,1,1,0,0,0,3.1,0,0"


def scenes_of(n: int) -> dict:
    return {f"img_{k}.png": Scene([Shape.of(2, slots={"a": 0.5 + k / 100}, position=(k, 0.0, 0.0)),
                                   Shape.of(0, position=(0.0, k, 0.0))], name=f"img_{k}.png")
            for k in range(n)}


# --- item 11: CR-only line endings -------------------------------------------------------------

@pytest.mark.parametrize("newline", ["\r", "\r\n", "\n"])
def test_every_line_ending_reads_the_same(tmp_path, newline):
    text = csvio.format_scenes(scenes_of(3))
    expected = csvio.parse(text)
    path = tmp_path / "s.csv"
    path.write_bytes(text.replace("\n", newline).encode())
    assert csvio.read_scenes(path) == expected
    assert csvio.parse(text.replace("\n", newline)) == expected
    assert csvio.read_scene(path, 2) == expected["img_2.png"]


# --- item 15: ASCII decimals only ---------------------------------------------------------------

@pytest.mark.parametrize("text", ["1_0", "\u0661\u0665", "\uff11.5", "1.5\u00a0", "0x10", "1e",
                                  "--1", "1.2.3", "\u00bd"])
def test_numbers_are_ascii_decimals(text):
    with pytest.raises(SceneError, match="is not a number") as e:
        csvio.parse(HEADER + "\n" + ROW.replace(",1.5,", f",{text},", 1) + "\n")
    assert (e.value.row, e.value.column) == (1, "a")


@pytest.mark.parametrize("text, value", [("1.5", 1.5), ("+2.", 2.0), ("-.5", -0.5),
                                         ("1E-2", 0.01), ("  3", 3.0), ("3 ", 3.0), ("007", 7.0)])
def test_plain_decimals_still_read(text, value):
    shape = csvio.parse(HEADER + "\n" + ROW.replace(",3.1,", f",{text},") + "\n")["shape_7.png"].shapes[0]
    assert shape.position[0] == value


@pytest.mark.parametrize("text", ["nan", "-inf", "Infinity", "1e999"])
def test_non_finite_numbers_say_so(text):
    with pytest.raises(SceneError, match="is not a finite number"):
        csvio.parse(HEADER + "\n" + ROW.replace(",3.1,", f",{text},") + "\n")


# --- item 9: control characters in the filename ------------------------------------------------

@pytest.mark.parametrize("name", ["a\x00b.png", "a\tb.png", "x\x1b[31m.png", "del\x7f.png"])
def test_control_characters_in_filenames_are_refused(tmp_path, name, capsys):
    path = tmp_path / "s.csv"
    path.write_text(HEADER + "\n" + ROW.replace("shape_7.png", f'"{name}"') + "\n")
    with pytest.raises(SceneError, match="filename holds the control character") as e:
        csvio.read_scenes(path)
    assert (e.value.row, e.value.column) == (1, "filename")
    assert main(["render", str(path), "--all", "-o", str(tmp_path / "out"), "--size", "16x16"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "control character" in err
    assert not (tmp_path / "out").exists()


# --- item 2: one image of a big file, and a whole file streamed --------------------------------

def test_one_image_builds_only_its_own_shapes(tmp_path, monkeypatch):
    scenes = scenes_of(40)
    path = tmp_path / "s.csv"
    csvio.write_scenes(path, scenes)
    built = []
    real = csvio.validate_shape
    monkeypatch.setattr(csvio, "validate_shape", lambda s, row=None: (built.append(row), real(s, row)))
    assert csvio.read_scene(path, 17) == scenes["img_17.png"]
    assert built == [35, 36]                     # image 17's two rows, no other image's
    built.clear()
    assert csvio.read_scene(path, "img_3.png") == scenes["img_3.png"] and built == [7, 8]
    built.clear()
    assert csvio.read_scene(path) == scenes["img_0.png"] and built == [1, 2]


def test_picking_keeps_its_rules(tmp_path):
    named = {n: Scene([Shape.of(i)], name=n) for n, i in (("0", 0), ("5", 2), ("b.png", 4))}
    path = tmp_path / "s.csv"
    csvio.write_scenes(path, named)
    assert csvio.read_scene(path, "5") == named["5"]          # a name wins over a position
    assert csvio.read_scene(path, "2") == named["b.png"]      # no image is called 2: position
    assert csvio.read_scene(path, 1) == named["5"]            # an int is always a position
    with pytest.raises(SceneError, match="holds 3 image"):
        csvio.read_scene(path, 7)
    with pytest.raises(SceneError, match="has no image 'c.png'; it has 0, 5, b.png"):
        csvio.read_scene(path, "c.png")


def test_scan_and_stream_give_every_image_as_read_scenes_does(tmp_path):
    scenes = scenes_of(6)
    text = csvio.format_scenes(scenes)
    header, *rows = text.splitlines()
    interleaved = rows[0::2] + rows[1::2]            # every image's rows apart from each other
    path = tmp_path / "s.csv"
    path.write_text("\n".join([header, *interleaved]) + "\n")
    counts = csvio.scan(path)
    assert counts == {name: 2 for name in scenes}
    streamed = dict(csvio.iter_scenes(path, counts))
    assert streamed == csvio.read_scenes(path) == scenes


def test_scan_refuses_a_bad_row_anywhere_before_any_image(tmp_path):
    text = csvio.format_scenes(scenes_of(5))
    lines = text.splitlines()
    lines[9] = lines[9].replace("img_4.png,2,0,", "img_4.png,2,9,")
    path = tmp_path / "s.csv"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(SceneError, match="row 9, column 'operation': unknown operation 9"):
        csvio.scan(path)
