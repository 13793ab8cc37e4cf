"""`sdfnet vae train|score|traverse` and `sdfnet bench vae`: thin wrappers over sdfcore.vae."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

DATA_HELP = ("factors (the VAE's factor grid, 64x64, with the facing fix; default), "
             "factors-dark (without it), random / random-dark (the paper's random scenes), "
             "or a folder made by `sdfnet dataset --resolution 64`")


def register(sub) -> None:
    p = sub.add_parser("vae", help="FactorVAE on the generated shapes: train, score, traverse",
                       description="FactorVAE (Kim and Mnih 2018) and its baselines on images "
                                   "from the dataset generator; see docs/vae.md.")
    vsub = p.add_subparsers(dest="vae_action", metavar="ACTION")
    t = vsub.add_parser("train", help="train a FactorVAE or a baseline (resumable)")
    t.add_argument("--data", help=DATA_HELP)
    t.add_argument("--variant", choices=("all", "one", "beta", "vae"),
                   help="all: FactorVAE, every latent permuted; one: one latent permuted per "
                        "batch (paper 2); beta: beta-VAE (beta 4); vae: plain VAE (default all)")
    t.add_argument("--gamma", type=float, help="TC weight (default 35; all and one only)")
    t.add_argument("--beta", type=float, help="KL weight (default 1; beta: 4)")
    t.add_argument("--steps", type=int, help="training steps (default 3000)")
    t.add_argument("--batch", type=int, help="batch size (default 64)")
    t.add_argument("--seed", type=int, help="training seed (default 0)")
    t.add_argument("--lr", type=float, help="VAE learning rate (default 1e-4)")
    t.add_argument("--disc-lr", type=float, help="discriminator learning rate (default 1e-4)")
    t.add_argument("--config", help="JSON file of TrainConfig fields (flags override it)")
    t.add_argument("--threads", type=int, help="torch threads (default 1)")
    t.add_argument("--out", required=True, help="run folder (checkpoint, curves, model)")
    t.add_argument("--cache", help="folder of the rendered-image cache (default OUT/data); "
                                   "runs on the same data can share one")
    t.add_argument("--no-resume", action="store_true",
                   help="start over even if OUT has a checkpoint")
    t.set_defaults(func=_train)

    s = vsub.add_parser("score", help="FactorVAE metric, MIG and reconstruction error")
    s.add_argument("run", nargs="?", help="run folder or .safetensors (default: the shipped model)")
    s.add_argument("--data", default="factors",
                   help="factors data to score on (default: the grid the run trained on)")
    s.add_argument("--seed", type=int, default=0, help="seed of the votes and samples")
    s.add_argument("--cache", help="folder of the rendered-image cache (default RUN/data)")
    s.add_argument("--json", action="store_true", help="print the scores as JSON")
    s.add_argument("--record", metavar="DIR",
                   help="also copy the run's config, scores and curves into DIR (docs/vae/results)")
    s.add_argument("--name", help="with --record: the entry's name (default: the run folder's)")
    s.add_argument("--ship", nargs="?", const="", metavar="PATH",
                   help="also write the run's model with its latents' labels as the shipped "
                        "model (default sdfcore/vae/weights/factorvae.safetensors)")
    s.set_defaults(func=_score)

    r = vsub.add_parser("traverse", help="latent traversal figure (each latent -2 .. +2)")
    r.add_argument("run", nargs="?", help="run folder or .safetensors (default: the shipped model)")
    r.add_argument("--image", action="append",
                   help="input image(s) (resized to 64x64); default: 4 images of --data")
    r.add_argument("--data", default="factors", help=DATA_HELP)
    r.add_argument("--count", type=int, default=4, help="images from --data (default 4)")
    r.add_argument("--cache", help="folder of the rendered-image cache (default RUN/data)")
    r.add_argument("-o", "--output", required=True, help="PNG to write")
    r.set_defaults(func=_traverse)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])

    b = _bench_parsers(sub).add_parser(
        "vae", help="docs/vae.md's table and figures from docs/vae/results, plus throughput")
    b.add_argument("--results", default="docs/vae/results", help="recorded runs (JSON)")
    b.add_argument("--out", default="docs", help="folder of vae.md and vae/ figures")
    b.add_argument("--weights", help="model for the traversals and heat map (default: shipped)")
    b.add_argument("--no-throughput", action="store_true", help="skip the steps/s measurement")
    b.add_argument("--no-figures", action="store_true", help="only the table")
    b.add_argument("--cache", help="folder of the rendered-image cache (default: none, render)")
    b.set_defaults(func=_bench_vae)


def _bench_parsers(sub):
    """`sdfnet bench`'s sub-commands: the parser another module made, else a new one."""
    bench = sub.choices.get("bench")
    if bench is None:
        bench = sub.add_parser("bench", help="benchmarks")
        bench.set_defaults(func=lambda args: (bench.print_help(), 2)[1])
    for action in bench._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action
    return bench.add_subparsers(dest="bench_action", metavar="ACTION")


def _train(args) -> int:
    from ..jobs import Cancelled, TextProgress
    from .train import TrainConfig, train
    cfg = TrainConfig()
    if args.config:
        cfg = TrainConfig.from_dict(json.loads(Path(args.config).read_text()))
    for name in ("variant", "gamma", "beta", "steps", "batch", "seed", "lr", "disc_lr", "threads",
                 "data"):
        value = getattr(args, name)
        if value is not None:
            setattr(cfg, name, value)
    try:
        cfg.resolved_variant()
        res = train(cfg, args.out, progress=TextProgress("vae train"),
                    resume=not args.no_resume, cache_dir=args.cache)
    except ValueError as e:
        print(f"sdfnet vae train: {e}", file=sys.stderr)
        return 2
    except Cancelled:
        print("sdfnet vae train: stopped; the same command resumes", file=sys.stderr)
        return 130
    print(f"{args.out}: {res['steps']} steps in {res['seconds']:.0f} s "
          f"({res['steps_per_second']} steps/s, {res['images_per_second']} images/s); "
          f"recon {res['last'].get('recon', 0):.1f}, KL {res['last'].get('kl', 0):.1f}; "
          f"next: sdfnet vae score {args.out}")
    return 0


def _score(args) -> int:
    import torch

    from ..jobs import TextProgress
    from .score import record, score_run
    torch.set_num_threads(1)             # a shared machine: one core, as training uses
    try:
        res = score_run(args.run, data=args.data, seed=args.seed, cache_dir=args.cache,
                        progress=TextProgress("vae score"))
    except ValueError as e:
        print(f"sdfnet vae score: {e}", file=sys.stderr)
        return 2
    if args.record:
        if not args.run:
            print("sdfnet vae score: --record needs a run folder", file=sys.stderr)
            return 2
        path = record(args.run, args.record, name=args.name, cache_dir=args.cache,
                      command="sdfnet vae score " + " ".join(sys.argv[3:]))
        print(f"recorded {path}", file=sys.stderr)
    if args.ship is not None:
        if not args.run:
            print("sdfnet vae score: --ship needs a run folder", file=sys.stderr)
            return 2
        from .score import ship
        print(f"shipped {ship(args.run, args.ship or None)}", file=sys.stderr)
    if args.json:
        print(json.dumps(res, indent=1))
        return 0
    from .figures import latent_label
    print(f"FactorVAE score {res['factorvae']:.3f} (train votes {res['factorvae_train']:.3f})  "
          f"MIG {res['mig']:.3f}  recon MSE {res['recon_mse']:.4f} "
          f"({res['recon_nll']:.0f} nats/image)"
          + (f"  discriminator accuracy {res['disc_acc_final']:.3f}"
             if "disc_acc_final" in res else ""))
    print("MIG per factor: " + ", ".join(f"{k} {v:.2f}" for k, v in res["mig_per_factor"].items()))
    print("latents: " + ", ".join(f"z{j} {latent_label(res['labels'], j)}"
                                  for j in range(len(res["labels"]))))
    return 0


def _traverse(args) -> int:
    import numpy as np

    from .figures import traversal_figure
    from .runs import load_vae
    vae, meta = load_vae(args.run)
    labels = meta.get("labels")
    run = Path(args.run) if args.run else None
    if labels is None and run is not None and (run / "scores.json").exists():
        labels = json.loads((run / "scores.json").read_text()).get("labels")
    if args.image:
        from .data import load_image64
        images = np.stack([load_image64(p) for p in args.image])
    else:
        from .data import load_data
        cache = args.cache or (run / "data" if run is not None and run.is_dir() else None)
        ds = load_data(args.data, cache)
        ks = np.random.default_rng(0).choice(len(ds), args.count, replace=False)
        images = ds.images[np.sort(ks)]
    traversal_figure(vae, images, args.output, labels=labels,
                     title=f"{Path(args.run).name if args.run else 'shipped model'}: "
                           "each latent from -2 to +2")
    print(f"{args.output}: {len(images)} image(s) x {vae.cfg.latent} latents")
    return 0


def _bench_vae(args) -> int:
    from ..jobs import TextProgress
    from .bench import run_vae_bench
    run_vae_bench(results=args.results, out=args.out, weights=args.weights,
                  throughput=not args.no_throughput, figures=not args.no_figures,
                  cache_dir=args.cache, progress=TextProgress("bench vae"))
    return 0
