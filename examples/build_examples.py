"""Writes the bundled example scenes in examples/ (the CSVs are committed; this is their source).

    python examples/build_examples.py
"""
from __future__ import annotations

from pathlib import Path

from sdfcore.csvio import write_scene, write_scenes
from sdfcore.scene import Op, Scene, Shape

HERE = Path(__file__).resolve().parent


def bottle() -> Scene:
    """Paper 1's bottle: base cylinder, frustum shoulder, top cylinder neck."""
    return Scene([
        Shape.of(0, slots={"a": 1.5, "b": 1.6}, position=(0, -1.4, 0), rgb=(0.15, 0.55, 0.3)),
        Shape.of(1, slots={"a": 0.8, "b": 1.5, "c": 0.55}, position=(0, 1.0, 0), rgb=(0.2, 0.65, 0.35)),
        Shape.of(0, slots={"a": 0.55, "b": 0.7}, position=(0, 2.5, 0), rgb=(0.85, 0.75, 0.3)),
    ], name="bottle.png")


def two_shapes(op: Op, blend: float = 0.0) -> Scene:
    return Scene([
        Shape.of(13, slots={"a": 1.6}, rotation=(0, 30, 0), rgb=(0.25, 0.45, 0.95)),
        Shape.of(2, slots={"a": 2.1}, position=(0.9, 0.9, -0.6), op=op, blend=blend, rgb=(0.95, 0.35, 0.2)),
    ])


def blend_pair(blend: float) -> Scene:
    """A sphere sunk into a box: the crease between them shows the blend factor."""
    return Scene([
        Shape.of(13, slots={"a": 1.4}, position=(0, -1.0, 0), rotation=(0, 20, 0), rgb=(0.25, 0.45, 0.95)),
        Shape.of(2, slots={"a": 1.5}, position=(0.3, 1.2, 0), blend=blend, rgb=(0.95, 0.35, 0.2)),
    ])


def showcase() -> Scene:
    """The classic CSG demo: (sphere intersect box) minus three cylinders, on a smooth base."""
    return Scene([
        Shape.of(13, slots={"a": 1.5}, rgb=(0.9, 0.5, 0.2)),
        Shape.of(2, slots={"a": 2.0}, op=Op.INTERSECT, rgb=(0.9, 0.3, 0.25)),
        Shape.of(0, slots={"a": 0.8, "b": 2.5}, op=Op.SUBTRACT, rgb=(0.2, 0.5, 0.9)),
        Shape.of(0, slots={"a": 0.8, "b": 2.5}, rotation=(90, 0, 0), op=Op.SUBTRACT, rgb=(0.2, 0.8, 0.4)),
        Shape.of(0, slots={"a": 0.8, "b": 2.5}, rotation=(0, 0, 90), op=Op.SUBTRACT, rgb=(0.8, 0.8, 0.2)),
        Shape.of(0, slots={"a": 2.4, "b": 0.3}, position=(0, -2.1, 0), blend=0.6, rgb=(0.6, 0.6, 0.65)),
    ], name="showcase.png")


def main() -> None:
    write_scene(HERE / "bottle.csv", bottle())
    write_scene(HERE / "showcase.csv", showcase())
    for op in (Op.UNION, Op.INTERSECT, Op.SUBTRACT):
        write_scene(HERE / f"csg_{op.name.lower()}.csv", two_shapes(op), filename=f"csg_{op.name.lower()}.png")
    # Paper 2, Figure 3: blend factor 0, 0.36, 0.59, 0.93, as one multi-image CSV
    write_scenes(HERE / "blend.csv", {f"blend_{b:.2f}.png": blend_pair(b)
                                      for b in (0.0, 0.36, 0.59, 0.93)})
    print(f"wrote examples to {HERE}")


if __name__ == "__main__":
    main()
