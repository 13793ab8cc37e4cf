"""Weights on disk: safetensors with the model config (and how they were made) as metadata."""
from __future__ import annotations

import json
from pathlib import Path

WEIGHTS_DIR = Path(__file__).parent / "weights"
DEFAULT_WEIGHTS = WEIGHTS_DIR / "sdfnet_cnn.safetensors"


def save_model(model, path, extra: dict | None = None) -> None:
    from safetensors.torch import save_file
    from ..io_utils import atomic_path
    cfg = model.cfg
    meta = {"config": json.dumps({"types": list(cfg.types), "slots": cfg.slots, "width": cfg.width,
                                  "hidden": cfg.hidden, "input_size": cfg.input_size,
                                  "extra_convs": cfg.extra_convs,
                                  "pos_target": cfg.pos_target})}
    for k, v in (extra or {}).items():
        meta[k] = v if isinstance(v, str) else json.dumps(v)
    state = {k: v.detach().contiguous().clone() for k, v in model.state_dict().items()}
    with atomic_path(path) as tmp:
        save_file(state, str(tmp), metadata=meta)
    # safetensors recreates the temporary with owner-only permissions; weights are not secret
    import os
    os.chmod(path, 0o644)


_CACHE: dict = {}


def check_weights(path) -> dict:
    """The metadata of a weights file, read from its header alone (milliseconds, no torch
    model): SceneError, before any work, for a file that is missing, empty, truncated, not
    safetensors or without this project's model config (issue 13 item 8)."""
    from safetensors import SafetensorError, safe_open
    from ..scene import SceneError
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"model weights {path} not found" if not path.exists()
                         else f"model weights {path} is not a file")
    try:
        with safe_open(str(path), "pt") as f:
            meta = dict(f.metadata() or {})
            names = list(f.keys())
        config = json.loads(meta["config"])
        for key in ("types", "slots", "width", "hidden", "input_size"):
            config[key]
    except (SafetensorError, OSError, ValueError, KeyError, TypeError) as e:
        why = "no model config in its metadata" if isinstance(e, (KeyError, TypeError)) else e
        raise SceneError(f"model weights {path} are not usable safetensors weights of this "
                         f"model ({why})") from None
    if not names:
        raise SceneError(f"model weights {path} hold no tensors")
    return meta


def load_model(path=None):
    """(model in eval mode, metadata dict); cached per path. Clear error when missing/corrupt."""
    from safetensors import SafetensorError, safe_open
    from safetensors.torch import load_file
    from .cnn import ModelConfig, SlotCNN
    path = Path(path or DEFAULT_WEIGHTS)
    key = (str(path), path.stat().st_mtime if path.exists() else 0)
    if key in _CACHE:
        return _CACHE[key]
    if not path.exists():
        raise FileNotFoundError(f"model weights {path} not found; train with `sdfnet train`")
    check_weights(path)
    try:
        with safe_open(str(path), "pt") as f:
            meta = dict(f.metadata() or {})
        cfg = json.loads(meta["config"])
        model = SlotCNN(ModelConfig(types=tuple(cfg["types"]), slots=cfg["slots"],
                                    width=cfg["width"], hidden=cfg["hidden"],
                                    input_size=cfg["input_size"],
                                    extra_convs=cfg.get("extra_convs", 0),
                                    pos_target=cfg.get("pos_target", "origin")))
        model.load_state_dict(load_file(str(path)))
    except (KeyError, ValueError, TypeError, RuntimeError, OSError, SafetensorError) as e:
        from ..scene import SceneError      # a ValueError: callers that caught that still do
        raise SceneError(f"model weights {path} are unreadable or do not match the model: "
                         f"{e}") from None
    model.eval()
    _CACHE[key] = (model, meta)
    return model, meta
