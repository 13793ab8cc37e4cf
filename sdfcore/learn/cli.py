"""`sdfnet train`, `sdfnet predict`, `sdfnet bench accuracy`: thin wrappers over sdfcore.learn."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser("train", help="train the image-to-scene CNN (resumable)")
    p.add_argument("--config", help="JSON file of TrainConfig fields (others keep defaults)")
    p.add_argument("--out", default="runs/train", help="run folder (data, checkpoint, curves)")
    p.add_argument("--weights", help="where to write the final safetensors "
                   "(default: OUT/sdfnet_cnn.safetensors)")
    p.add_argument("--seed", type=int, help="training seed (overrides the config)")
    p.add_argument("--steps", type=int, help="optimiser steps (overrides the config)")
    p.add_argument("--images", type=int, help="training images (overrides the config)")
    p.add_argument("--no-resume", action="store_true", help="start over even if OUT has a checkpoint")
    p.set_defaults(func=_train)

    p = sub.add_parser("predict", help="image -> scene CSV (explain the image by rendering, or "
                       "the CNN baseline)")
    p.add_argument("image")
    p.add_argument("-o", "--output", required=True, help="scene CSV to write")
    p.add_argument("--refine", type=float, default=2.0, metavar="SECONDS",
                   help="search / refinement budget in seconds (default 2; 0: proposals only)")
    p.add_argument("--method", choices=("explain", "cnn"), default="explain",
                   help="explain: decompose, propose, render and compare, keep the simplest "
                   "(default); cnn: the multi-slot CNN with soft-render refinement")
    p.add_argument("--max-shapes", type=int, default=None, help="keep at most K shapes")
    p.add_argument("--weights", help="safetensors file (default: the shipped model)")
    p.add_argument("--json", action="store_true", help="print the info as JSON")
    p.set_defaults(func=_predict)

    p = sub.add_parser("bench", help="benchmarks of the learned model")
    bsub = p.add_subparsers(dest="bench_action", metavar="ACTION")
    a = bsub.add_parser("accuracy", help="accuracy and time per stratum; table + chart")
    a.add_argument("--per-stratum", type=int, default=60, help="scenes per stratum")
    a.add_argument("--strata", default="all", help="comma-separated strata names or 'all'")
    a.add_argument("--budgets", default="0.5,2", help="refinement budgets in seconds")
    a.add_argument("--refine-scenes", type=int, default=12,
                   help="scenes per stratum that are refined / optimised (time-bound)")
    a.add_argument("--nerf-scenes", type=int, default=3, help="scenes for the NeRF baseline (0: skip)")
    a.add_argument("--out", default="docs", help="folder for accuracy.md, accuracy_chart.png, JSON")
    a.add_argument("--weights", help="safetensors file (default: the shipped model)")
    a.add_argument("--json", help="also write the raw results as JSON here")
    a.add_argument("--no-bottle", action="store_true", help="skip the paper-1 bottle baseline")
    a.add_argument("--explain-budgets", default="0,0.1,0.5,2,5",
                   help="budgets in seconds of the explain method (0: proposals only)")
    a.add_argument("--explain-scenes", type=int, default=24,
                   help="scenes per stratum for the explain rows (0: skip)")
    a.add_argument("--no-examples", action="store_true", help="skip the bundled examples")
    a.set_defaults(func=_bench_accuracy)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def _train(args) -> int:
    from ..jobs import TextProgress
    from .train import TrainConfig, load_config, train
    cfg = load_config(args.config) if args.config else TrainConfig()
    for name, value in (("seed", args.seed), ("steps", args.steps), ("train_images", args.images)):
        if value is not None:
            setattr(cfg, name, value)
    res = train(cfg, args.out, weights_path=args.weights, progress=TextProgress("train"),
                resume=not args.no_resume)
    print(f"weights: {res['weights']}  steps: {res['steps']}  validation loss: "
          f"{res['val_loss']:.4f}  time: {res['seconds']:.0f} s  curves: {Path(args.out) / 'losses.png'}")
    return 0


def tidy(scene):
    """The prediction as a person would write it: 4 decimals, degrees 3 (the dataset's rounding;
    it moves no surface by more than 5e-5 units), no -0 and no 1e-9 blend factors."""
    from dataclasses import replace

    from ..dataset.sampling import _r

    def r(values, nd=4):
        return tuple(_r(v, nd) for v in values)
    shapes = [s.copy(position=r(s.position), rotation=r(s.rotation, 3), dims=r(s.dims),
                     hsv=r(s.hsv), blend=_r(s.blend)) for s in scene.shapes]
    return replace(scene, shapes=shapes)


# --refine past an hour is a mistake, not a budget (inf never ended: issue 13 item 14); the
# editor's "until stopped" is its own mode with a Stop button
MAX_REFINE_SECONDS = 3600.0


def _check_predict_args(args) -> None:
    """Everything predict can refuse, refused before the image is read (issue 13 items 8, 14,
    16): the budget, the shape count, the weights file's header, the output path."""
    from ..outputs import check_output
    from ..scene import SceneError, check_value
    check_value(args.refine, 0.0, MAX_REFINE_SECONDS, "--refine (seconds)")
    if args.max_shapes is not None and args.max_shapes < 1:
        raise SceneError(f"--max-shapes {args.max_shapes}: keep at least 1 shape")
    if args.weights is not None:
        from .model_io import check_weights
        check_weights(args.weights)
    check_output(args.output, "-o", (".csv",))


def _predict(args) -> int:
    from ..csvio import write_scene
    from ..jobs import TextProgress, end_progress_lines
    from .image_input import ImageInputError
    from .predict import predict_image
    _check_predict_args(args)
    try:
        scene, info = predict_image(args.image, refine_seconds=args.refine, method=args.method,
                                    max_shapes=args.max_shapes, progress=TextProgress("predict"),
                                    weights=args.weights)
    except ImageInputError as e:
        end_progress_lines()
        print(f"sdfnet predict: {e}", file=sys.stderr)
        return 2
    if not scene.shapes:
        end_progress_lines()
        print(f"sdfnet predict: {info['message']}", file=sys.stderr)
        return 2
    write_scene(args.output, tidy(scene), filename=Path(args.image).name)
    if args.json:
        info = dict(info, process_seconds=_process_seconds())
        print(json.dumps({k: v for k, v in info.items() if k in
                          ("confidence", "low_confidence", "message", "advice", "shapes",
                           "timings", "segmentation", "refined", "method", "regions", "look",
                           "renders", "process_seconds")}, indent=1, default=str))
    else:
        t = info.get("timings", {}).get("total", math.nan)
        print(f"{args.output}: {len(scene.shapes)} shapes, confidence {info['confidence']:.2f}. "
              f"{info['message']} ({t:.2f} s in-process, {_process_seconds():.2f} s since the "
              "process started)")
    return 0


def _process_seconds() -> float:
    """Wall seconds since this process started (what a user waits for, imports included)."""
    import os
    with open(f"/proc/{os.getpid()}/stat") as f:
        start_ticks = int(f.read().rsplit(")", 1)[1].split()[19])
    with open("/proc/uptime") as f:
        uptime = float(f.read().split()[0])
    return uptime - start_ticks / os.sysconf("SC_CLK_TCK")


def _bench_accuracy(args) -> int:
    from ..jobs import TextProgress
    from .bench import run_accuracy_bench
    budgets = [float(b) for b in args.budgets.split(",") if b.strip()]
    strata = None if args.strata == "all" else [s.strip() for s in args.strata.split(",")]
    run_accuracy_bench(per_stratum=args.per_stratum, strata=strata, budgets=budgets,
                       refine_scenes=args.refine_scenes, nerf_scenes=args.nerf_scenes,
                       out_dir=args.out, weights=args.weights, progress=TextProgress("bench"),
                       json_path=args.json, bottle=not args.no_bottle,
                       explain_budgets=[float(b) for b in args.explain_budgets.split(",") if b.strip()],
                       explain_scenes=args.explain_scenes, examples=not args.no_examples)
    return 0
