"""`sdfnet render` and `sdfnet dataset` given bad, odd and big input (issue 13 items 1, 3, 7,
12, 13, 14, 16): every case a one-line message and an exit code, nothing written, nothing lost.
Through the real entry point's main(argv), as the console script calls it."""
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from sdfcore import csvio
from sdfcore.cli import build_parser, main
from sdfcore.scene import Op, Scene, Shape

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
BOTTLE = str(EXAMPLES / "bottle.csv")


def one_line_error(capsys, command="render") -> str:
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"sdfnet {command}: "), err
    return lines[0]


def write_csv(path, scenes: dict) -> str:
    csvio.write_scenes(path, scenes)
    return str(path)


# --- item 1: names that share a stem, or leave the folder --------------------------------------

def test_render_all_keeps_the_csvs_folders(tmp_path, gl_ctx, capsys):
    sphere, box = Scene([Shape.of(2, slots={"a": 1.0})]), Scene([Shape.of(0)])
    csv = write_csv(tmp_path / "s.csv", {"a/x.png": sphere, "b/x.png": box})
    out = tmp_path / "out"
    assert main(["render", csv, "--all", "-o", str(out), "--size", "48x48"]) == 0
    assert "(the CSV's folders kept)" in capsys.readouterr().out
    files = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    assert files == ["a/x.png", "b/x.png"]
    a, b = (np.asarray(Image.open(out / f)) for f in files)
    assert (np.abs(a.astype(int) - b).max(-1) > 8).sum() > 50     # two pictures, not one twice


@pytest.mark.parametrize("names, said", [
    (["x.png", "x.jpg"], "'x.png' and 'x.jpg' (both x.png)"),
    (["x.png", "X.png"], "'x.png' and 'X.png'"),                  # one file on macOS / Windows
    (["..", "y.png"], "'..' (outside the output folder)"),
    (["a/..", "y.png"], "'a/..' (outside the output folder)"),
    (["/etc/x.png"], "outside the output folder"),
    ([".", "y.png"], "'.' (not a file name)"),
    (["a/.x.png"], "'a/.x.png' (would be hidden)"),
])
def test_render_all_refuses_names_that_clash_or_escape(tmp_path, names, said, capsys):
    csv = write_csv(tmp_path / "s.csv", {n: Scene([Shape.of(2)]) for n in names})
    out = tmp_path / "out"
    assert main(["render", csv, "--all", "-o", str(out), "--size", "16x16"]) == 2
    assert said in one_line_error(capsys)
    assert not out.exists()                     # refused before rendering, no folder made


# --- items 7 and 12: values that cannot make a picture ----------------------------------------

@pytest.mark.parametrize("options, said", [
    (["--fov", "0"], "field of view 0.0 outside [1, 179)"),
    (["--fov", "500"], "field of view 500.0 outside"),
    (["--fov", "-30"], "field of view -30.0 outside"),
    (["--fov", "nan"], "field of view nan is not a finite number"),
    (["--camera", "0,0,0"], "camera position equals its target"),
    (["--camera", "nan,0,0"], "camera position nan is not a finite number"),
    (["--camera", "inf,0,0"], "camera position inf is not a finite number"),
    (["--camera", "1e200,0,0"], "camera position 1e+200 outside [-10000, 10000]"),
    (["--target", "0,1e300,0"], "camera target 1e+300 outside"),
    (["--epsilon", "nan"], "hit epsilon nan is not a finite number"),
    (["--epsilon", "-1"], "hit epsilon -1.0 outside [0, 1]"),
    (["--epsilon", "0"], "hit epsilon 0 must be above 0"),
    (["--steps", "-1"], "march steps -1 outside [1, 10000]"),
    (["--steps", "0"], "march steps 0 outside"),
    (["--light", "0,0,0"], "light direction is zero"),
    (["--light", "nan,-1,0"], "light direction nan is not a finite number"),
])
def test_render_refuses_values_it_cannot_draw(tmp_path, options, said, capsys):
    out = tmp_path / "x.png"
    assert main(["render", BOTTLE, "-o", str(out), "--size", "16x16", *options]) == 2
    assert said in one_line_error(capsys)
    assert not out.exists()


@pytest.mark.parametrize("column, value, said", [
    ("pos_x", "1e155", "row 1, column 'pos_x': pos_x 1e+155 outside [-10000, 10000]"),
    ("rot_y", "1e300", "column 'rot_y': rot_y 1e+300 outside [-100000, 100000]"),
    ("cam_x", "1e300", "column 'cam_x': camera position 1e+300 outside"),
    ("cam_tz", "-1e300", "column 'cam_tz': camera target -1e+300 outside"),
])
def test_csv_values_outside_the_world_are_refused(tmp_path, column, value, said, capsys):
    text = csvio.format_scenes({"x.png": Scene([Shape.of(2)])}, include_camera=True)
    header, row = text.splitlines()
    fields = row.split(",")
    fields[header.split(",").index(column)] = value
    path = tmp_path / "s.csv"
    path.write_text(header + "\n" + ",".join(fields) + "\n")
    assert main(["render", str(path), "-o", str(tmp_path / "x.png"), "--size", "16x16"]) == 2
    assert said in one_line_error(capsys)


def test_values_at_the_worlds_edge_still_render(tmp_path, gl_ctx):
    scene = Scene([Shape.of(2, position=(1e4, 0.0, -1e4))])
    csv = write_csv(tmp_path / "s.csv", {"edge.png": scene})
    assert main(["render", csv, "-o", str(tmp_path / "e.png"), "--size", "16x16",
                 "--camera", "9990,0,-9990", "--target", "1e4,0,-1e4", "--fov", "1"]) == 0
    img = np.asarray(Image.open(tmp_path / "e.png"))
    assert img.shape == (16, 16, 3)


# --- item 12: the extension names the format, or the name is refused ---------------------------

def test_render_writes_the_format_its_name_says(tmp_path, gl_ctx):
    png, jpg = tmp_path / "x.png", tmp_path / "x.JPG"
    for path in (png, jpg):
        assert main(["render", BOTTLE, "-o", str(path), "--size", "48x40"]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG" and jpg.read_bytes()[:3] == b"\xff\xd8\xff"
    a, b = np.asarray(Image.open(png)).astype(int), np.asarray(Image.open(jpg)).astype(int)
    assert b.shape == (40, 48, 3) and np.abs(a - b).mean() < 6       # the same picture, lossy


@pytest.mark.parametrize("options, said", [
    (["-o", "{d}/noext"], "-o {d}/noext: the name must end in .png or .jpg"),
    (["-o", "{d}/x.txt"], "must end in .png"),
    (["-o", "{d}/x.png", "--depth", "{d}/d.txt"], "--depth {d}/d.txt: the name must end in .npy or .png"),
    (["-o", "{d}/x.png", "--mask", "{d}/m.jpg"], "--mask {d}/m.jpg: the name must end in .png or .npy"),
    (["-o", "{d}/x.png", "--depth", "{d}/x.png"], "-o, --depth and --mask must name different files"),
])
def test_render_refuses_names_of_the_wrong_format(tmp_path, options, said, capsys):
    options = [o.format(d=tmp_path) for o in options]
    assert main(["render", BOTTLE, "--size", "16x16", *options]) == 2
    assert said.format(d=tmp_path) in one_line_error(capsys)
    assert not any(tmp_path.iterdir())


# --- item 16: every output checked before the work ---------------------------------------------

@pytest.mark.parametrize("options, said", [
    (["-o", "{d}/x.png", "--depth", "{d}/none/d.npy"], "--depth folder {d}/none does not exist"),
    (["-o", "{d}/x.png", "--mask", "{d}/none/m.png"], "--mask folder {d}/none does not exist"),
    (["-o", "{d}"], "-o {d} is a folder; give a file name"),
    (["-o", "/proc/x.png"], "cannot write in the -o folder /proc"),
])
def test_render_checks_every_output_before_rendering(tmp_path, options, said, capsys):
    options = [o.format(d=tmp_path) for o in options]
    assert main(["render", BOTTLE, "--size", "16x16", *options]) == 1
    line = one_line_error(capsys)
    assert said.format(d=tmp_path) in line and ".tmp" not in line
    assert not any(tmp_path.iterdir())           # the colour PNG is not written either


# --- item 13: negative numbers in list options --------------------------------------------------

def test_negative_numbers_are_values_not_options(tmp_path, gl_ctx):
    args = build_parser().parse_args(["export", "s.csv", "-o", "x.obj", "--bounds", "-1e300",
                                      "-inf", "-2", "1e300", "inf", "2"])
    assert args.bounds == [-1e300, -float("inf"), -2.0, 1e300, float("inf"), 2.0]
    args = build_parser().parse_args(["render", "s.csv", "-o", "x.png", "--camera", "-5,5,-10",
                                      "--target", "-.5,0,-1e-3", "--fov", "-30"])
    assert args.camera == (-5.0, 5.0, -10.0) and args.target == (-0.5, 0.0, -1e-3)
    assert args.fov == -30.0
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    assert main(["render", BOTTLE, "-o", str(a), "--size", "32x32", "--camera", "-6,4,-9"]) == 0
    assert main(["render", BOTTLE, "-o", str(b), "--size", "32x32", "--camera=-6,4,-9"]) == 0
    assert a.read_bytes() == b.read_bytes()


# --- item 3: scenes past the shader's limits are refused at once, with the numbers ------------

def spheres(n: int, blend: float = 0.0, op: Op = Op.UNION) -> Scene:
    return Scene([Shape.of(2, slots={"a": 0.2}, position=(float(i % 20) - 10, float(i // 20), 0.0),
                           blend=blend, op=op if i else Op.UNION) for i in range(n)])


@pytest.mark.parametrize("scene, said", [
    (spheres(449), "image 'big.png' has more than 448 rows; the renderer draws at most 448"),
    (spheres(129, blend=0.1), "129 visible shapes"),
    (spheres(129, op=Op.SUBTRACT), "at most 448 when all are hard unions of bounded shapes, 128 otherwise"),
])
def test_scenes_past_the_limits_are_refused_before_compiling(tmp_path, scene, said, capsys):
    csv = write_csv(tmp_path / "s.csv", {"big.png": scene})
    assert main(["render", csv, "-o", str(tmp_path / "x.png"), "--size", "16x16"]) == 2
    assert said in one_line_error(capsys)


def test_render_all_checks_its_folder_before_reading(tmp_path, capsys):
    csv = write_csv(tmp_path / "s.csv", {"x.png": Scene([Shape.of(2)])})
    (tmp_path / "file").write_text("")
    assert main(["render", csv, "--all", "-o", str(tmp_path / "file" / "out")]) == 1
    assert "cannot make the output folder" in one_line_error(capsys)
    assert main(["render", csv, "--all", "-o", "/proc/out"]) == 1
    assert "cannot write in the output folder /proc" in one_line_error(capsys)


def test_render_all_refuses_an_image_of_too_many_rows_before_building_it(tmp_path, capsys):
    scenes = {"small.png": spheres(3), "huge.png": spheres(5000)}
    csv = write_csv(tmp_path / "s.csv", scenes)
    assert main(["render", csv, "--all", "-o", str(tmp_path / "out"), "--size", "16x16"]) == 2
    assert "image 'huge.png' has more than 448 rows; the renderer draws at most 448 shapes" \
        in one_line_error(capsys)
    assert not (tmp_path / "out" / "small.png").exists()
    assert main(["render", csv, "--image", "huge.png", "-o", str(tmp_path / "x.png")]) == 2
    assert "image 'huge.png' has more than 448 rows" in one_line_error(capsys)


def test_reading_stops_at_the_row_past_the_limit(tmp_path, monkeypatch):
    csv = write_csv(tmp_path / "s.csv", {"huge.png": spheres(5000)})
    built = []
    real = csvio.validate_shape
    monkeypatch.setattr(csvio, "validate_shape", lambda s, row=None: (built.append(row), real(s, row)))
    with pytest.raises(csvio.SceneError, match="more than 448 rows"):
        csvio.read_scene(csv, max_rows=448)
    assert len(built) == 449                     # not 5000 shapes built to learn the count


def test_the_largest_scenes_of_each_path_still_render(renderer):
    from sdfcore.deferred_codegen import check_render_size
    for scene in (spheres(448), spheres(128, blend=0.1)):
        check_render_size(scene)                 # no error at the limits themselves
    with pytest.raises(csvio.SceneError, match="449 visible shapes: the renderer draws at most "
                       "448 when all are hard unions"):
        check_render_size(spheres(449))
    res = renderer.render(spheres(448), 64, 32)
    assert renderer.last_pipeline == "deferred" and res.mask.sum() > 20


# --- item 14: a factor grid of 10^12 images ----------------------------------------------------

def test_dataset_refuses_a_factor_grid_past_the_stated_size(tmp_path, capsys):
    out = tmp_path / "ds"
    assert main(["dataset", "--preset", "factors", "--factor-levels", "1000,1000,1000,1000",
                 "--out", str(out)]) == 2
    line = one_line_error(capsys, "dataset")
    assert "holds 17,000,000,000,000 images, above the 10,000,000" in line and "--size" in line
    assert not out.exists()
    from sdfcore.dataset.cli import options_from_args
    args = build_parser().parse_args(["dataset", "--preset", "factors", "--factor-levels",
                                      "1000,1000,1000,1000", "--size", "5", "--out", str(out)])
    assert options_from_args(args).validate().size == 5       # part of the grid: allowed
