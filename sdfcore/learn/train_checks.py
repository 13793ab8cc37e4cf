"""A training run's configuration and files, refused before any rendering or training starts.

Every `sdfnet train` mistake used to end in a traceback from deep inside the run (issue 13
item 8): an unknown key or bad JSON in the config file, `"steps": -5` (an IndexError at the
end), a batch larger than the data, a float width (torch's error), an unreadable data.npz, a
non-safetensors init_weights. Each is a SceneError here, naming the field and what it takes.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from ..scene import SceneError

# field -> smallest whole number it takes (None: no lower bound)
WHOLE = {"seed": 0, "data_seed": 0, "train_images": 1, "val_images": 1, "max_shapes": 1,
         "steps": 1, "batch": 1, "slots": 1, "width": 1, "hidden": 1, "input_size": 16,
         "extra_convs": 0, "threads": 1, "checkpoint_every": 1, "extra_images": 0,
         "render_size": 16, "log_every": 1}
# field -> (lo, hi, lo included)
REAL = {"lr": (0.0, 1.0, False), "noise_prob": (0.0, 1.0, True), "warmup_frac": (0.0, 1.0, True)}
CHOICES = {"pos_target": ("origin", "centroid")}      # lighting: the dataset's LIGHTING
FLAGS = ("shown_only", "permute_channels")


def _whole(value, name: str, lo: int | None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise SceneError(f"train config '{name}' must be a whole number, got {value!r}")
    if lo is not None and value < lo:
        raise SceneError(f"train config '{name}' must be at least {lo}, got {value}")
    return value


def load_config_data(path) -> dict:
    """The JSON object of a config file, or SceneError saying what is wrong with the file."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise SceneError(f"train config {path} not found") from None
    except (IsADirectoryError, UnicodeDecodeError) as e:
        raise SceneError(f"train config {path} is not a JSON text file ({e})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise SceneError(f"train config {path} is not valid JSON: {e}") from None
    if not isinstance(data, dict):
        raise SceneError(f"train config {path} must hold a JSON object of fields")
    return data


def check_config(cfg) -> None:
    """SceneError for the first field of `cfg` (a TrainConfig) that cannot make a run."""
    for name, lo in WHOLE.items():
        _whole(getattr(cfg, name), name, lo)
    for name, (lo, hi, lo_in) in REAL.items():
        v = getattr(cfg, name)
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) \
            and (lo <= v if lo_in else lo < v) and v <= hi
        if not ok:
            raise SceneError(f"train config '{name}' must be a number in {'[' if lo_in else '('}"
                             f"{lo:g}, {hi:g}], got {v!r}")
    from ..dataset.options import LIGHTING
    for name, allowed in {**CHOICES, "lighting": tuple(LIGHTING)}.items():
        if getattr(cfg, name) not in allowed:
            raise SceneError(f"train config '{name}' must be one of {', '.join(allowed)}, "
                             f"got {getattr(cfg, name)!r}")
    for name in FLAGS:
        if not isinstance(getattr(cfg, name), bool):
            raise SceneError(f"train config '{name}' must be true or false, got {getattr(cfg, name)!r}")
    ops = cfg.operations
    if not ops or not all(not isinstance(o, bool) and o in (0, 1, 2) for o in ops):
        raise SceneError(f"train config 'operations' must list some of 0, 1, 2, got {list(ops)!r}")
    for seed in cfg.extra_data_seeds:
        _whole(seed, "extra_data_seeds", 0)
    images = cfg.train_images + cfg.extra_images * len(cfg.extra_data_seeds)
    for spec in cfg.extra_sets:
        if not isinstance(spec, dict) or "seed" not in spec or "images" not in spec:
            raise SceneError(f"train config: every extra_sets entry needs 'seed' and 'images': {spec!r}")
        _whole(spec["seed"], "extra_sets seed", 0)
        images += _whole(spec["images"], "extra_sets images", 1)
    if cfg.batch > images:
        raise SceneError(f"train config 'batch' {cfg.batch} is larger than the {images} "
                         "training images; lower the batch or add images")
    if cfg.init_weights:
        _check_tensor_file(cfg.init_weights)


def _check_tensor_file(path) -> None:
    """init_weights: any safetensors file (a warm start copies what matches), read by header."""
    from safetensors import SafetensorError, safe_open
    p = Path(path)
    if not p.is_file():
        raise SceneError(f"train config 'init_weights' {p} is not a file")
    try:
        with safe_open(str(p), "pt") as f:
            names = list(f.keys())
    except (SafetensorError, OSError, ValueError) as e:
        raise SceneError(f"train config 'init_weights' {p} is not a safetensors file ({e})") from None
    if not names:
        raise SceneError(f"train config 'init_weights' {p} holds no tensors")


def data_error(out, error: Exception) -> SceneError:
    """The message for a cached data file of the run folder that cannot be read."""
    return SceneError(f"the cached training data in {out} cannot be read ({type(error).__name__}: "
                      f"{error}); delete its data*.npz files to render them again")
