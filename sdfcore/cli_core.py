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
                   help="image path, .png, .jpg, .bmp or .tif (written in that format); with "
                        "--all, a folder that receives <filename>.png per image, the CSV's "
                        "folders kept")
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
    """The command line's camera, light and settings over the CSV's, then every value checked
    by the one rule the CSV and the editor use (Scene.validate): a NaN, a zero light, a field
    of view of 0 or a camera on its target are refused with their name, not rendered."""
    from .scene import Camera
    cam = scene.camera
    if args.camera is not None or args.target is not None or args.fov is not None:
        scene.camera = Camera(position=args.camera if args.camera is not None else cam.position,
                              target=args.target if args.target is not None else cam.target,
                              fov_y=args.fov if args.fov is not None else cam.fov_y)
    if args.light is not None:
        scene.light.direction = args.light
    st = scene.settings
    st.shadows = not args.no_shadows
    st.ambient_occlusion = not args.no_ao
    st.original_look = args.original_look
    if args.steps is not None:
        st.max_steps = args.steps
    if args.epsilon is not None:
        st.hit_epsilon = args.epsilon
    return scene.validate()


EXTRA_SUFFIXES = {"depth": (".npy", ".png"), "mask": (".png", ".npy")}


def _write_extra(path: str, array, kind: str) -> None:
    import numpy as np
    from .io_utils import atomic_path
    if path.lower().endswith(".npy"):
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


def _check_outputs(args) -> str | None:
    """Every output path checked before any work (issue 13 items 12, 16); the colour's format."""
    from .outputs import check_future_folder, check_output, image_format
    from .scene import SceneError
    if args.all:
        if args.depth or args.mask:
            raise SceneError("--depth and --mask name one file; they cannot go with --all")
        check_future_folder(args.output, "output")     # made at the first image
        return "PNG"
    for opt in ("depth", "mask"):
        if getattr(args, opt):
            check_output(getattr(args, opt), f"--{opt}", EXTRA_SUFFIXES[opt])
    paths = [p for p in (args.output, args.depth, args.mask) if p]
    if len({str(Path(p).resolve()) for p in paths}) < len(paths):
        raise SceneError("-o, --depth and --mask must name different files")
    return image_format(args.output, "-o")


def _jobs(args):
    """(output path, scene) pairs, lazily: --all streams the file, so a big CSV is never held
    whole (issue 13 item 2); names and every row are checked before the first render."""
    from . import csvio
    from .deferred_codegen import DEFERRED_MAX_SHAPES, check_render_size
    from .outputs import image_outputs
    if not args.all:
        scene = csvio.read_scene(args.scene, args.image, legacy_subtract=args.legacy_subtract,
                                 max_rows=DEFERRED_MAX_SHAPES)
        check_render_size(scene)
        return [scene.name], iter([(Path(args.output), scene)])
    counts = csvio.scan(args.scene, legacy_subtract=args.legacy_subtract,
                        max_rows=DEFERRED_MAX_SHAPES)
    paths = image_outputs(counts, args.output)
    streamed = csvio.iter_scenes(args.scene, counts, legacy_subtract=args.legacy_subtract)
    return list(counts), ((paths[name], scene) for name, scene in streamed)


def cmd_render(args) -> int:
    from .deferred_codegen import check_render_size
    from .io_utils import save_png
    from .render import default_renderer
    w, h = args.size
    fmt = _check_outputs(args)
    names, jobs = _jobs(args)
    renderer = None
    for path, scene in jobs:
        scene = _apply_options(scene, args)
        check_render_size(scene)
        renderer = renderer or default_renderer()
        res = renderer.render(scene, w, h)
        path.parent.mkdir(parents=True, exist_ok=True)
        save_png(path, res.colour, fmt)
        if args.depth:
            _write_extra(args.depth, res.depth, "depth")
        if args.mask:
            _write_extra(args.mask, res.shape_id, "mask")
    if renderer is not None and renderer.error:
        print(f"warning: shader error, showing the last good program:\n{renderer.error}", file=sys.stderr)
    where = Path(args.output)
    tree = " (the CSV's folders kept)" if args.all and any("/" in n for n in names) else ""
    print(f"rendered {len(names)} image(s) at {w}x{h} -> {where.resolve()}{tree}")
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
