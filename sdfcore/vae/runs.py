"""A run folder and the weights on disk: safetensors for models, tensors-only checkpoints.

    RUN/config.json          the TrainConfig (how to make this run again)
    RUN/checkpoint.pt        networks, optimisers, RNG states, curves: resume from here.
                             Written by torch.save, read with torch.load(weights_only=True):
                             tensors, numbers, strings, lists and dicts only, no pickled code.
    RUN/model.safetensors    the VAE (encoder + decoder) with its config as metadata
    RUN/curves.json, curves.png, scores.json, traverse*.png
    RUN/data/*.npy           the cached training images (not part of a published result)

The shipped model is ``sdfcore/vae/weights/factorvae.safetensors``; its metadata also holds
the factor each latent follows (``labels``) from its score, for the editor's sliders.
"""
from __future__ import annotations

import json
from pathlib import Path

WEIGHTS_DIR = Path(__file__).parent / "weights"
DEFAULT_WEIGHTS = WEIGHTS_DIR / "factorvae.safetensors"
CHECKPOINT = "checkpoint.pt"
MODEL = "model.safetensors"


def save_vae(vae, path, meta: dict | None = None) -> None:
    import os

    from safetensors.torch import save_file

    from ..io_utils import atomic_path
    info = {"model_config": json.dumps(vae.cfg.to_dict())}
    for k, v in (meta or {}).items():
        info[k] = v if isinstance(v, str) else json.dumps(v)
    state = {k: v.detach().contiguous().clone() for k, v in vae.state_dict().items()}
    with atomic_path(path) as tmp:
        save_file(state, str(tmp), metadata=info)
    os.chmod(path, 0o644)          # safetensors writes owner-only; weights are not secret


def load_vae(path=None):
    """(VAE in eval mode, metadata with JSON values decoded). path: a .safetensors file or a
    run folder (its model.safetensors, else its checkpoint); default the shipped model."""
    from safetensors import safe_open
    from safetensors.torch import load_file

    from .model import VAE, ModelConfig
    path = Path(path) if path else DEFAULT_WEIGHTS
    if path.is_dir():
        if (path / MODEL).exists():
            path = path / MODEL
        elif (path / CHECKPOINT).exists():
            return load_checkpoint_vae(path / CHECKPOINT)
        else:
            raise FileNotFoundError(f"{path} holds no {MODEL} or {CHECKPOINT}: not a VAE run "
                                    "(train one with `sdfnet vae train`)")
    if not path.exists():
        raise FileNotFoundError(f"VAE weights {path} not found; train with `sdfnet vae train`")
    try:
        with safe_open(str(path), "pt") as f:
            raw = dict(f.metadata() or {})
        meta = {k: _decode(v) for k, v in raw.items()}
        vae = VAE(ModelConfig.from_dict(meta["model_config"]))
        vae.load_state_dict(load_file(str(path)))
    except (KeyError, ValueError, RuntimeError, OSError) as e:
        raise ValueError(f"VAE weights {path} are unreadable or do not match the model: {e}") from e
    vae.eval()
    return vae, meta


def _decode(v: str):
    try:
        return json.loads(v)
    except (json.JSONDecodeError, TypeError):
        return v


def read_checkpoint(path) -> dict:
    import torch
    return torch.load(str(path), map_location="cpu", weights_only=True)


def load_checkpoint_vae(path):
    from .model import VAE, ModelConfig
    ck = read_checkpoint(path)
    cfg = json.loads(ck["config"])
    vae = VAE(ModelConfig.from_dict(cfg.get("model", {})))
    vae.load_state_dict(ck["vae"])
    vae.eval()
    return vae, {"model_config": vae.cfg.to_dict(), "train_config": cfg, "step": int(ck["step"])}


def run_config(run) -> dict:
    p = Path(run) / "config.json"
    return json.loads(p.read_text()) if p.exists() else {}
