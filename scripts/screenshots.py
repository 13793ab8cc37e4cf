"""Makes every picture in screenshots/: example renders, the primitive sheet, the editor's own.

    .venv/bin/python scripts/screenshots.py
"""
from __future__ import annotations

import importlib
import os
import runpy
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sdfcore import csvio  # noqa: E402
from sdfcore.io_utils import save_png  # noqa: E402
from sdfcore.render import default_renderer  # noqa: E402
from sdfcore.scene import Camera  # noqa: E402

OUT = ROOT / "screenshots"


def render_examples() -> list[Path]:
    r = default_renderer()
    made = []
    close = Camera(position=(4.5, 4.0, -8.0))
    for name in ("bottle", "showcase", "csg_union", "csg_intersect", "csg_subtract"):
        scene = csvio.read_scene(ROOT / "examples" / f"{name}.csv")
        scene.camera = close
        path = OUT / f"{name}.png"
        r.render(scene, 512, 512).save(str(path))
        made.append(path)
    # the blend factor series (paper 2, Figure 3) side by side
    tiles = []
    for scene in csvio.read_scenes(ROOT / "examples" / "blend.csv").values():
        scene.camera = close
        tiles.append(r.render(scene, 320, 320).colour)
    path = OUT / "blend_series.png"
    save_png(path, np.concatenate(tiles, axis=1))
    made.append(path)
    return made


def main() -> None:
    os.chdir(ROOT)            # the editor's script writes relative to the repository
    OUT.mkdir(exist_ok=True)
    for p in render_examples():
        print(f"wrote {p.relative_to(ROOT)}")
    sheet = runpy.run_path(str(ROOT / "examples" / "make_primitive_sheet.py"))
    sheet["main"](["-o", str(OUT / "primitives.png")])
    try:
        editor = importlib.import_module("app.screenshots")
    except ModuleNotFoundError:
        print("app.screenshots not present: no editor screenshots")
        return
    editor.main()


if __name__ == "__main__":
    main()
