"""`sdfnet train`: data from the dataset generator, Hungarian set loss, Adam, resumable.

A run writes into its output folder: ``data.npz`` (the framed training set, reused on resume),
``checkpoint.pt`` (model + optimiser + step, every ``checkpoint_every`` steps), ``losses.json``
and ``losses.png`` (the curves), and the final weights (safetensors, config as metadata).
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class TrainConfig:
    seed: int = 1
    data_seed: int = 1000
    train_images: int = 8000
    val_images: int = 256
    max_shapes: int = 4
    operations: tuple[int, ...] = (0, 1, 2)
    lighting: str = "original"
    steps: int = 3000
    batch: int = 64
    lr: float = 1e-3
    slots: int = 8
    width: int = 16
    hidden: int = 512
    input_size: int = 64
    extra_convs: int = 0
    threads: int = 2
    checkpoint_every: int = 200
    noise_prob: float = 0.3
    extra_data_seeds: tuple[int, ...] = ()   # more training images: `extra_images` per seed
    extra_images: int = 0
    # more sets, each {"seed", "images"} plus optional DatasetOptions overrides (e.g.
    # "max_shapes": 1) and "render_size" (full-frame pixels; default data.RENDER_SIZE)
    extra_sets: tuple[dict, ...] = ()
    render_size: int = 160                   # full frame of the main set and the seed sets
    shown_only: bool = False                 # targets: only shapes the image shows (data.shape_visibility)
    pos_target: str = "origin"               # "centroid": the position head predicts centroids
    permute_channels: bool = True
    # warm start: a safetensors file whose tensors of matching name and shape seed the model
    # (a fresh run only; a resumed run continues from its checkpoint)
    init_weights: str = ""
    warmup_frac: float = 0.05                # of `steps`: linear learning-rate warm-up
    log_every: int = 25
    extra: dict = field(default_factory=dict)

    def dataset_options(self, seed: int, **overrides):
        from ..dataset import DatasetOptions
        opts = {"max_shapes": self.max_shapes, "operations": tuple(self.operations),
                "lighting": self.lighting, **overrides}
        return DatasetOptions(seed=seed, **opts)


def load_config(path) -> TrainConfig:
    from ..scene import SceneError
    from .train_checks import load_config_data
    data = load_config_data(path)
    known = set(TrainConfig.__dataclass_fields__)
    unknown = set(data) - known
    if unknown:
        raise SceneError(f"{path}: unknown train config keys {sorted(unknown)}; known {sorted(known)}")
    for key in ("operations", "extra_data_seeds", "extra_sets"):
        if key in data:
            data[key] = tuple(data[key])
    for spec in data.get("extra_sets", ()):
        if not isinstance(spec, dict) or "seed" not in spec or "images" not in spec:
            raise SceneError(f"{path}: every extra_sets entry needs 'seed' and 'images': {spec!r}")
    return TrainConfig(**data)


def targets_for(scenes, types, seen=None, centroid: bool = False):
    from .encoding import scene_targets
    from .losses import pack_targets
    seen = seen if seen is not None else [None] * len(scenes)
    return [pack_targets(scene_targets(s, types, v, centroid)) for s, v in zip(scenes, seen)]


def _load_or_make_seen(out: Path, name: str, scenes, cancel) -> list:
    """Per-shape 'shown' flags of a cached part (data.shape_visibility), cached beside it."""
    path = out / name.replace("data", "seen", 1)
    counts = np.array([len(s.visible_shapes()) for s in scenes])
    if path.exists():
        z = np.load(path, allow_pickle=False)
        if np.array_equal(z["counts"], counts):
            return np.split(z["flags"], np.cumsum(counts)[:-1])
    from .data import shape_visibility
    seen = shape_visibility(scenes, cancel=cancel)
    np.savez(path, counts=counts, flags=np.concatenate(seen))
    return seen


def _load_or_make_data(cfg: TrainConfig, out: Path, progress, cancel, size: int | None = None):
    """(crops, descriptors, scenes, shown flags or None per scene): the extra sets, then the
    main set (its last val_images are validation), each cached in OUT as data_<seed>.npz /
    data.npz (and seen_*.npz). With `size`, crops are shrunk to size x size once here (what
    the net resamples them to anyway), not every batch."""
    specs = [(seed, cfg.extra_images, {}, cfg.render_size, f"data_{seed}.npz")
             for seed in cfg.extra_data_seeds]
    for spec in cfg.extra_sets:
        spec = dict(spec)
        seed, count = int(spec.pop("seed")), int(spec.pop("images"))
        render = int(spec.pop("render_size", cfg.render_size))
        specs.append((seed, count, spec, render, f"data_{seed}.npz"))
    specs.append((cfg.data_seed, cfg.train_images + cfg.val_images, {}, cfg.render_size,
                  "data.npz"))
    parts = []
    for seed, count, overrides, render, name in specs:
        crops, descs, scenes = _load_or_make_part(cfg, out, seed, count, overrides, render, name,
                                                  progress, cancel)
        seen = _load_or_make_seen(out, name, scenes, cancel) if cfg.shown_only else \
            [None] * len(scenes)
        parts.append((shrink(crops, size) if size else crops, descs, scenes, seen))
    return (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]),
            [s for p in parts for s in p[2]], [v for p in parts for v in p[3]])


def shrink(crops: np.ndarray, size: int, chunk: int = 1024) -> np.ndarray:
    """uint8 NxSxSx3 crops area-resampled to size x size (the model's own resampling)."""
    import torch
    import torch.nn.functional as F
    if crops.shape[1] == size:
        return crops
    out = np.empty((len(crops), size, size, 3), np.uint8)
    for s in range(0, len(crops), chunk):
        x = torch.from_numpy(crops[s:s + chunk]).permute(0, 3, 1, 2).float()
        x = F.interpolate(x, size=(size, size), mode="area")
        out[s:s + chunk] = x.round().clamp(0, 255).byte().permute(0, 2, 3, 1).numpy()
    return out


def _load_or_make_part(cfg: TrainConfig, out: Path, seed: int, count: int, overrides: dict,
                       render_size: int, name: str, progress, cancel):
    path = out / name
    opts = cfg.dataset_options(seed, **overrides)
    if path.exists():
        z = np.load(path, allow_pickle=False)
        cached_size = int(z["render_size"]) if "render_size" in z.files else 160
        if z["options"].item() == json.dumps(opts.to_dict(), sort_keys=True) and \
                len(z["crops"]) == count and cached_size == render_size:
            from ..dataset import sample_scene
            scenes = [sample_scene(opts.replace(size=int(z["indices"].max()) + 1), int(k))
                      for k in z["indices"]]
            return z["crops"], z["descriptors"], scenes
    from .data import make_set
    s = make_set(opts, count, progress=progress, cancel=cancel, render_size=render_size)
    np.savez(path, crops=s["crops"], descriptors=s["descriptors"], indices=s["indices"],
             options=np.array(json.dumps(opts.to_dict(), sort_keys=True)),
             render_size=np.array(render_size))
    return s["crops"], s["descriptors"], s["scenes"]


def batch_tensors(crops, descs, idx, rng=None, noise_prob=0.0, size=64):
    import torch
    import torch.nn.functional as F
    x = torch.from_numpy(crops[idx]).permute(0, 3, 1, 2).float() / 255.0
    if x.shape[-1] != size:
        x = F.interpolate(x, size=(size, size), mode="area")
    if rng is not None and noise_prob > 0:
        noisy = torch.from_numpy(rng.random(len(idx)) < noise_prob)
        sigma = torch.from_numpy(rng.uniform(0.0, 0.06, len(idx))).float()
        x = torch.where(noisy[:, None, None, None],
                        (x + torch.randn_like(x) * sigma[:, None, None, None]).clamp(0, 1), x)
    return x, torch.from_numpy(descs[idx]).float()


def permute_channels(x, targets, rng):
    """Swap colour channels of half the batch and of their colour labels (hues are uniform,
    so this is the same distribution; shapes must then be recognised by form, not colour)."""
    import itertools
    perms = list(itertools.permutations(range(3)))
    x = x.clone()
    out = []
    for b, t in enumerate(targets):
        perm = perms[int(rng.integers(len(perms)))] if rng.random() < 0.5 else (0, 1, 2)
        if perm != (0, 1, 2) and t["n"]:
            x[b] = x[b, list(perm)]
            t = dict(t, rgb=t["rgb"][:, list(perm)])
        out.append(t)
    return x, out


def evaluate_loss(model, crops, descs, targets, idx, types):
    import torch
    from .losses import set_loss
    model.eval()
    totals = []
    with torch.no_grad():
        for s in range(0, len(idx), 128):
            part = idx[s:s + 128]
            x, d = batch_tensors(crops, descs, part, size=model.cfg.input_size)
            loss, rep = set_loss(model.split(model(x, d)), [targets[i] for i in part], types)
            totals.append(rep["total"] * len(part))
    model.train()
    return float(np.sum(totals) / len(idx))


def plot_losses(history: list[dict], path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from ..io_utils import atomic_path
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    steps = [h["step"] for h in history if "total" in h]
    for key in ("total", "type", "pos", "rot", "dims", "exist", "rgb", "op"):
        vals = [h.get(key, np.nan) for h in history if "total" in h]
        ax[0].plot(steps, vals, label=key, lw=1)
    ax[0].set_yscale("log")
    ax[0].set_xlabel("step")
    ax[0].legend(fontsize=7)
    ax[0].set_title("training loss parts")
    val = [(h["step"], h["val"]) for h in history if "val" in h]
    if val:
        ax[1].plot(*zip(*val), "o-")
    ax[1].set_title("validation loss")
    ax[1].set_xlabel("step")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=90)
    plt.close(fig)


def warm_start(model, path) -> int:
    """Copy the tensors of `path` whose name and shape match `model`'s; returns how many.
    The first linear layer after a larger input (a larger final feature map) is resampled
    (``_resample_linear``); any other layer whose shape changed keeps its fresh
    initialisation."""
    from safetensors.torch import load_file
    state = load_file(str(path))
    own = model.state_dict()
    match = {k: v for k, v in state.items() if k in own and own[k].shape == v.shape}
    if not match:
        raise ValueError(f"init_weights {path}: no tensor matches the model")
    key = "mlp.1.weight"
    if key in state and key in own and key not in match:
        grown = _resample_linear(state[key], own[key].shape, model.features[-1][0].out_channels)
        if grown is not None:
            match[key] = grown
    own.update(match)
    model.load_state_dict(own)
    return len(match)


def _resample_linear(w, shape, channels):
    """A (hidden, C*s*s) weight for a C x s' x s' feature map, from one for s x s: the old
    weight composed with area resampling from s' x s' to s x s, so on a feature map that is
    the s x s one enlarged the layer computes what it did before."""
    import torch
    if w.shape[0] != shape[0]:
        return None
    s_old = int(round((w.shape[1] / channels) ** 0.5))
    s_new = int(round((shape[1] / channels) ** 0.5))
    if s_old * s_old * channels != w.shape[1] or s_new * s_new * channels != shape[1]:
        return None
    a = torch.zeros(s_old, s_new)       # area weights: old cell i covers [i, i+1) * s_new/s_old
    step = s_new / s_old
    for i in range(s_old):
        for j in range(s_new):
            a[i, j] = max(0.0, min(i * step + step, j + 1) - max(i * step, j)) / step
    old = w.reshape(shape[0], channels, s_old, s_old)
    new = torch.einsum("hcab,ai,bj->hcij", old, a, a)
    return new.reshape(shape).contiguous()


def train(cfg: TrainConfig, out_dir, weights_path=None, progress=None, cancel=None,
          resume: bool = True) -> dict:
    """Train (or resume) and write the weights; returns a summary dict."""
    import torch
    from .. import primitives as prims
    from ..jobs import check, no_progress
    from .cnn import ModelConfig, SlotCNN
    from .losses import set_loss
    from ..scene import SceneError
    from .train_checks import check_config, data_error
    check_config(cfg)                   # before the run folder is touched
    progress = progress or no_progress
    torch.set_num_threads(max(1, min(cfg.threads, 2)))
    from .model_io import save_model
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(json.dumps(asdict(cfg), indent=1))
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    types = tuple(prims.DATASET_SHAPES)
    if cfg.pos_target not in ("origin", "centroid"):
        raise ValueError(f"pos_target must be 'origin' or 'centroid', not {cfg.pos_target!r}")
    progress(0.0, "rendering training data")
    import zipfile
    try:
        crops, descs, scenes, seen = _load_or_make_data(
            cfg, out, lambda f, m: progress(0.2 * f, m), cancel, size=cfg.input_size)
    except SceneError:
        raise
    except (zipfile.BadZipFile, EOFError, KeyError, ValueError) as e:
        raise data_error(out, e) from None
    targets = targets_for(scenes, types, seen, centroid=cfg.pos_target == "centroid")
    n_val = cfg.val_images
    val_idx = np.arange(len(crops) - n_val, len(crops))
    train_idx = np.arange(len(crops) - n_val)
    model = SlotCNN(ModelConfig(types=types, slots=cfg.slots, width=cfg.width, hidden=cfg.hidden,
                                 input_size=cfg.input_size, extra_convs=cfg.extra_convs,
                                 pos_target=cfg.pos_target))
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=1e-4)
    # warm-up then cosine, as a function of the step so a resumed run may extend `steps`
    warm = max(1, int(cfg.steps * cfg.warmup_frac))
    # a Python float: a numpy one would put numpy scalars in the optimiser's checkpointed state
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: float(min(1.0, (s + 1) / warm) * (
        0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * min(1.0, s / max(cfg.steps, 1)))))))
    step, history, best_val = 0, [], float("inf")
    ckpt = out / "checkpoint.pt"
    if cfg.init_weights and not (resume and ckpt.exists()):
        warm_start(model, cfg.init_weights)
    if resume and ckpt.exists():
        try:
            state = torch.load(ckpt, weights_only=True)
        except Exception as e:  # noqa: BLE001 - pickle-only content: never executed
            raise ValueError(f"{ckpt} cannot be resumed safely (it holds more than tensors and "
                             f"numbers: {type(e).__name__}); start over with --no-resume") from e
        if state.get("types") == list(types):
            model.load_state_dict(state["model"])
            opt.load_state_dict(state["opt"])
            sched.load_state_dict(state["sched"])
            step, history = state["step"], state["history"]
            best_val = min([h["val"] for h in history if "val" in h] + [float("inf")])
            rng = np.random.default_rng([cfg.seed, step])
    model.train()
    t0 = time.time()
    while step < cfg.steps:
        check(cancel)
        idx = rng.choice(train_idx, cfg.batch, replace=False)
        x, d = batch_tensors(crops, descs, idx, rng, cfg.noise_prob, model.cfg.input_size)
        tg = [targets[i] for i in idx]
        if cfg.permute_channels:
            x, tg = permute_channels(x, tg, rng)
        loss, rep = set_loss(model.split(model(x, d)), tg, types)
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 5.0)
        opt.step()
        sched.step()
        step += 1
        if step % cfg.log_every == 0:
            history.append({"step": step, **rep})
            progress(0.2 + 0.8 * step / cfg.steps, f"step {step} loss {rep['total']:.3f}")
        if step % cfg.checkpoint_every == 0 or step == cfg.steps:
            history.append({"step": step, "val": evaluate_loss(model, crops, descs, targets,
                                                               val_idx, types)})
            torch.save({"model": model.state_dict(), "opt": opt.state_dict(),
                        "sched": sched.state_dict(), "step": step, "history": history,
                        "types": list(types)}, ckpt)
            (out / "losses.json").write_text(json.dumps(history))
            plot_losses(history, out / "losses.png")
            # the weights file always holds the best validation loss so far (early stopping):
            # a long run can be stopped and still ship, and overfitting never reaches the file
            val = history[-1]["val"]
            if val < best_val:
                best_val = val
                save_model(model, weights_path or out / "sdfnet_cnn.safetensors",
                           {"train_config": asdict(cfg), "step": step, "val_loss": val})
            model.train()
    model.eval()
    weights = Path(weights_path) if weights_path else out / "sdfnet_cnn.safetensors"
    if not weights.exists():
        save_model(model, weights, {"train_config": asdict(cfg), "step": step,
                                    "val_loss": history[-1].get("val")})
    progress(1.0, "done")
    return {"weights": str(weights), "steps": step, "seconds": time.time() - t0,
            "val_loss": best_val, "history": history}
