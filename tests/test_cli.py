"""`sdfnet render` and `sdfnet primitives` as a user runs them."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from sdfcore.cli import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_render_bottle_with_depth_and_mask(tmp_path, gl_ctx, capsys):
    out, depth, mask = tmp_path / "b.png", tmp_path / "d.npy", tmp_path / "m.png"
    assert main(["render", str(EXAMPLES / "bottle.csv"), "-o", str(out), "--size", "160x120",
                 "--depth", str(depth), "--mask", str(mask)]) == 0
    assert "rendered 1 image(s) at 160x120" in capsys.readouterr().out
    img = np.asarray(Image.open(out))
    assert img.shape == (120, 160, 3)
    m = np.asarray(Image.open(mask)) > 0
    d = np.load(depth)
    assert 300 < m.sum() < 160 * 120 / 2
    assert (d[m] > 5).all() and (d[~m] == 0).all()
    # a green bottle: the covered pixels are mostly green
    assert (img[m][:, 1] > img[m][:, 0]).mean() > 0.8


def test_render_all_images_of_a_multi_image_csv(tmp_path, gl_ctx):
    assert main(["render", str(EXAMPLES / "blend.csv"), "--all", "-o", str(tmp_path / "all"),
                 "--size", "64x64", "--original-look"]) == 0
    assert sorted(p.name for p in (tmp_path / "all").iterdir()) == [
        "blend_0.00.png", "blend_0.36.png", "blend_0.59.png", "blend_0.93.png"]


def test_camera_option_moves_the_view(tmp_path, gl_ctx):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    main(["render", str(EXAMPLES / "csg_union.csv"), "-o", str(a), "--size", "64x64"])
    main(["render", str(EXAMPLES / "csg_union.csv"), "-o", str(b), "--size", "64x64",
          "--camera", "0,12,0.01", "--fov", "40"])
    assert not np.array_equal(np.asarray(Image.open(a)), np.asarray(Image.open(b)))


def test_bad_csv_fails_with_row_and_column(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    text = (EXAMPLES / "bottle.csv").read_text().replace("bottle.png,1,0", "bottle.png,77,0")
    bad.write_text(text)
    assert main(["render", str(bad), "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "row 2, column 'shape': unknown shape index 77" in err
    assert not (tmp_path / "x.png").exists()


def test_unwritable_output_fails_clearly(tmp_path, gl_ctx, capsys):
    code = main(["render", str(EXAMPLES / "bottle.csv"), "-o", str(tmp_path / "no" / "x.png"),
                 "--size", "32x32"])
    assert code == 1 and "does not exist" in capsys.readouterr().err


def test_bad_size_is_an_argument_error(capsys):
    with pytest.raises(SystemExit) as e:
        main(["render", "x.csv", "-o", "y.png", "--size", "big"])
    assert e.value.code == 2 and "expected WxH" in capsys.readouterr().err


def test_primitives_json_lists_slots_and_kind(capsys):
    assert main(["primitives", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    by_index = {r["index"]: r for r in rows}
    assert by_index[2]["name"] == "Sphere" and by_index[2]["kind"] == "exact"
    assert by_index[2]["slots"][0]["slot"] == "a" and by_index[2]["slots"][0]["label"] == "radius"
    assert all(r["kind"] in ("exact", "bound", "unsigned") for r in rows)


def test_console_script_starts_without_torch():
    code = ("import sys; from sdfcore.cli import build_parser; build_parser(); "
            "print('torch' in sys.modules, 'moderngl' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
