"""`sdfnet render` and `sdfnet primitives`: thin wrappers over the core."""
from __future__ import annotations

import json
import sys
from pathlib import Path


def _triple(text: str) -> tuple[float, float, float]:
    try:
        parts = [float(v) for v in text.split(",")]
    except ValueError:
        parts = []
    if len(parts) != 3:
        import argparse
        raise argparse.ArgumentTypeError(f"expected three numbers like 5,5,-10, got '{text}'")
    return tuple(parts)


def _size(text: str) -> tuple[int, int]:
    import argparse
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH like 512x512, got '{text}'") from None
    if not (1 <= w <= 8192 and 1 <= h <= 8192):
        raise argparse.ArgumentTypeError(f"size {w}x{h} outside 1..8192")
    return w, h


def register(sub) -> None:
    p = sub.add_parser("render", help="render a scene CSV to PNG headlessly (EGL)",
                       description="Render one image (or all) of a scene CSV with the GLSL raymarcher.")
    p.add_argument("scene", help="scene CSV (the original SDFNet columns)")
    p.add_argument("-o", "--output", required=True,
                   help="PNG path; with --all, a folder that receives <filename>.png per image")
    p.add_argument("--size", type=_size, default=(512, 512), help="WxH (default 512x512)")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--image", help="which image of a multi-image CSV: filename or 0-based index")
    which.add_argument("--all", action="store_true", help="render every image in the CSV")
    p.add_argument("--camera", type=_triple, help="camera position x,y,z (default: the CSV's or 5,5,-10)")
    p.add_argument("--target", type=_triple, help="point the camera looks at (default 0,0,0)")
    p.add_argument("--fov", type=float, help="vertical field of view in degrees (default 60)")
    p.add_argument("--light", type=_triple, help="light direction (travel), default 0.5,-0.707,0.5")
    p.add_argument("--no-shadows", action="store_true", help="switch soft shadows off")
    p.add_argument("--no-ao", action="store_true", help="switch ambient occlusion off")
    p.add_argument("--original-look", action="store_true", help="Lambert only, like the original")
    p.add_argument("--steps", type=int, help="max march steps (default 225)")
    p.add_argument("--epsilon", type=float, help="hit epsilon, relative to ray distance (default 1e-4)")
    p.add_argument("--depth", help="also write depth along the camera axis: .npy (float32) or .png (16-bit, mm)")
    p.add_argument("--mask", help="also write the object mask: .png (0/255) or .npy (shape id per pixel, -1 = none)")
    p.add_argument("--legacy-subtract", action="store_true",
                   help="read operation 2 as the original's reversed subtract (shape minus everything before)")
    p.set_defaults(func=cmd_render)

    q = sub.add_parser("primitives", help="list the primitive table")
    q.add_argument("--json", action="store_true", help="machine-readable: index, name, slots, kind")
    q.set_defaults(func=cmd_primitives)


def _apply_options(scene, args):
    from .scene import Camera
    cam = scene.camera
    if args.camera or args.target or args.fov:
        scene.camera = Camera(position=args.camera or cam.position, target=args.target or cam.target,
                              fov_y=args.fov or cam.fov_y)
    if args.light:
        scene.light.direction = args.light
    st = scene.settings
    st.shadows = not args.no_shadows
    st.ambient_occlusion = not args.no_ao
    st.original_look = args.original_look
    if args.steps:
        st.max_steps = args.steps
    if args.epsilon:
        st.hit_epsilon = args.epsilon
    return scene


def _write_extra(path: str, array, kind: str) -> None:
    import numpy as np
    from .io_utils import atomic_path
    if path.endswith(".npy"):
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as f:
                np.save(f, array)
        return
    from PIL import Image
    if kind == "depth":
        img = Image.fromarray(np.clip(array * 1000.0, 0, 65535).astype(np.uint16))
    else:
        img = Image.fromarray((array >= 0).astype(np.uint8) * 255)
    with atomic_path(path) as tmp:
        img.save(tmp, format="PNG")


def cmd_render(args) -> int:
    from . import csvio
    from .render import default_renderer
    from .scene import SceneError
    w, h = args.size
    if args.all:
        scenes = csvio.read_scenes(args.scene, legacy_subtract=args.legacy_subtract)
        out = Path(args.output)
        out.mkdir(parents=True, exist_ok=True)
        jobs = [(out / (Path(name).stem + ".png"), sc) for name, sc in scenes.items()]
    else:
        sc = csvio.read_scene(args.scene, args.image, legacy_subtract=args.legacy_subtract)
        jobs = [(Path(args.output), sc)]
        if args.output.endswith("/") or Path(args.output).is_dir():
            raise SceneError(f"{args.output} is a folder; give a PNG path (or use --all)")
    renderer = default_renderer()
    for path, scene in jobs:
        res = renderer.render(_apply_options(scene, args), w, h)
        res.save(str(path))
        if args.depth and not args.all:
            _write_extra(args.depth, res.depth, "depth")
        if args.mask and not args.all:
            _write_extra(args.mask, res.shape_id, "mask")
    if renderer.error:
        print(f"warning: shader error, showing the last good program:\n{renderer.error}", file=sys.stderr)
    where = jobs[0][0] if len(jobs) == 1 else Path(args.output)
    print(f"rendered {len(jobs)} image(s) at {w}x{h} -> {where.resolve()}")
    return 0


def cmd_primitives(args) -> int:
    from .primitives import table_rows
    rows = table_rows()
    if args.json:
        json.dump(rows, sys.stdout, indent=1)
        sys.stdout.write("\n")
        return 0
    print(f"{'#':>3}  {'name':<18} {'kind':<9} {'set':<4} slots")
    for r in rows:
        slots = ", ".join(f"{s['slot']}={s['label']}" for s in r["slots"])
        print(f"{r['index']:>3}  {r['name']:<18} {r['kind']:<9} {'yes' if r['dataset'] else '':<4} {slots}")
    print(f"{len(rows)} primitives; 'set' marks the 17 shapes of the original dataset generator")
    return 0
