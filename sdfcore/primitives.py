"""The primitive table: what each shape index means.

A primitive's formula lives in exactly two places, ``shaders/primitives.glsl`` and
``sdfcore/sdf_torch.py``, under the name in ``fn``. Its row here says which of the twelve
dimension slots (a..l) it reads, in the order the function takes them, with labels for the
inspector, defaults, the valid range, the original generator's sampling range (for the 17
dataset shapes), whether the distance is exact, a bound or unsigned, and a local bounding box.
Indices 0-30 are the original SDFNet's and are never renumbered; new primitives start at 31.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Optional, Sequence

SLOT_KEYS = "abcdefghijkl"
INF = math.inf

# Why the slots' valid ranges stop at 1e3: beyond that the default camera sees nothing and the
# float32 GLSL path loses the precision the parity test holds it to.
BIG = 1e3


@dataclass(frozen=True)
class Slot:
    key: str                      # 'a'..'l'
    label: str                    # shown in the inspector
    default: float
    lo: float = 0.0               # valid range, inclusive
    hi: float = BIG
    gen: Optional[tuple[float, float]] = None   # original generator's Random.Range, if any

    @property
    def index(self) -> int:
        return SLOT_KEYS.index(self.key)


Bounds = Callable[[Sequence[float]], tuple[tuple[float, float, float], tuple[float, float, float]]]


@dataclass(frozen=True)
class Primitive:
    index: int
    name: str
    fn: str                       # GLSL and torch function name
    slots: tuple[Slot, ...]
    kind: str                     # 'exact' | 'bound' | 'unsigned'
    bounds: Bounds                # dims (12 floats) -> local AABB (lo, hi); inf where unbounded
    dataset: bool = False         # one of the 17 shapes the original generator samples
    legacy_name: str = ""         # the original enum's spelling where it differs
    note: str = ""
    # Offset the original generator added to centre a shape that is not centred on its origin.
    gen_center: Optional[Callable[[Sequence[float]], tuple[float, float, float]]] = field(
        default=None, compare=False)

    def defaults(self) -> list[float]:
        dims = [0.0] * 12
        for s in self.slots:
            dims[s.index] = s.default
        return dims

    @property
    def bounded(self) -> bool:
        lo, hi = self.bounds(self.defaults())
        return all(math.isfinite(v) for v in (*lo, *hi))


def _sym(x: float, y: float, z: float):
    return (-x, -y, -z), (x, y, z)


def _unbounded(_d):
    return (-INF, -INF, -INF), (INF, INF, INF)


def S(key, label, default, lo=0.0, hi=BIG, gen=None) -> Slot:
    return Slot(key, label, default, lo, hi, gen)


PRIMITIVES: tuple[Primitive, ...] = (
    Primitive(0, "Cylinder", "sdCylinder",
              (S("a", "radius", 1.5, gen=(1, 3.5)), S("b", "half-height", 1.5, gen=(1, 3.5))),
              "exact", lambda d: _sym(d[0], d[1], d[0]), dataset=True),
    Primitive(1, "Frustum", "sdCappedCone",
              (S("a", "half-height", 1.5, gen=(1, 3)), S("b", "bottom radius", 2.0, gen=(1, 5)),
               S("c", "top radius", 1.0, gen=(1, 5))),
              "exact", lambda d: _sym(max(d[1], d[2]), d[0], max(d[1], d[2])), dataset=True,
              legacy_name="Frustrum"),
    Primitive(2, "Sphere", "sdSphere", (S("a", "radius", 2.0, gen=(2, 4)),),
              "exact", lambda d: _sym(d[0], d[0], d[0]), dataset=True, legacy_name="Shpere"),
    Primitive(13, "Box", "sdBox", (S("a", "half-size", 1.5, gen=(1, 3)),),
              "exact", lambda d: _sym(d[0], d[0], d[0]), dataset=True),
    Primitive(16, "CappedCone", "sdCappedCone",
              (S("a", "half-height", 1.5), S("b", "bottom radius", 2.0), S("c", "top radius", 0.5)),
              "exact", lambda d: _sym(max(d[1], d[2]), d[0], max(d[1], d[2]))),
)

BY_INDEX: dict[int, Primitive] = {p.index: p for p in PRIMITIVES}
BY_NAME: dict[str, Primitive] = {p.name.lower(): p for p in PRIMITIVES}
DATASET_SHAPES: tuple[int, ...] = tuple(p.index for p in PRIMITIVES if p.dataset)


def get(index: int) -> Primitive:
    try:
        return BY_INDEX[int(index)]
    except (KeyError, ValueError, TypeError):
        raise KeyError(f"unknown shape index {index!r}; known: {sorted(BY_INDEX)}") from None


def table_rows() -> list[dict]:
    """The table as plain data, for `sdfnet primitives --json` and the inspector."""
    return [{
        "index": p.index, "name": p.name, "function": p.fn, "kind": p.kind,
        "dataset": p.dataset, "legacy_name": p.legacy_name or p.name, "note": p.note,
        "slots": [{"slot": s.key, "label": s.label, "default": s.default, "min": s.lo,
                   "max": s.hi, "dataset_range": list(s.gen) if s.gen else None}
                  for s in p.slots],
    } for p in PRIMITIVES]
