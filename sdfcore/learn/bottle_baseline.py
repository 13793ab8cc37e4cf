"""The first paper's experiment as a baseline: its AlexNet-like CNN regressing bottle labels.

Paper 1 (notebook ``Iteration1_bottles.ipynb``): Conv(3->64, k11, s4)-pool, Conv(64->192,
k5)-pool, Conv(192->384, k3), Conv(384->256, k3), adaptive pool, two linear layers; Adam 1e-3,
batch 16, 8 epochs, 400 bottle images. Here on 128x128 renders (the paper used ~300 pixels; the
CPU budget), pool to 3x3 and a 1024-unit hidden layer instead of 6x6 and 2048, same optimiser,
batch, epochs and data size, from the dataset's ``bottles`` preset. Labels are the 14
independent numbers of BottleVars.csv (r1F = rBC and rTC = r2F on every row), normalised to
their ranges for training; errors are reported per label in the CSV's units next to the error
of always predicting the training mean.
"""
from __future__ import annotations

import time

import numpy as np

LABELS = ("hBC", "rBC", "r1", "g1", "b1", "hF", "r2F", "r2", "g2", "b2", "hTC", "r3", "g3", "b3")


def _net():
    from torch import nn
    return nn.Sequential(
        nn.Conv2d(3, 64, 11, 4, 2), nn.ReLU(inplace=True), nn.MaxPool2d(3, 2),
        nn.Conv2d(64, 192, 5, 1, 2), nn.ReLU(inplace=True), nn.MaxPool2d(3, 2),
        nn.Conv2d(192, 384, 3, 1, 1), nn.ReLU(inplace=True),
        nn.Conv2d(384, 256, 3, 1, 1), nn.ReLU(inplace=True),
        nn.AdaptiveAvgPool2d(3), nn.Flatten(),
        nn.Linear(256 * 9, 1024), nn.ReLU(inplace=True), nn.Linear(1024, len(LABELS)))


def bottle_set(seed: int, count: int, res: int = 128):
    from ..dataset import DatasetOptions, sample_scene
    from ..dataset.bottles import bottle_params
    from .data import render_scenes
    opts = DatasetOptions(preset="bottles", seed=seed, size=count, max_shapes=3)
    scenes = [sample_scene(opts, k) for k in range(count)]
    labels = np.array([[bottle_params(opts, k)[n] for n in LABELS] for k in range(count)], np.float32)
    colour, _ = render_scenes(scenes, res)
    return colour, labels


def run(train_count=400, test_count=100, epochs=8, seed=0) -> dict:
    """Per-label mean absolute errors of the paper's CNN and of the mean predictor."""
    import torch
    torch.manual_seed(seed)
    xtr, ytr = bottle_set(51, train_count)
    xte, yte = bottle_set(52, test_count)
    lo, hi = ytr.min(0), ytr.max(0)
    scale = np.where(hi - lo > 1e-6, hi - lo, 1.0)
    to_t = lambda x: torch.from_numpy(x).permute(0, 3, 1, 2).float() / 255.0    # noqa: E731
    xtr_t, xte_t = to_t(xtr), to_t(xte)
    ytr_t = torch.from_numpy((ytr - lo) / scale)
    net = _net()
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    for _ in range(epochs):
        order = rng.permutation(train_count)
        for s in range(0, train_count, 16):
            idx = order[s:s + 16]
            loss = torch.nn.functional.mse_loss(net(xtr_t[idx]), ytr_t[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
    train_s = time.perf_counter() - t0
    net.eval()
    with torch.no_grad():
        t1 = time.perf_counter()
        pred = net(xte_t).numpy() * scale + lo
        infer_ms = (time.perf_counter() - t1) / test_count * 1000
    mae = np.abs(pred - yte).mean(0)
    base = np.abs(ytr.mean(0) - yte).mean(0)
    return {"labels": LABELS, "mae": mae.tolist(), "mean_predictor_mae": base.tolist(),
            "train_seconds": train_s, "ms_per_image": infer_ms, "train": train_count,
            "test": test_count, "epochs": epochs}


def table(res: dict) -> str:
    lines = ["| label | " + " | ".join(res["labels"]) + " |",
             "|---|" + "---|" * len(res["labels"]),
             "| CNN MAE | " + " | ".join(f"{v:.3f}" for v in res["mae"]) + " |",
             "| mean-predictor MAE | " + " | ".join(f"{v:.3f}" for v in res["mean_predictor_mae"]) + " |"]
    return "\n".join(lines)
