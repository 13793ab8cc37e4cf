"""`sdfnet edit [SCENE.csv] [--screenshot OUT.png --frames N]`: the editor.

Nothing heavy is imported until the command runs (no torch ever at start).
"""
from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("edit", help="open the scene editor (GLSL viewport, ImGui inspector)",
                       description="Edit a scene: viewport with gizmo and picking, outliner, "
                                   "inspector, undo/redo, autosave, background jobs.")
    p.add_argument("scene", nargs="?", help="scene CSV to open (default: a new scene)")
    p.add_argument("--image", default=None, metavar="NAME|K",
                   help="for a CSV of many images (a dataset's): which one to open, by its filename "
                        "column or position (default: the first; File > Image switches)")
    p.add_argument("--screenshot", metavar="OUT.png",
                   help="scripted mode: render the full editor, save the window to OUT.png, quit "
                        "(works without a display through EGL)")
    p.add_argument("--frames", type=int, default=None, metavar="N",
                   help="scripted mode: number of frames to run before the screenshot (default 3)")
    p.add_argument("--size", default="1280x800", help="window size WxH (default 1280x800)")
    p.add_argument("--select", type=int, default=None, help="select shape N at start")
    p.set_defaults(func=cmd_edit)


def _size(text: str):
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise SystemExit(f"sdfnet edit: --size wants WxH, got {text!r}")
    if not (320 <= w <= 8192 and 240 <= h <= 8192):
        raise SystemExit(f"sdfnet edit: --size {text} outside 320x240..8192x8192")
    return w, h


def cmd_edit(args) -> int:
    from .window import run_editor
    frames = args.frames
    if args.screenshot and frames is None:
        frames = 3
    if frames is not None and frames < 1:
        raise SystemExit("sdfnet edit: --frames must be at least 1")

    def setup(app):
        if args.select is not None:
            app.state.select(args.select)
    if args.image is not None and not args.scene:
        raise SystemExit("sdfnet edit: --image needs a scene CSV")
    return run_editor(args.scene, frames=frames, image=args.image, screenshot=args.screenshot, size=_size(args.size),
                      setup=setup)
