"""Score a trained VAE on the factors grid and record a finished run under docs/.

``score_model`` encodes every grid image once, then computes the FactorVAE metric and MIG
(sdfcore.vae.metrics), the reconstruction error (mean squared error per pixel and the
Bernoulli negative log-likelihood per image of 2,000 grid images decoded from their means)
and, from the run's curves, the discriminator's accuracy over the last tenth of training.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..jobs import no_progress

RECON_IMAGES = 2000


def score_model(vae, data, seed: int = 0, progress=None, cancel=None, curves=None) -> dict:
    """Scores of `vae` on the factors ImageSet `data` (see the module docstring)."""
    import torch
    import torch.nn.functional as F

    from .metrics import encode_codes, factor_vae_score, mig
    progress = progress or no_progress
    grid = data.grid
    if grid is None:
        raise ValueError(f"data {data.source} is not a factors grid: the scores need known "
                         "factors (use --data factors or a `sdfnet dataset --preset factors` "
                         "folder)")
    if len(data) != grid.total:
        raise ValueError(f"data {data.source} holds {len(data)} of the grid's {grid.total} "
                         "images; the scores need every grid point")
    codes = encode_codes(vae, data.images, progress=lambda f, m: progress(0.8 * f, m),
                         cancel=cancel)
    progress(0.8, "FactorVAE metric")
    fv = factor_vae_score(codes, grid.shape, seed=seed)
    progress(0.9, "MIG")
    mg = mig(codes, grid.shape, seed=seed)
    ks = np.random.default_rng(seed).choice(len(data), min(RECON_IMAGES, len(data)),
                                            replace=False)
    with torch.no_grad():
        x = data.batch(ks)
        logits = vae.decode(torch.from_numpy(codes[ks]).float())
        mse = float(F.mse_loss(torch.sigmoid(logits), x))
        nll = float(F.binary_cross_entropy_with_logits(logits, x, reduction="sum") / len(ks))
    out = {"factorvae": fv["score"], "factorvae_train": fv["train_accuracy"], "mig": mg["mig"],
           "mig_per_factor": dict(zip(_names(grid), mg["per_factor"])),
           "recon_mse": mse, "recon_nll": nll, "labels": fv["labels"], "active": fv["active"],
           "normvar": fv["normvar"], "votes": fv["votes"], "mi": mg["mi"],
           "grid": list(grid.shape), "data": data.source, "seed": seed}
    if curves and curves.get("disc_acc") and any(curves["disc_acc"]):
        tail = max(1, len(curves["disc_acc"]) // 10)
        out["disc_acc_final"] = float(np.mean(curves["disc_acc"][-tail:]))
    progress(1.0, f"FactorVAE {out['factorvae']:.3f}  MIG {out['mig']:.3f}")
    return out


def _names(grid):
    from ..dataset.factors import FACTOR_NAMES
    return FACTOR_NAMES[:len(grid.shape)]


def score_run(run=None, data="factors", seed: int = 0, cache_dir=None, progress=None,
              cancel=None) -> dict:
    """Load a run (default: the shipped model), score it, write RUN/scores.json."""
    from .data import VAE_TYPES, load_data
    from .runs import load_vae
    progress = progress or no_progress
    vae, meta = load_vae(run)
    tc = meta.get("train_config") or {}
    run_dir = Path(run) if run and Path(run).is_dir() else None
    if cache_dir is None and run_dir is not None:
        cache_dir = run_dir / "data"
    trained_on = str(tc.get("data", "factors"))
    own = data == "factors" and not trained_on.startswith("random")
    if own:
        data = trained_on                   # the grid the run was trained on (its levels, types)
    ds = load_data(data, cache_dir, levels=tc.get("data_levels") if own else None,
                   types=tuple(tc.get("data_types") or VAE_TYPES) if own else VAE_TYPES,
                   progress=lambda f, m: progress(0.3 * f, m), cancel=cancel)
    curves = None
    if run_dir is not None and (run_dir / "curves.json").exists():
        curves = json.loads((run_dir / "curves.json").read_text())
    out = score_model(vae, ds, seed=seed, curves=curves, cancel=cancel,
                      progress=lambda f, m: progress(0.3 + 0.7 * f, m))
    out["step"] = int(meta.get("step", 0))
    out["variant"] = (meta.get("variant") or {}).get("name") or tc.get("variant")
    if run_dir is not None:
        (run_dir / "scores.json").write_text(json.dumps(out, indent=1) + "\n")
    return out


def record(run, results_dir, name: str | None = None, command: str = "", cache_dir=None,
           figures: bool = True) -> Path:
    """Copy a finished, scored run's config, scores and curves into results_dir/NAME.json,
    with its figures: NAME.png (curves), NAME_traverse.png (traversals of four grid images),
    NAME_heatmap.png (normalised variances). `sdfnet bench vae` builds the table from these;
    the weights stay in the run folder (only the shipped model's are kept in the project)."""
    run = Path(run)
    scores_path = run / "scores.json"
    if not scores_path.exists():
        raise FileNotFoundError(f"{run} has no scores.json: run `sdfnet vae score {run}` first")
    name = name or run.name
    results = Path(results_dir)
    results.mkdir(parents=True, exist_ok=True)
    curves = json.loads((run / "curves.json").read_text())
    config = json.loads((run / "config.json").read_text())
    entry = {"name": name, "config": config, "scores": json.loads(scores_path.read_text()),
             "curves": curves, "train_command": train_command(config, run),
             "score_command": command}
    entry["seconds"] = curves["seconds"][-1] if curves.get("seconds") else None
    entry["steps_per_second"] = (round(curves["step"][-1] / entry["seconds"], 3)
                                 if entry["seconds"] else None)
    out = results / f"{name}.json"
    out.write_text(json.dumps(entry) + "\n")
    if figures:
        from .figures import heatmap, plot_curves, traversal_figure
        plot_curves({name: curves}, results / f"{name}.png")
        scores = entry["scores"]
        heatmap(scores["normvar"], results / f"{name}_heatmap.png",
                title=f"{name}: FactorVAE {scores['factorvae']:.2f}, MIG {scores['mig']:.2f}")
        from .data import VAE_TYPES, load_data
        from .runs import load_vae
        vae, _ = load_vae(run)
        tc = entry["config"]
        data = load_data(tc["data"], cache_dir or run / "data", levels=tc.get("data_levels"),
                         types=tuple(tc.get("data_types") or VAE_TYPES), seed=tc["data_seed"])
        traversal_figure(vae, data.images[example_indices(data)],
                         results / f"{name}_traverse.png", labels=scores["labels"],
                         title=f"{name}: each latent from -2 to +2")
    return out


def train_command(cfg: dict, run) -> str:
    """The `sdfnet vae train` line that makes this run again (flags for what differs)."""
    from .train import TrainConfig
    default = TrainConfig().to_dict()
    flags = {"variant": "--variant", "data": "--data", "gamma": "--gamma", "beta": "--beta",
             "steps": "--steps", "batch": "--batch", "seed": "--seed", "lr": "--lr",
             "disc_lr": "--disc-lr"}
    parts = ["sdfnet vae train"]
    for key, flag in flags.items():
        if key in ("variant", "steps", "seed") or cfg.get(key) != default.get(key):
            if cfg.get(key) is not None:
                parts.append(f"{flag} {cfg[key]}")
    others = sorted(k for k in cfg if k not in flags and k not in ("log_every", "checkpoint_every",
                                                                   "threads")
                    and cfg[k] != default.get(k))
    if others:
        parts.append("--config CONFIG.json  # also: " + ", ".join(others))
    return " ".join(parts + [f"--out {Path(run).name}"])


def example_indices(data, count: int = 4) -> np.ndarray:
    """A few grid images that differ in every factor (the traversal figures' inputs)."""
    grid = data.grid
    if grid is None:
        return np.arange(min(count, len(data)))
    pick = np.array([[0, 1, 2, 1, 3], [1, 4, 5, 4, 11], [2, 7, 3, 2, 7], [3, 2, 6, 3, 2]])
    pick = np.minimum(pick[:count], np.array(grid.shape) - 1)
    return grid.index(pick)


def ship(run, path=None) -> Path:
    """Write a scored run's VAE as the shipped model (default sdfcore/vae/weights/), with the
    factor each latent follows (``labels``), its scores and its training command as metadata:
    the editor's Latent tab and `sdfnet vae score|traverse` without a RUN use it."""
    from .runs import DEFAULT_WEIGHTS, load_vae, save_vae
    run = Path(run)
    scores_path = run / "scores.json"
    if not scores_path.exists():
        raise FileNotFoundError(f"{run} has no scores.json: run `sdfnet vae score {run}` first")
    scores = json.loads(scores_path.read_text())
    vae, meta = load_vae(run)
    path = Path(path or DEFAULT_WEIGHTS)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_vae(vae, path, {
        "train_config": meta.get("train_config", {}), "step": meta.get("step", 0),
        "variant": meta.get("variant", {}), "labels": scores["labels"], "source_run": run.name,
        "scores": {k: scores.get(k) for k in ("factorvae", "mig", "recon_mse", "disc_acc_final")},
        "train_command": train_command(meta.get("train_config", {}), run)})
    return path
