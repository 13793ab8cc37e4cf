"""Train the per-part proposal network on streamed, freshly generated regions.

Two processes share the two cores: ``gen`` renders and decomposes new scenes into shards
(npz of uint8 crops and type labels) as long as the trainer runs; ``train`` samples its batches
from every shard written so far, re-reading the folder as it grows, so later steps see data no
earlier step saw. A held-out shard of another seed gives the accuracy curve. The shipped weights
come from ``scripts/train_parts.sh`` (its seeds and step count are in the weights' metadata).

    python -m sdfcore.learn.explain.part_train gen --out DIR --seed 5000 --count 400000
    python -m sdfcore.learn.explain.part_train train --data DIR --minutes 55 --out W
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

VAL_SEED = 9000
VAL_SCENES = 1536


def write_shards(out: Path, seed: int, count: int, chunk: int = 512, prefix: str = "shard") -> None:
    from . import part_data
    out.mkdir(parents=True, exist_ok=True)
    for i, (crops, types) in enumerate(part_data.generate(seed, count, chunk=chunk)):
        tmp = out / f".{prefix}-{seed}-{i:05d}.tmp.npz"
        np.savez(tmp, crops=crops, types=types)
        tmp.rename(out / f"{prefix}-{seed}-{i:05d}.npz")     # the trainer sees whole shards only


def _load(paths) -> tuple[np.ndarray, np.ndarray]:
    cs, ts = [], []
    for p in paths:
        with np.load(p) as z:
            cs.append(z["crops"])
            ts.append(z["types"])
    return np.concatenate(cs), np.concatenate(ts)


def train(data: Path, steps: int, out: Path, batch: int = 128, lr: float = 2e-3, seed: int = 0,
          threads: int = 1, log_every: int = 250, save_every: int = 1000,
          minutes: float | None = None) -> dict:
    """`minutes`: the learning-rate schedule runs on wall time instead of steps (warm-up 5%,
    cosine to zero at the deadline), so a run on a shared machine still ends annealed."""
    import torch
    import torch.nn.functional as F
    from ... import primitives as prims
    from .part_model import build, save, to_input
    torch.set_num_threads(threads)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    types = tuple(prims.DATASET_SHAPES)
    index = np.full(max(q.index for q in prims.PRIMITIVES) + 1, -1)
    index[list(types)] = np.arange(len(types))
    val_dir = data / "val"
    if not list(val_dir.glob("val-*.npz")):
        write_shards(val_dir, VAL_SEED, VAL_SCENES, prefix="val")
    vx, vy = _load(sorted(val_dir.glob("val-*.npz")))
    vy = index[vy]
    net = build(types)
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=1e-4)
    import math
    if minutes:
        steps = 10**9

    def rate(frac: float) -> float:
        if frac < 0.05:
            return lr * (0.04 + 0.96 * frac / 0.05)
        return lr * 0.5 * (1 + math.cos(math.pi * min(1.0, (frac - 0.05) / 0.95)))
    seen: list[Path] = []
    x = y = None
    log = []
    t0 = time.time()
    for step in range(steps):
        frac = (time.time() - t0) / (60 * minutes) if minutes else step / steps
        last = frac >= 1.0 or step + 1 == steps
        for g in opt.param_groups:
            g["lr"] = rate(frac)
        if step % 200 == 0:
            shards = sorted(data.glob("shard-*.npz"))
            if len(shards) > len(seen):
                nx, ny = _load(shards[len(seen):])
                x = nx if x is None else np.concatenate([x, nx])
                y = index[ny] if y is None else np.concatenate([y, index[ny]])
                seen = shards
        if x is None:
            raise SystemExit(f"no training shards in {data}: run `gen` first")
        pick = rng.integers(0, len(y), batch)
        net.train()
        loss = F.cross_entropy(net(to_input(x[pick])), torch.from_numpy(y[pick]),
                               label_smoothing=0.05)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if (step + 1) % log_every == 0 or last:
            acc, top3 = evaluate(net, vx, vy)
            log.append({"step": step + 1, "loss": float(loss.detach()), "lr": rate(frac), "val_acc": acc, "val_top3": top3,
                        "samples": int(len(y)), "seconds": round(time.time() - t0, 1)})
            print(json.dumps(log[-1]), flush=True)
        if (step + 1) % save_every == 0 or last:
            save(net, out, {"steps": step + 1, "batch": batch, "lr": lr, "seed": seed,
                            "train_samples": int(len(y)), "val": log[-1] if log else {},
                            "command": "scripts/train_parts.sh"})
            (out.parent / "parts_log.json").write_text(json.dumps(log, indent=0))
        if last:
            break
    return log[-1]


def evaluate(net, vx, vy, batch: int = 512) -> tuple[float, float]:
    import torch
    from .part_model import to_input
    net.eval()
    right = top = 0
    with torch.inference_mode():
        for i in range(0, len(vy), batch):
            logits = net(to_input(vx[i:i + batch]))
            t = torch.from_numpy(vy[i:i + batch])
            right += int((logits.argmax(1) == t).sum())
            top += int((logits.topk(3, 1).indices == t[:, None]).any(1).sum())
    return right / len(vy), top / len(vy)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="part_train", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    g = sub.add_parser("gen", help="write training shards of fresh generated regions")
    g.add_argument("--out", type=Path, required=True)
    g.add_argument("--seed", type=int, default=5000)
    g.add_argument("--count", type=int, default=400_000, help="scenes")
    t = sub.add_parser("train", help="train on the shards written so far (and later)")
    t.add_argument("--data", type=Path, required=True)
    t.add_argument("--steps", type=int, default=30_000)
    t.add_argument("--out", type=Path, default=None)
    t.add_argument("--batch", type=int, default=128)
    t.add_argument("--lr", type=float, default=2e-3)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--minutes", type=float, default=None,
                   help="schedule on wall time: end annealed after this many minutes")
    a = ap.parse_args(argv)
    if a.cmd == "gen":
        write_shards(a.out, a.seed, a.count)
    else:
        from .part_model import WEIGHTS
        train(a.data, a.steps, a.out or WEIGHTS, a.batch, a.lr, a.seed, minutes=a.minutes)


if __name__ == "__main__":
    main()
