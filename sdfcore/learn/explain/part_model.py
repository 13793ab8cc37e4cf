"""The per-part proposal network: one colour region's crop -> probabilities of the 17 types.

Much easier to learn than the multi-slot CNN's set prediction: one shape per input, seen
through the partial masks the decomposition really produces (``part_data``). Its output is the
search's prior per region (``explain(priors=...)``): the likeliest types get the starts and the
renders, and near ties between families that contain each other (a sphere is a round cone of
equal radii) go to the likelier one. Weights: safetensors, loaded without pickle.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .part_data import CHANNELS, CROP, crops_of

WEIGHTS = Path(__file__).parent / "weights" / "parts.safetensors"
WIDTH = 16


def build(types: tuple[int, ...], width: int = WIDTH):
    import torch.nn as nn

    def block(cin, cout, stride):
        return [nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout),
                nn.ReLU(inplace=True)]
    w = width
    layers = (block(CHANNELS, w, 1) + block(w, 2 * w, 2) + block(2 * w, 2 * w, 1)
              + block(2 * w, 4 * w, 2) + block(4 * w, 4 * w, 1) + block(4 * w, 4 * w, 2))
    net = nn.Sequential(*layers, nn.AdaptiveAvgPool2d(1), nn.Flatten(),
                        nn.Linear(4 * w, 4 * w), nn.ReLU(inplace=True),
                        nn.Linear(4 * w, len(types)))
    net.types = tuple(types)
    return net


def to_input(crops: np.ndarray):
    import torch
    return torch.from_numpy(np.ascontiguousarray(crops)).float().div_(255.0)


def save(net, path, extra: dict | None = None) -> None:
    import os
    from safetensors.torch import save_file
    from ...io_utils import atomic_path
    meta = {"types": json.dumps(list(net.types)), "width": str(net[0].out_channels),
            "crop": str(CROP)}
    for k, v in (extra or {}).items():
        meta[k] = v if isinstance(v, str) else json.dumps(v)
    state = {k: v.detach().contiguous().clone() for k, v in net.state_dict().items()}
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        save_file(state, str(tmp), metadata=meta)
    os.chmod(path, 0o644)


_CACHE: dict = {}


def load(path=None):
    """(network in eval mode, metadata); cached per path and mtime; clear errors."""
    from safetensors import safe_open
    from safetensors.torch import load_file
    path = Path(path or WEIGHTS)
    if not path.exists():
        raise FileNotFoundError(f"part proposal weights {path} not found; train them with "
                                "`python -m sdfcore.learn.explain.part_train`")
    key = (str(path), path.stat().st_mtime)
    if key in _CACHE:
        return _CACHE[key]
    try:
        with safe_open(str(path), "pt") as f:
            meta = dict(f.metadata() or {})
        if int(meta.get("crop", CROP)) != CROP:
            raise ValueError(f"trained on {meta['crop']}-pixel crops, this code makes {CROP}")
        net = build(tuple(json.loads(meta["types"])), int(meta["width"]))
        net.load_state_dict(load_file(str(path)))
    except (KeyError, ValueError, RuntimeError, OSError) as e:
        raise ValueError(f"part proposal weights {path} are unreadable: {e}") from e
    net.eval()
    _CACHE.clear()
    _CACHE[key] = (net, meta)
    return net, meta


def region_priors(dec, path=None) -> dict:
    """{region label: {type: probability}} for every region of a decomposition."""
    import torch
    labels, crops = crops_of(dec)
    if not labels:
        return {}
    net, _ = load(path)
    with torch.inference_mode():
        probs = torch.softmax(net(to_input(crops)), 1).numpy()
    return {k: {int(t): float(p) for t, p in zip(net.types, row)}
            for k, row in zip(labels, probs)}
