"""`sdfnet dataset`: generate (or resume) a dataset folder; thin over sdfcore.dataset."""
from __future__ import annotations

import argparse
import sys


def _pair(parts: list[str], cast, expected: str, text: str):
    """Two values, or one standing for both; `expected` says the form in the error."""
    try:
        values = [cast(v) for v in parts]
    except ValueError:
        values = []
    if len(values) == 1:
        values = values * 2
    if len(values) != 2:
        raise argparse.ArgumentTypeError(f"expected {expected}, got '{text}'")
    return values[0], values[1]


def _resolution(text: str) -> tuple[int, int]:
    return _pair(text.lower().split("x"), int, "N or WxH like 128 or 128x96", text)


def _int_list(text: str) -> tuple[int, ...]:
    from .. import primitives as prims
    out = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        if part.lstrip("-").isdigit():
            out.append(int(part))
        elif part.lower() in prims.BY_NAME:
            out.append(prims.BY_NAME[part.lower()].index)
        elif part.lower() in OP_WORDS:
            out.append(OP_WORDS[part.lower()])
        else:
            raise argparse.ArgumentTypeError(f"'{part}' is neither an index nor a known name")
    return tuple(out)


OP_WORDS = {"union": 0, "intersect": 1, "subtract": 2}


def _range(text: str) -> tuple[float, float]:
    return _pair(text.split(","), float, "LO,HI (or one value)", text)


def register(sub) -> None:
    p = sub.add_parser(
        "dataset", help="generate a labelled dataset of random CSG scenes (paper 2's tool)",
        description="Render random CSG scenes and label every shape: OUT/images/shape_<k>.png, "
                    "dataset.csv (Table 1 columns + blend [+ camera]), random_seed.txt and "
                    "manifest.json. Rerunning the same command resumes an interrupted run.")
    p.add_argument("--out", required=True, help="output folder (created; resumed if it exists)")
    p.add_argument("--preset", choices=("random", "bottles", "factors"), default="random",
                   help="random (paper 2), bottles (paper 1's three-part bottles), factors "
                        "(one primitive on a discrete factor grid, for FactorVAE)")
    p.add_argument("--size", type=int, help="number of images (default 1000; bottles 400; "
                                            "factors: the whole grid)")
    p.add_argument("--max-shapes", type=int, help="most shapes per image (default 4)")
    p.add_argument("--fixed-count", action="store_true",
                   help="every image has exactly --max-shapes shapes (default: 1..max)")
    p.add_argument("--no-orientation", action="store_true", help="all rotations 0")
    p.add_argument("--no-position", action="store_true", help="all shapes centred at the origin")
    p.add_argument("--vary-camera", action="store_true",
                   help="camera at a random point of a sphere around the origin, looking at it")
    p.add_argument("--camera-distance", type=float, help="camera distance (default 12.25)")
    p.add_argument("--fov", type=float, help="vertical field of view in degrees (default 60)")
    p.add_argument("--resolution", type=_resolution, help="N or WxH (default 128)")
    p.add_argument("--shapes", type=_int_list,
                   help="shape indices or names to include, comma-separated "
                        "(default: the 17 dataset shapes; see `sdfnet primitives`)")
    p.add_argument("--operations", type=_int_list,
                   help="operations for shapes after the first: union,intersect,subtract or 0,1,2")
    p.add_argument("--seed", type=int, help="random seed (default: a random one, written out)")
    p.add_argument("--blend", type=_range, help="blend factor range LO,HI (default 0: hard CSG)")
    p.add_argument("--blend-probability", type=float,
                   help="fraction of shapes that get a blend from --blend (default 1)")
    p.add_argument("--hue", type=_range, help="hue range (default 0,1)")
    p.add_argument("--saturation", type=_range, help="saturation range (default 1)")
    p.add_argument("--value", type=_range, help="value range (default 1)")
    p.add_argument("--lighting", choices=("original", "soft", "full"),
                   help="original: Lambert only (default); soft: + sky light and highlight; "
                        "full: + soft shadows and ambient occlusion")
    p.add_argument("--vary-light", action="store_true", help="random light direction from above")
    p.add_argument("--face-shapes", action="store_true",
                   help="aim the camera at the shapes and shine the light from the camera "
                        "(paper 2's fix for dark images; with --hue LO,HI the other one; "
                        "factors preset: aimed at the grid's centre)")
    p.add_argument("--factor-levels", type=_int_list,
                   help="factors preset: levels of hue,size,position,rotation (default 10,8,6,15)")
    p.add_argument("--masks", action="store_true",
                   help="also write masks/shape_<k>.png (shape index + 1, 0 = background)")
    p.add_argument("--png-compression", type=int, help="zlib level 0..9 (default 1)")
    p.add_argument("--shard", help="render only part i of n (e.g. 0/4); parts are disjoint, "
                                   "their union is the whole dataset")
    p.add_argument("--ray", metavar="ADDRESS",
                   help="run the shards as tasks on a Ray cluster ('auto', 'local' or host:port); "
                        "needs `pip install sdfnet[cluster]` and OUT on a shared filesystem")
    p.add_argument("--shards", type=int, help="with --ray: number of shards (default: 2 per CPU)")
    p.add_argument("--workers", type=int, default=2, help="PNG encoding threads (default 2)")
    p.set_defaults(func=cmd_dataset)


def options_from_args(args):
    from .options import preset_options
    o: dict = {}
    if args.size is not None:
        o["size"] = args.size
    if args.max_shapes is not None:
        o["max_shapes"] = args.max_shapes
    if args.fixed_count:
        o["randomize_count"] = False
    if args.no_orientation:
        o["vary_orientation"] = False
    if args.no_position:
        o["vary_position"] = False
    if args.vary_camera:
        o["vary_camera"] = True
    for name, key in (("camera_distance", "camera_distance"), ("fov", "fov"),
                      ("resolution", "resolution"), ("shapes", "shapes"),
                      ("operations", "operations"), ("seed", "seed"), ("blend", "blend_range"),
                      ("blend_probability", "blend_probability"), ("hue", "hue_range"),
                      ("saturation", "sat_range"), ("value", "val_range"),
                      ("lighting", "lighting"), ("factor_levels", "factor_levels"),
                      ("png_compression", "png_compression")):
        v = getattr(args, name)
        if v is not None:
            o[key] = v
    if args.vary_light:
        o["vary_light"] = True
    if args.face_shapes:
        o["face_shapes"] = True
    if args.masks:
        o["masks"] = True
    return preset_options(args.preset, **o)


def cmd_dataset(args) -> int:
    from ..jobs import Cancelled, TextProgress
    from .generator import DatasetError, generate
    try:
        options = options_from_args(args).validate()
        if args.ray:
            from .cluster import generate_on_ray
            manifest = generate_on_ray(options, args.out, address=args.ray, shards=args.shards,
                                       progress=TextProgress("dataset"))
        else:
            manifest = generate(options, args.out, shard=args.shard, workers=args.workers,
                                progress=TextProgress("dataset"))
    except (ValueError, DatasetError) as e:
        print(f"sdfnet dataset: {e}", file=sys.stderr)
        return 2
    except Cancelled:
        print("sdfnet dataset: cancelled; run the same command again to resume", file=sys.stderr)
        return 130
    if manifest.get("complete"):
        print(f"{args.out}: {manifest['counts']['images']} images, "
              f"{manifest['counts']['rows']} shape rows, seed {manifest['options']['seed']}")
    else:
        print(f"{args.out}: shard {args.shard} done; the dataset completes when every shard has run")
    return 0
