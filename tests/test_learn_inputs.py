"""`sdfnet predict` and `sdfnet train` given bad input (issue 13 items 5, 8, 14, 16, 17): a
one-line message before any work, on a line of its own, and nothing written."""
import json
import sys

import numpy as np
import pytest
from PIL import Image

from sdfcore.cli import main
from sdfcore.learn.model_io import DEFAULT_WEIGHTS


def one_line_error(capsys, command) -> str:
    err = capsys.readouterr().err
    lines = [line for line in err.replace("\r", "\n").splitlines() if line.strip()]
    errors = [line for line in lines if f"sdfnet {command}:" in line]
    assert len(errors) == 1 and errors[0].startswith(f"sdfnet {command}: "), err
    return errors[0]


@pytest.fixture
def image(tmp_path):
    path = tmp_path / "in.png"
    Image.new("RGB", (64, 64), (230, 230, 230)).save(path)
    return path


@pytest.fixture
def no_work(monkeypatch):
    """predict_image fails the test if reached: every refusal must come before the image."""
    import sdfcore.learn.predict as predict

    def reached(*args, **kwargs):
        raise AssertionError("the image was processed before the arguments were checked")
    monkeypatch.setattr(predict, "predict_image", reached)


# --- items 8, 14, 16: refused before the image is read ------------------------------------------

def bad_weights(tmp_path, kind):
    path = tmp_path / f"{kind}.safetensors"
    if kind == "truncated":
        path.write_bytes(DEFAULT_WEIGHTS.read_bytes()[:300])
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "png":
        Image.new("RGB", (4, 4)).save(path, format="PNG")
    return path


@pytest.mark.parametrize("kind", ["truncated", "empty", "png", "missing"])
def test_predict_checks_the_weights_first(tmp_path, image, kind, no_work, capsys):
    weights = bad_weights(tmp_path, kind)
    out = tmp_path / "p.csv"
    assert main(["predict", str(image), "-o", str(out), "--weights", str(weights)]) == 2
    line = one_line_error(capsys, "predict")
    assert f"model weights {weights}" in line and "Traceback" not in line
    assert not out.exists()


@pytest.mark.parametrize("options, said", [
    (["--max-shapes", "0"], "--max-shapes 0: keep at least 1 shape"),
    (["--max-shapes", "-1"], "--max-shapes -1: keep at least 1 shape"),
    (["--refine", "-1"], "--refine (seconds) -1.0 outside [0, 3600]"),
    (["--refine", "nan"], "--refine (seconds) nan is not a finite number"),
    (["--refine", "inf"], "--refine (seconds) inf is not a finite number"),
    (["--refine", "1e9"], "outside [0, 3600]"),
])
def test_predict_refuses_options_it_cannot_honour(tmp_path, image, options, said, no_work, capsys):
    assert main(["predict", str(image), "-o", str(tmp_path / "p.csv"), *options]) == 2
    assert said in one_line_error(capsys, "predict")


@pytest.mark.parametrize("target, code, said", [
    ("{d}", 1, "-o {d} is a folder; give a file name"),
    ("{d}/none/p.csv", 1, "-o folder {d}/none does not exist"),
    ("{d}/p.png", 2, "-o {d}/p.png: the name must end in .csv"),
])
def test_predict_checks_its_output_first(tmp_path, image, target, code, said, no_work, capsys):
    target = target.format(d=tmp_path)
    assert main(["predict", str(image), "-o", target]) == code
    line = one_line_error(capsys, "predict")
    assert said.format(d=tmp_path) in line and ".tmp" not in line


def test_good_weights_pass_the_check():
    from sdfcore.learn.model_io import check_weights
    meta = check_weights(DEFAULT_WEIGHTS)
    assert json.loads(meta["config"])["types"]


# --- item 17: the error on a line of its own ----------------------------------------------------

def test_predict_error_starts_its_own_line(tmp_path, image, capsys):
    """A flat grey picture holds no object: predict reports it after its progress bar started;
    the message must not continue the bar's line."""
    assert main(["predict", str(image), "-o", str(tmp_path / "p.csv"), "--refine", "0"]) == 2
    err = capsys.readouterr().err
    assert "\rpredict [" in err                      # the bar was drawn
    last = err.rstrip("\n").split("\n")[-1]
    assert last.startswith("sdfnet predict: ") and "\r" not in last, repr(err[-200:])


def test_progress_lines_end_before_any_error(capsys):
    from sdfcore.jobs import TextProgress, end_progress_lines
    bar = TextProgress("job", stream=sys.stderr)
    bar(0.5, "half")
    end_progress_lines()
    end_progress_lines()                            # a second call adds nothing
    bar(1.0, "done")                                # a finished bar ends its own line
    end_progress_lines()
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and err.endswith("done" + " " * 36 + "\n")


# --- item 8: training mistakes ------------------------------------------------------------------

@pytest.mark.parametrize("config, said", [
    ('{"stepz": 3}', "unknown train config keys ['stepz']"),
    ("{bad", "is not valid JSON"),
    ("[1, 2]", "must hold a JSON object of fields"),
    ('{"steps": -5}', "train config 'steps' must be at least 1, got -5"),
    ('{"batch": 100, "train_images": 10}', "'batch' 100 is larger than the 10 training images"),
    ('{"width": 16.5}', "train config 'width' must be a whole number, got 16.5"),
    ('{"lr": "fast"}', "train config 'lr' must be a number in (0, 1], got 'fast'"),
    ('{"operations": [0, 7]}', "'operations' must list some of 0, 1, 2"),
    ('{"pos_target": "middle"}', "'pos_target' must be one of origin, centroid"),
    ('{"init_weights": "{d}/w.safetensors"}', "'init_weights' {d}/w.safetensors is not a safetensors file"),
])
def test_train_refuses_a_bad_config_before_starting(tmp_path, config, said, capsys):
    (tmp_path / "w.safetensors").write_bytes(b"not tensors")
    path = tmp_path / "c.json"
    path.write_text(config.replace("{d}", str(tmp_path)))
    out = tmp_path / "run"
    assert main(["train", "--config", str(path), "--out", str(out)]) == 2
    assert said.replace("{d}", str(tmp_path)) in one_line_error(capsys, "train")
    assert not out.exists()                          # refused before the run folder is made


def test_train_steps_option_is_checked_too(tmp_path, capsys):
    assert main(["train", "--steps", "-5", "--out", str(tmp_path / "run")]) == 2
    assert "'steps' must be at least 1, got -5" in one_line_error(capsys, "train")


def test_train_reports_unreadable_cached_data(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "data.npz").write_bytes(b"garbage, not a zip")
    path = tmp_path / "c.json"
    path.write_text('{"train_images": 4, "val_images": 2, "batch": 2, "steps": 1}')
    assert main(["train", "--config", str(path), "--out", str(out)]) == 2
    line = one_line_error(capsys, "train")
    assert f"the cached training data in {out} cannot be read" in line and "data*.npz" in line


# --- item 5: every image mode shrunk before conversion ------------------------------------------

@pytest.mark.parametrize("mode", ["I;16", "I", "F"])
def test_big_images_of_every_mode_are_shrunk_before_conversion(tmp_path, mode, monkeypatch):
    """A 4200-pixel-wide 16-bit, 32-bit or float picture reaches the float conversion at most
    2048 wide (a 20000^2 16-bit PNG passed 8 GB converted whole), with its values kept."""
    from sdfcore.learn import image_input
    w, h = 4200, 2100
    a = np.zeros((h, w), np.uint16 if mode == "I;16" else np.int32 if mode == "I" else np.float32)
    a[:, w // 2:] = 40000 if mode != "F" else 0.75
    a[:, : w // 2] = 0
    img = Image.fromarray(a)
    assert img.mode == mode
    path = tmp_path / ("big.png" if mode == "I;16" else "big.tif")    # PNG has no 32-bit grey
    img.save(path)
    seen = []
    real = image_input._from_pil
    monkeypatch.setattr(image_input, "_from_pil", lambda im: (seen.append(im.size), real(im))[1])
    rgb, alpha = image_input.load_image(path)
    assert seen and max(seen[0]) <= 2048
    assert rgb.shape == (512, 1024, 3) and alpha is None
    expected = {"I;16": 40000 / 65535, "I": 40000 / 65535, "F": 1.0}[mode]
    assert rgb[:, :500].max() == 0 and abs(float(rgb[:, 524:].min()) - expected) < 1e-4
