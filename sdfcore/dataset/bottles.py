"""The first paper's bottles: base cylinder, frustum and top cylinder stacked upright.

Ranges are those of the paper's ``BottleVars.csv`` (400 rows, values to two decimals): the
frustum's bottom radius equals the base radius and its top radius the neck's, as on every row
of that file. The extra file ``bottle_vars.csv`` has that CSV's columns, one row per image.
"""
from __future__ import annotations

from ..scene import Op, Scene, Shape
from .options import DatasetOptions

# column: (lo, hi) as observed in BottleVars.csv
RANGES = {"hBC": (5.0, 7.49), "rBC": (1.5, 3.99), "hF": (1.5, 4.5), "r2F": (0.5, 1.5),
          "hTC": (1.5, 2.0)}
COLUMNS = ("Bottle", "BaseCylinder", "hBC", "rBC", "r1", "g1", "b1", "Frustum", "hF", "r1F",
           "r2F", "r2", "g2", "b2", "TopCylinder", "hTC", "rTC", "r3", "g3", "b3")


def bottle_params(options: DatasetOptions, k: int) -> dict:
    from .sampling import image_name, image_rng
    rng = image_rng(options.seed, k)
    u = rng.random(len(RANGES))
    rgb = rng.random(9)
    v = {name: round(lo + x * (hi - lo), 2) for x, (name, (lo, hi)) in zip(u, RANGES.items())}
    v["r1F"], v["rTC"] = v["rBC"], v["r2F"]
    for j, (r, g, b) in enumerate((("r1", "g1", "b1"), ("r2", "g2", "b2"), ("r3", "g3", "b3"))):
        v[r], v[g], v[b] = (round(float(c), 4) for c in rgb[3 * j:3 * j + 3])
    v["Bottle"] = image_name(k)
    v["BaseCylinder"] = v["Frustum"] = v["TopCylinder"] = 1
    return v


def sample_bottle(options: DatasetOptions, k: int) -> Scene:
    from .sampling import fixed_camera
    v = bottle_params(options, k)
    height = v["hBC"] + v["hF"] + v["hTC"]
    bottom = -height / 2
    base = Shape.of(0, slots={"a": v["rBC"], "b": v["hBC"] / 2}, rgb=(v["r1"], v["g1"], v["b1"]),
                    position=(0.0, round(float(bottom + v["hBC"] / 2), 4), 0.0), op=Op.UNION)
    frustum = Shape.of(1, slots={"a": v["hF"] / 2, "b": v["r1F"], "c": v["r2F"]},
                       rgb=(v["r2"], v["g2"], v["b2"]),
                       position=(0.0, round(float(bottom + v["hBC"] + v["hF"] / 2), 4), 0.0))
    top = Shape.of(0, slots={"a": v["rTC"], "b": v["hTC"] / 2}, rgb=(v["r3"], v["g3"], v["b3"]),
                   position=(0.0, round(float(height / 2 - v["hTC"] / 2), 4), 0.0))
    return Scene(shapes=[base, frustum, top], camera=fixed_camera(options))


def bottle_vars_csv(options: DatasetOptions) -> str:
    lines = [",".join(COLUMNS)]
    for k in range(options.size):
        v = bottle_params(options, k)
        lines.append(",".join(str(v[c]) for c in COLUMNS))
    return "\n".join(lines) + "\n"
