"""Train a FactorVAE (or a baseline) into a run folder: resumable, checkpointed, cancellable.

One step (Kim and Mnih, Algorithm 2): a batch x1 through the VAE, loss = reconstruction +
beta KL + gamma TC-estimate (D on x1's sampled codes), one Adam step of the VAE; then a second
batch x2's sampled codes, permuted (``all`` or ``one``), against x1's codes for one Adam step
of the discriminator. Baselines (gamma 0) skip the discriminator and the second batch.

Everything random comes from the seed: batch indices and permutations from one
torch.Generator, the reparameterisation noise and initial weights from torch's global RNG;
both states go into each checkpoint, so an interrupted run resumed gives the run it would
have been (to float rounding of the same kernels).
"""
from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

from ..jobs import Cancelled, check, no_progress
from .runs import CHECKPOINT, MODEL

CURVES = ("step", "loss", "recon", "kl", "tc", "disc_loss", "disc_acc", "seconds", "cpu_seconds")
# fields that may differ between a run and its resumption
RESUMABLE = ("steps", "log_every", "checkpoint_every", "threads")


@dataclass
class TrainConfig:
    variant: str = "all"                 # all | one | beta | vae
    beta: float | None = None            # None: the variant's (1, or 4 for beta)
    gamma: float | None = None           # None: the variant's (35 for all / one, else 0)
    steps: int = 3000
    batch: int = 64
    seed: int = 0
    data: str = "factors"                # a spec of sdfcore.vae.data or a dataset folder
    data_seed: int = 0                   # the random specs' dataset seed (shared by all runs)
    data_levels: list | None = None      # factors: levels of hue, size, position, rotation
    data_types: list | None = None       # factors: primitive indices (default VAE_TYPES)
    lr: float = 1e-4                     # Kim and Mnih: Adam 1e-4, (0.9, 0.999) for the VAE
    betas: tuple = (0.9, 0.999)
    disc_lr: float = 1e-4                # and 1e-4, (0.5, 0.9) for the discriminator
    disc_betas: tuple = (0.5, 0.9)
    model: dict = field(default_factory=dict)   # ModelConfig fields that differ
    log_every: int = 10
    checkpoint_every: int = 250
    threads: int = 1

    def to_dict(self) -> dict:
        d = asdict(self)
        d["betas"], d["disc_betas"] = list(self.betas), list(self.disc_betas)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "TrainConfig":
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"unknown VAE training option(s): {', '.join(unknown)}")
        return cls(**d)

    def resolved_variant(self):
        from .losses import variant
        return variant(self.variant, self.beta, self.gamma)


def _compatible(a: dict, b: dict) -> list[str]:
    return sorted(k for k in set(a) | set(b) if k not in RESUMABLE and a.get(k) != b.get(k))


def train(cfg: TrainConfig, run_dir, progress=None, cancel=None, resume: bool = True,
          data=None, cache_dir=None, figures: bool = True) -> dict:
    """Train into run_dir; returns a summary (steps, seconds, steps/s, last curve values).

    A cancelled run writes its checkpoint before raising ``Cancelled``: the same call resumes.
    `data` (an ImageSet) skips loading, for tests and callers that hold the images already;
    `cache_dir` (default RUN/data) is where rendered images are cached: runs may share one.
    Times are kept twice: wall seconds and this process's CPU seconds (on a shared machine
    the wall clock also counts other people's work).
    """
    import torch

    from .data import VAE_TYPES, load_data
    from .losses import discriminator_loss, kl_divergence, permute_dims, reconstruction, tc_estimate
    from .model import VAE, Discriminator, ModelConfig
    progress = progress or no_progress
    run = Path(run_dir)
    run.mkdir(parents=True, exist_ok=True)
    v = cfg.resolved_variant()
    torch.set_num_threads(max(1, cfg.threads))
    mcfg = ModelConfig.from_dict(cfg.model)
    if data is None:
        progress(0.0, "preparing the images")
        data = load_data(cfg.data, cache_dir or run / "data", seed=cfg.data_seed, cancel=cancel,
                         levels=cfg.data_levels,
                         types=tuple(cfg.data_types) if cfg.data_types else VAE_TYPES,
                         progress=lambda f, m: progress(0.02 * f, m))
    torch.manual_seed(cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)
    vae = VAE(mcfg)
    disc = Discriminator(mcfg) if v.adversarial else None
    opt_v = torch.optim.Adam(vae.parameters(), cfg.lr, betas=tuple(cfg.betas))
    opt_d = (torch.optim.Adam(disc.parameters(), cfg.disc_lr, betas=tuple(cfg.disc_betas))
             if disc is not None else None)
    step, seconds, cpu = 0, 0.0, 0.0
    curves = {k: [] for k in CURVES}
    ck_path = run / CHECKPOINT
    if resume and ck_path.exists():
        from .runs import read_checkpoint
        ck = read_checkpoint(ck_path)
        diff = _compatible(json.loads(ck["config"]), cfg.to_dict())
        if diff:
            raise ValueError(f"{run} holds a run with other settings (differs in: "
                             f"{', '.join(diff)}); choose another --out or pass --no-resume")
        vae.load_state_dict(ck["vae"])
        opt_v.load_state_dict(ck["opt_vae"])
        if disc is not None:
            disc.load_state_dict(ck["disc"])
            opt_d.load_state_dict(ck["opt_disc"])
        torch.set_rng_state(ck["torch_rng"])
        gen.set_state(ck["batch_rng"])
        step, seconds = int(ck["step"]), float(ck["seconds"])
        cpu = float(ck.get("cpu_seconds", 0.0))
        curves = {k: list(ck["curves"].get(k, [])) for k in CURVES}
    (run / "config.json").write_text(json.dumps(cfg.to_dict(), indent=1) + "\n")

    def save_checkpoint():
        from ..io_utils import atomic_path
        state = {"config": json.dumps(cfg.to_dict()), "step": step, "seconds": seconds,
                 "cpu_seconds": cpu,
                 "vae": vae.state_dict(), "opt_vae": opt_v.state_dict(),
                 "torch_rng": torch.get_rng_state(), "batch_rng": gen.get_state(),
                 "curves": curves}
        if disc is not None:
            state["disc"], state["opt_disc"] = disc.state_dict(), opt_d.state_dict()
        with atomic_path(ck_path) as tmp:
            torch.save(state, str(tmp))

    n = len(data)
    sums = dict.fromkeys(("loss", "recon", "kl", "tc", "disc_loss", "disc_acc"), 0.0)
    count = 0
    vae.train()
    started, cpu_started = time.perf_counter(), time.process_time()
    session_start, session_steps = started, 0
    try:
        while step < cfg.steps:
            check(cancel)
            x = data.batch(torch.randint(n, (cfg.batch,), generator=gen).numpy())
            logits, mu, logvar, z = vae(x)
            rec = reconstruction(logits, x, mcfg.likelihood)
            kl = kl_divergence(mu, logvar)
            loss = rec + v.beta * kl
            tc = torch.zeros(())
            if disc is not None:
                tc = tc_estimate(disc(z))
                loss = loss + v.gamma * tc
            opt_v.zero_grad(set_to_none=True)
            loss.backward()
            opt_v.step()
            d_loss = d_acc = torch.zeros(())
            if disc is not None:
                x2 = data.batch(torch.randint(n, (cfg.batch,), generator=gen).numpy())
                with torch.no_grad():
                    z2 = vae(x2)[3]
                z_perm, _ = permute_dims(z2, v.permute, gen)
                d_loss, d_acc = discriminator_loss(disc(z.detach()), disc(z_perm))
                opt_d.zero_grad(set_to_none=True)
                d_loss.backward()
                opt_d.step()
            step += 1
            session_steps += 1
            for k, val in (("loss", loss), ("recon", rec), ("kl", kl), ("tc", tc),
                           ("disc_loss", d_loss), ("disc_acc", d_acc)):
                sums[k] += float(val.detach())
            count += 1
            now = time.perf_counter()
            if step % cfg.log_every == 0 or step == cfg.steps:
                seconds += now - started
                cpu += time.process_time() - cpu_started
                started, cpu_started = now, time.process_time()
                curves["step"].append(step)
                curves["seconds"].append(round(seconds, 2))
                curves["cpu_seconds"].append(round(cpu, 2))
                for k in sums:
                    curves[k].append(round(sums[k] / count, 5))
                    sums[k] = 0.0
                count = 0
                rate = session_steps / max(now - session_start, 1e-9)
                progress(0.02 + 0.98 * step / cfg.steps,
                         f"step {step}/{cfg.steps} recon {curves['recon'][-1]:.1f} "
                         f"{rate:.2f} steps/s")
            if step % cfg.checkpoint_every == 0:
                save_checkpoint()
    except (Cancelled, KeyboardInterrupt):
        seconds += time.perf_counter() - started
        cpu += time.process_time() - cpu_started
        save_checkpoint()
        raise
    seconds += time.perf_counter() - started
    cpu += time.process_time() - cpu_started
    rate = session_steps / max(time.perf_counter() - session_start, 1e-9)
    save_checkpoint()
    from .runs import save_vae
    save_vae(vae, run / MODEL, {"train_config": cfg.to_dict(), "step": step,
                                "variant": asdict(v)})
    (run / "curves.json").write_text(json.dumps(curves) + "\n")
    if figures:
        from .figures import plot_curves
        plot_curves({run.name: curves}, run / "curves.png")
    progress(1.0, "done")
    return {"run": str(run), "steps": step, "seconds": round(seconds, 1),
            "cpu_seconds": round(cpu, 1),
            "steps_per_second": round(step / seconds, 3) if seconds else None,
            "session_steps_per_second": round(rate, 3),
            "images_per_second": round(step * cfg.batch * (2 if disc is not None else 1)
                                       / seconds, 1) if seconds else None,
            "last": {k: curves[k][-1] for k in CURVES if curves[k]}}
