"""Render every primitive of the table with its defaults under the default camera, as a grid.

    .venv/bin/python examples/make_primitive_sheet.py [-o screenshots/primitives.png] [--size 128]

Each cell is one primitive (index and name written under it), so a glance shows whether every
primitive reads as its name. Uses the real renderer (EGL), nothing hand-written.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sdfcore import primitives as prims  # noqa: E402
from sdfcore.io_utils import save_png  # noqa: E402
from sdfcore.render import Renderer  # noqa: E402
from sdfcore.scene import Scene, Shape  # noqa: E402

COLUMNS = 8
LABEL_H = 14


def primitive_scene(p: prims.Primitive) -> Scene:
    hue = (p.index * 0.13) % 1.0
    shape = Shape.of(p.index, hsv=(hue, 0.55, 0.95))
    return Scene(shapes=[shape], name=p.name)


def sheet(size: int = 128, renderer: Renderer | None = None) -> np.ndarray:
    renderer = renderer or Renderer()
    rows = -(-len(prims.PRIMITIVES) // COLUMNS)
    img = Image.new("RGB", (COLUMNS * size, rows * (size + LABEL_H)), "white")
    draw = ImageDraw.Draw(img)
    for n, p in enumerate(prims.PRIMITIVES):
        res = renderer.render(primitive_scene(p), size, size)
        x, y = (n % COLUMNS) * size, (n // COLUMNS) * (size + LABEL_H)
        img.paste(Image.fromarray(res.colour), (x, y))
        draw.text((x + 3, y + size + 1), f"{p.index} {p.name}"[:22], fill=(0, 0, 0))
    return np.asarray(img)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", default="screenshots/primitives.png")
    ap.add_argument("--size", type=int, default=128, help="cell size in pixels")
    args = ap.parse_args(argv)
    save_png(args.output, sheet(args.size))
    print(f"wrote {args.output} ({len(prims.PRIMITIVES)} primitives)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
