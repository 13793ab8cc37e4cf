"""`sdfnet bench vae`: docs/vae.md's tables and figures, rebuilt from what is recorded.

Reads every run recorded under docs/vae/results (``sdfnet vae score RUN --record ...``),
groups them by variant and gamma, and writes the results table (median and range over seeds)
between the ``<!-- vae-table -->`` markers of docs/vae.md and into docs/vae/table.md; the
curves of every run in one figure; the shipped model's traversals (factors grid and the
random dataset) and heat map; the share of dark images with and without the paper's fixes;
and the training throughput on this machine (steps/s at batch 64, one thread).
"""
from __future__ import annotations

import json
import re
import time
from pathlib import Path

import numpy as np

from ..jobs import no_progress

BEGIN, END = "<!-- vae-table -->", "<!-- /vae-table -->"


def load_results(results) -> list[dict]:
    out = []
    for p in sorted(Path(results).glob("*.json")):
        d = json.loads(p.read_text())
        if "scores" in d and "config" in d:
            out.append(d)
    return out


def _span(values, fmt="{:.3f}") -> str:
    v = [x for x in values if x is not None]
    if not v:
        return "-"
    if len(v) == 1:
        return fmt.format(v[0])
    return f"{fmt.format(float(np.median(v)))} [{fmt.format(min(v))}, {fmt.format(max(v))}]"


def table(entries: list[dict]) -> str:
    """Markdown: one row per run, then one per (variant, gamma, beta, data) over seeds."""
    rows = ["| run | variant | data | beta | gamma | seed | steps | FactorVAE | MIG | recon MSE "
            "| recon nats | D accuracy | CPU min |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    groups: dict = {}
    for e in sorted(entries, key=lambda e: (e["config"]["variant"], e["name"])):
        c, s = e["config"], e["scores"]
        v = _variant(c)
        key = (v["name"], v["gamma"], v["beta"], c.get("data", "factors"))
        groups.setdefault(key, []).append(e)
        acc = s.get("disc_acc_final")
        rows.append(f"| {e['name']} | {v['name']} | {c.get('data', 'factors')} | {v['beta']:g} "
                    f"| {v['gamma']:g} | {c['seed']} | {s['step']} | {s['factorvae']:.3f} "
                    f"| {s['mig']:.3f} | {s['recon_mse']:.4f} | {s['recon_nll']:.0f} "
                    f"| {'-' if acc is None else f'{acc:.3f}'} | {_cpu_minutes(e)} |")
    summary = ["", "| variant | data | beta | gamma | seeds | FactorVAE median [range] "
               "| MIG median [range] | recon MSE | D accuracy |",
               "|---|---|---|---|---|---|---|---|---|"]
    for (name, gamma, beta, data), es in sorted(groups.items()):
        sc = [e["scores"] for e in es]
        summary.append(f"| {name} | {data} | {beta:g} | {gamma:g} | {len(es)} "
                       f"| {_span([s['factorvae'] for s in sc])} | {_span([s['mig'] for s in sc])} "
                       f"| {_span([s['recon_mse'] for s in sc], '{:.4f}')} "
                       f"| {_span([s.get('disc_acc_final') for s in sc])} |")
    return "\n".join(rows + summary) + "\n"


def _variant(c: dict) -> dict:
    from .losses import variant
    v = variant(c["variant"], c.get("beta"), c.get("gamma"))
    return {"name": v.name, "beta": v.beta, "gamma": v.gamma}


def _cpu_minutes(e: dict) -> str:
    cpu = e["curves"].get("cpu_seconds") or []
    wall = e["curves"].get("seconds") or []
    if cpu:
        return f"{cpu[-1] / 60:.1f}"
    return f"{wall[-1] / 60:.1f} (wall)" if wall else "-"


def write_table(entries, out) -> str:
    text = table(entries)
    out = Path(out)
    (out / "vae").mkdir(parents=True, exist_ok=True)
    (out / "vae" / "table.md").write_text(text)
    doc = out / "vae.md"
    if doc.exists():
        body = doc.read_text()
        if BEGIN in body and END in body:
            body = re.sub(re.escape(BEGIN) + ".*?" + re.escape(END),
                          lambda _m: f"{BEGIN}\n{text}{END}", body, flags=re.S)
            doc.write_text(body)
    return text


def measure_throughput(steps: int = 20, batch: int = 64) -> dict:
    """Steps/s and images/s of one training step at `batch`, one thread: FactorVAE (VAE +
    discriminator, two batches) and a baseline (VAE only), plus a batch from the cache."""
    import tempfile

    import torch

    from ..dataset.options import DatasetOptions
    from .data import ImageSet
    from .train import TrainConfig, train
    torch.set_num_threads(1)
    fake = ImageSet(np.random.default_rng(0).integers(0, 256, (512, 64, 64, 3), np.uint8),
                    DatasetOptions(size=512, resolution=(64, 64)), "noise")
    out = {"batch": batch, "threads": 1}
    for name in ("all", "vae"):
        with tempfile.TemporaryDirectory() as tmp:
            cfg = TrainConfig(variant=name, steps=steps + 5, batch=batch, log_every=5,
                              checkpoint_every=10 ** 9)
            res = train(cfg, tmp, data=fake, figures=False)
            c = json.loads((Path(tmp) / "curves.json").read_text())
        # the first 5 steps warm up allocators and kernels
        wall = c["seconds"][-1] - c["seconds"][0]
        cpu = c["cpu_seconds"][-1] - c["cpu_seconds"][0]
        images = batch * (2 if name == "all" else 1)
        out[name] = {"steps_per_second": round(steps / wall, 2),
                     "images_per_second": round(steps * images / wall, 1),
                     "cpu_seconds_per_step": round(cpu / steps, 3)}
        del res
    t = time.perf_counter()
    rng = np.random.default_rng(0)
    for _ in range(200):
        fake.batch(rng.integers(0, len(fake), batch))
    out["cache_batch_ms"] = round((time.perf_counter() - t) / 200 * 1000, 2)
    return out


def dark_images(count: int = 2000, progress=None) -> dict:
    """Share of dark images (object mean luma < 0.25) in each data spec, `count` images each."""
    from .data import SPECS, dark_share, render_images, spec_options
    progress = progress or no_progress
    out = {}
    for i, spec in enumerate(SPECS):
        o = spec_options(spec)
        ks = np.random.default_rng(0).choice(o.size, min(count, o.size), replace=False)
        images, ids = render_images(o, np.sort(ks), masks=True)
        out[spec] = dark_share(images, ids)
        progress((i + 1) / len(SPECS), f"dark images: {spec}")
    return out


def run_vae_bench(results="docs/vae/results", out="docs", weights=None, throughput: bool = True,
                  figures: bool = True, progress=None, cache_dir=None) -> dict:
    """Rebuild the table (always), then the throughput, dark-image shares and figures."""
    progress = progress or no_progress
    results, out = Path(results), Path(out)
    entries = load_results(results)
    text = write_table(entries, out)
    report = {"runs": len(entries), "table": text}
    if throughput:
        progress(0.05, "throughput")
        tp = measure_throughput()
        (results / "throughput.json").write_text(json.dumps(tp, indent=1) + "\n")
        report["throughput"] = tp
    if not figures:
        progress(1.0, "table written")
        return report
    from .figures import plot_curves
    if entries:
        plot_curves({e["name"]: e["curves"] for e in entries}, out / "vae" / "curves.png")
    progress(0.2, "dark images")
    dark = dark_images(progress=lambda f, m: progress(0.2 + 0.3 * f, m))
    (results / "dark_images.json").write_text(json.dumps(dark, indent=1) + "\n")
    report["dark_images"] = dark
    progress(0.5, "figures of the shipped model")
    report.update(shipped_figures(weights, out / "vae", cache_dir=cache_dir,
                                  progress=lambda f, m: progress(0.5 + 0.5 * f, m)))
    progress(1.0, "done")
    return report


def shipped_figures(weights, folder, cache_dir=None, progress=None) -> dict:
    """Traversals (factors grid, random dataset) and the heat map of a model."""
    from .data import load_data, render_images, spec_options
    from .figures import heatmap, traversal_figure
    from .runs import load_vae
    from .score import example_indices, score_model
    progress = progress or no_progress
    vae, meta = load_vae(weights)
    tc = meta.get("train_config") or {}
    spec = str(tc.get("data", "factors"))
    own = spec.startswith("factors")        # the scores need a factor grid: its own, else ours
    data = load_data(spec if own else "factors", cache_dir,
                     levels=tc.get("data_levels") if own else None,
                     progress=lambda f, m: progress(0.4 * f, m))
    scores = score_model(vae, data, progress=lambda f, m: progress(0.4 + 0.4 * f, m))
    labels = scores["labels"]
    folder = Path(folder)
    heatmap(scores["normvar"], folder / "heatmap.png",
            title=f"shipped model: FactorVAE {scores['factorvae']:.2f}, MIG {scores['mig']:.2f}")
    traversal_figure(vae, data.images[example_indices(data)], folder / "traverse_factors.png",
                     labels=labels, title="shipped model on the factors grid: each latent -2..+2")
    ro = spec_options("random", size=8)
    traversal_figure(vae, render_images(ro, np.arange(4)), folder / "traverse_random.png",
                     labels=labels, title="shipped model on the random dataset (never trained "
                                          "on it): each latent -2..+2")
    progress(1.0, "figures written")
    return {"shipped_scores": {k: scores[k] for k in ("factorvae", "mig", "recon_mse", "labels")}}
