"""Make the README's editor screenshots with the scripted mode: `python -m app.screenshots`.

Each picture is one run of ``sdfnet edit SCENE.csv --screenshot OUT.png --frames N`` (the
full editor, panels included), in a window when a display exists and through EGL otherwise.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def inspector_scene(path: Path) -> int:
    """The CSG example plus, when the table has one, a bound-distance primitive (its warning
    shows in the inspector); returns the index of the shape to select."""
    from sdfcore import csvio
    from sdfcore import primitives as prims
    from sdfcore.scene import Op, Shape
    scene = csvio.read_scene(ROOT / "examples" / "csg_subtract.csv")
    scene.shapes[1] = scene.shapes[1].copy(blend=0.35, name="bite")
    bound = [p for p in prims.PRIMITIVES if p.kind == "bound"]
    if bound:
        p = bound[0]
        scene.shapes.append(Shape.of(p.index, slots={s.key: max(s.default * 0.5, s.lo) for s in p.slots}, position=(0.0, 1.9, 0.0),
                                     op=Op.UNION, blend=0.2,
                                     hsv=(0.33, 0.6, 0.9), name=p.name.lower()))
        select = len(scene.shapes) - 1
    else:
        select = 1
    csvio.write_scene(path, scene, filename="inspector.png")
    return select


def shoot(scene: Path, out: Path, select: int, frames: int = 6) -> None:
    cmd = [sys.executable, "-m", "sdfcore.cli", "edit", str(scene), "--screenshot", str(out),
           "--frames", str(frames), "--select", str(select)]
    subprocess.run(cmd, check=True, cwd=ROOT)
    print(f"wrote {out}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default=str(ROOT / "screenshots"), help="folder (default screenshots/)")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    shoot(ROOT / "examples" / "bottle.csv", out / "editor_bottle.png", select=1)
    shoot(ROOT / "examples" / "showcase.csv", out / "editor_csg.png", select=2)
    with tempfile.TemporaryDirectory() as tmp:
        scene = Path(tmp) / "inspector.csv"
        select = inspector_scene(scene)
        shoot(scene, out / "editor_inspector.png", select=select)
    return 0


if __name__ == "__main__":
    sys.exit(main())
