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
import re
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
    whole: bool = False           # the formula floors it to a whole number (a step count): no gradient

    @property
    def index(self) -> int:
        return SLOT_KEYS.index(self.key)

    @property
    def length(self) -> bool:
        """A length (radius, half-size, height, end point): scaling a shape multiplies it. Not
        an angle, slope, ratio, count or direction (tests/test_primitives.py checks that
        scaling a shape's lengths by f scales its distance field by f)."""
        return _NOT_LENGTH.search(self.label) is None


# words of slot labels that are not lengths; whole words only: "triangle size" is a length
_NOT_LENGTH = re.compile(r"\b(slope|angle|sin|cos|ratio|iterations|scale|normal)\b")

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
    # The rotations that leave the formula's solid unchanged, which one image cannot tell
    # apart: ("full",) | ("axis", local axis, flip: 180 degrees across it too) | ("group",
    # name; learn/encoding.py builds the matrices). Checked on the distance field by a test.
    symmetry: tuple = ("group", "identity")
    # A built-in size (the pyramid's unit base): scaling its length slots changes its shape,
    # so its image tells its size
    fixed_size: bool = False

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


def S(key, label, default, lo=0.0, hi=BIG, gen=None, whole=False) -> Slot:
    return Slot(key, label, default, lo, hi, gen, whole)


POS = 1e-3          # lower limit of a slot that must stay positive (radii, sizes, lengths)


def _coord(key, label, default, gen=None) -> Slot:
    """A coordinate slot (a point's x, y or z): any sign."""
    return Slot(key, label, default, -BIG, BIG, gen)


def _span(dims, slot_groups, pad):
    """AABB of the points made of the given slot indices, padded by pad."""
    pts = [[dims[i] for i in g] for g in slot_groups]
    lo = tuple(min(p[k] for p in pts) - pad for k in range(3))
    hi = tuple(max(p[k] for p in pts) + pad for k in range(3))
    return lo, hi


def _ab(d, pad):
    return _span(d, ((0, 1, 2), (3, 4, 5)), pad)


def _frustum_bounds(d):
    r = max(d[1], d[2])
    return _sym(r, d[0], r)


def _cone_bounds(d):
    r = d[2] * d[0] / d[1]
    return (-r, -d[2], -r), (r, 0.0, r)


def _round_cone_bounds(d):
    r = max(d[0], d[1])
    return (-r, -d[0], -r), (r, max(d[2] + d[1], d[0]), r)


def _cut_sphere_bounds(d):
    r = d[0]
    return (-r, min(max(d[1], -r), r), -r), (r, r, r)


def _egg_bounds(d):
    r = max(d[0], d[1])
    return (-r, -r, -r), (r, max(1.7320508 * max(d[0] - d[1], 0.0) + d[1], r), r)


PRIMITIVES: tuple[Primitive, ...] = (
    # --- the original SDFNet's shapes, 0-30, with its slot meanings ---------------------------
    Primitive(0, "Cylinder", "sdCylinder",
              (S("a", "radius", 1.5, POS, gen=(1, 3.5)), S("b", "half-height", 1.5, POS, gen=(1, 3.5))),
              "exact", lambda d: _sym(d[0], d[1], d[0]), dataset=True, symmetry=("axis", 1, True)),
    Primitive(1, "Frustum", "sdCappedCone",
              (S("a", "half-height", 1.5, POS, gen=(1, 3)), S("b", "bottom radius", 2.0, gen=(1, 5)),
               S("c", "top radius", 1.0, gen=(1, 5))),
              "exact", _frustum_bounds, dataset=True, legacy_name="Frustrum", symmetry=("axis", 1, False)),
    Primitive(2, "Sphere", "sdSphere", (S("a", "radius", 2.0, POS, gen=(2, 4)),),
              "exact", lambda d: _sym(d[0], d[0], d[0]), dataset=True, legacy_name="Shpere", symmetry=("full",)),
    Primitive(3, "Torus", "sdTorus",
              (S("a", "ring radius", 2.0, POS, gen=(1, 4)), S("b", "tube radius", 0.6, POS, gen=(0.1, 1.5))),
              "exact", lambda d: _sym(d[0] + d[1], d[0] + d[1], d[1]), dataset=True,
              note="ring in the xy plane (axis z), as the original", symmetry=("axis", 2, True)),
    Primitive(4, "CappedTorus", "sdCappedTorus",
              (S("a", "ring radius", 2.0, POS), S("b", "tube radius", 0.4, POS),
               S("c", "cap half-angle (rad)", 2.2, 0.0, math.pi)),
              "exact", lambda d: _sym(d[0] + d[1], d[0] + d[1], d[1]),
              note="c is the half-angle kept around +y; the original built IQ's sin/cos pair as (c, c)"),
    Primitive(5, "Link", "sdLink",
              (S("a", "straight half-length", 1.0, 0.0, gen=(1, 2)), S("b", "ring radius", 1.2, POS, gen=(1, 3)),
               S("c", "tube radius", 0.35, POS, gen=(0.1, 1))),
              "exact", lambda d: _sym(d[1] + d[2], d[0] + d[1] + d[2], d[2]), dataset=True, symmetry=("group", "D2")),
    Primitive(6, "Cone", "sdCone",
              (S("a", "slope (radius part)", 0.15, POS, gen=(0.1, 0.2)),
               S("b", "slope (height part)", 0.2, POS, gen=(0.1, 0.2)),
               S("c", "height", 3.0, POS, gen=(2, 4))),
              "exact", _cone_bounds, dataset=True,
              gen_center=lambda d: (0.0, d[2] / 2, 0.0),
              note="apex at the origin, base radius c*a/b at y = -c", symmetry=("axis", 1, False)),
    Primitive(7, "InfCone", "sdInfCone",
              (S("a", "sin of half-angle", 0.5, 0.0, 1.0), S("b", "cos of half-angle", 0.866, POS, 1.0)),
              "exact", _unbounded, note="apex at the origin, opening down; (a, b) normalised"),
    Primitive(8, "Plane", "sdPlane",
              (_coord("a", "normal x", 0.0), _coord("b", "normal y", 1.0), _coord("c", "normal z", 0.0),
               _coord("d", "offset", 1.5)),
              "exact", _unbounded, note="dot(p, n) + d = 0; divided by |n|, so n need not be unit"),
    Primitive(9, "HexPrism", "sdHexPrism",
              (S("a", "apothem", 1.5, POS, gen=(2, 5)), S("b", "half-length (z)", 1.0, POS, gen=(0.1, 3))),
              "exact", lambda d: _sym(1.1548 * d[0], 1.1548 * d[0], d[1]), dataset=True, symmetry=("group", "C6z+flipx")),
    Primitive(10, "TriPrism", "sdTriPrism",
              (S("a", "triangle size", 2.5, POS, gen=(2, 5)), S("b", "half-length (z)", 1.0, POS, gen=(0.1, 3))),
              "bound", lambda d: ((-0.867 * d[0], -0.5 * d[0], -d[1]), (0.867 * d[0], d[0], d[1])),
              dataset=True, symmetry=("group", "C3z+flipy")),
    Primitive(11, "Capsule", "sdCapsule",
              (_coord("a", "end A x", 0.0, gen=(0, 0)), _coord("b", "end A y", 1.5, gen=(0, 3)),
               _coord("c", "end A z", 0.0, gen=(0, 0)), _coord("d", "end B x", 0.0, gen=(0, 0)),
               _coord("e", "end B y", -1.5, gen=(-3, 0)), _coord("f", "end B z", 0.0, gen=(0, 0)),
               S("g", "radius", 1.0, POS, gen=(1, 3))),
              "exact", lambda d: _ab(d, d[6]), dataset=True, symmetry=("axis", 1, False)),
    Primitive(12, "InfiniteCylinder", "sdInfiniteCylinder",
              (_coord("a", "axis x", 0.0), _coord("b", "axis z", 0.0), S("c", "radius", 1.0, POS)),
              "exact", _unbounded, note="vertical, through (a, y, b)"),
    Primitive(13, "Box", "sdBox", (S("a", "half-size", 1.5, POS, gen=(1, 3)),),
              "exact", lambda d: _sym(d[0], d[0], d[0]), dataset=True, symmetry=("group", "cube")),
    Primitive(14, "RoundBox", "sdRoundBox",
              (S("a", "half-size (flat part)", 1.2, POS, gen=(1, 2.5)), S("b", "rounding", 0.4, 0.0, gen=(0.1, 2))),
              "exact", lambda d: _sym(*(d[0] + d[1],) * 3), dataset=True,
              note="as the original: the cube a grown by the rounding b (overall half-size a + b)", symmetry=("group", "cube")),
    Primitive(15, "RoundedCylinder", "sdRoundedCylinder",
              (S("a", "radius (half of outer)", 1.0, POS, gen=(1, 2.5)),
               S("b", "edge rounding", 0.3, 0.0, gen=(0.1, 2)),
               S("c", "half-height (flat part)", 1.2, 0.0, gen=(1, 2.5))),
              "exact", lambda d: _sym(max(2 * d[0], d[1]), d[2] + d[1], max(2 * d[0], d[1])), dataset=True,
              note="IQ's form: outer radius 2a, height 2(c + b)", symmetry=("axis", 1, True)),
    Primitive(16, "CappedCone", "sdCappedCone",
              (S("a", "half-height", 1.5, POS), S("b", "bottom radius", 2.0), S("c", "top radius", 0.5)),
              "exact", _frustum_bounds, symmetry=("axis", 1, False)),
    Primitive(17, "BoxFrame", "sdBoxFrame",
              (S("a", "half-size x", 2.0, POS, gen=(1, 4)), S("b", "half-size y", 1.5, POS, gen=(1, 4)),
               S("c", "half-size z", 1.5, POS, gen=(1, 4)), S("d", "edge thickness", 0.2, POS, gen=(0.1, 0.75))),
              "exact", lambda d: _sym(d[0], d[1], d[2]), dataset=True, symmetry=("group", "D2")),
    Primitive(18, "SolidAngle", "sdSolidAngle",
              (S("a", "sin of angle", 0.6, 0.0, 1.0), S("b", "cos of angle", 0.8, -1.0, 1.0),
               S("c", "radius", 2.5, POS)),
              "exact", lambda d: _sym(d[2], d[2], d[2]), note="about +y; (a, b) normalised"),
    Primitive(19, "CutSphere", "sdCutSphere",
              (S("a", "radius", 2.0, POS), _coord("b", "cut height", -1.0)),
              "exact", _cut_sphere_bounds, note="the part above y = b is kept"),
    Primitive(20, "CutHollowSphere", "sdCutHollowSphere",
              (S("a", "radius", 2.0, POS), _coord("b", "cut height", 0.8), S("c", "thickness", 0.15, POS)),
              "exact", lambda d: _sym(d[0] + d[2], d[0] + d[2], d[0] + d[2]),
              note="the bowl below y = b is kept"),
    Primitive(21, "DeathStar", "sdDeathStar",
              (S("a", "radius", 1.8, POS), S("b", "carving radius", 1.4, POS), S("c", "carving offset (x)", 1.5, POS)),
              "exact", lambda d: _sym(d[0], d[0], d[0])),
    Primitive(22, "RoundCone", "sdRoundCone",
              (S("a", "bottom radius", 1.2, POS, gen=(0.5, 3)), S("b", "top radius", 0.6, POS, gen=(0.5, 3)),
               S("c", "height", 2.5, POS, gen=(3, 6))),
              "exact", _round_cone_bounds, dataset=True,
              gen_center=lambda d: (0.0, -d[2] / 2, 0.0),
              note="sphere a at the origin, sphere b at y = c; needs |a - b| < c", symmetry=("axis", 1, False)),
    Primitive(23, "Ellipsoid", "sdEllipsoid",
              (S("a", "radius x", 2.5, POS, gen=(2, 5)), S("b", "radius y", 1.5, POS, gen=(2, 5)),
               S("c", "radius z", 1.2, POS, gen=(2, 5))),
              "bound", lambda d: _sym(d[0], d[1], d[2]), dataset=True, symmetry=("group", "D2")),
    Primitive(24, "Rhombus", "sdRhombus",
              (S("a", "half-diagonal x", 2.0, POS), S("b", "half-diagonal y", 1.2, POS),
               S("c", "half-thickness (z)", 0.3, 0.0), S("d", "rounding", 0.2, 0.0)),
              "exact", lambda d: _sym(d[0] + d[3], d[1] + d[3], d[2]), note="in the xy plane"),
    Primitive(25, "Octahedron", "sdOctahedron", (S("a", "centre to vertex", 2.2, POS, gen=(2, 5)),),
              "exact", lambda d: _sym(d[0], d[0], d[0]), dataset=True, symmetry=("group", "cube")),
    Primitive(26, "Pyramid", "sdPyramid", (S("a", "height", 2.0, POS, gen=(3, 12)),),
              "exact", lambda d: ((-0.5, 0.0, -0.5), (0.5, d[0], 0.5)), dataset=True,
              gen_center=lambda d: (0.0, -d[0] / 2, 0.0),
              note="over IQ's fixed unit square base in y = 0", symmetry=("group", "C4y"), fixed_size=True),
    Primitive(27, "Triangle", "sdTriangle",
              (_coord("a", "A x", -2.0), _coord("b", "A y", -1.0), _coord("c", "A z", 0.0),
               _coord("d", "B x", 2.0), _coord("e", "B y", -1.0), _coord("f", "B z", 0.0),
               _coord("g", "C x", 0.0), _coord("h", "C y", 2.0), _coord("i", "C z", 0.0)),
              "unsigned", lambda d: _span(d, ((0, 1, 2), (3, 4, 5), (6, 7, 8)), 1e-3)),
    Primitive(28, "Quad", "sdQuad",
              (_coord("a", "A x", -2.0), _coord("b", "A y", -1.5), _coord("c", "A z", 0.0),
               _coord("d", "B x", 2.0), _coord("e", "B y", -1.5), _coord("f", "B z", 0.0),
               _coord("g", "C x", 1.2), _coord("h", "C y", 1.5), _coord("i", "C z", 0.0),
               _coord("j", "D x", -1.2), _coord("k", "D y", 1.5), _coord("l", "D z", 0.0)),
              "unsigned", lambda d: _span(d, ((0, 1, 2), (3, 4, 5), (6, 7, 8), (9, 10, 11)), 1e-3),
              note="vertices in order; drawn as triangles (A, B, C) and (A, C, D)"),
    Primitive(29, "Fractal", "sdFractal",
              (S("a", "iterations", 4.0, 1.0, 12.0, whole=True), S("b", "scale", 2.0, 1.05, 4.0),
               S("c", "offset (size)", 2.0, POS)),
              "bound", lambda d: _sym(d[2], d[2], d[2]),
              note="Sierpinski tetrahedron by the tetrahedral KIFS fold; a floored to 1..12"),
    Primitive(30, "Tesseract", "sdTesseract",
              (S("a", "outer half-size", 2.0, POS), S("b", "inner half-size", 1.0, POS),
               S("c", "edge radius", 0.08, POS)),
              "exact", lambda d: _sym(*(max(d[0], d[1]) + d[2],) * 3),
              note="Schlegel diagram: outer and inner cube frames joined at the corners"),
    # --- new: Inigo Quilez's exact primitives, then exact extrusions, then bounds -------------
    Primitive(31, "Box3", "sdBox3",
              (S("a", "half-size x", 2.0, POS), S("b", "half-size y", 1.0, POS), S("c", "half-size z", 1.5, POS)),
              "exact", lambda d: _sym(d[0], d[1], d[2])),
    Primitive(32, "RoundBox3", "sdRoundBox3",
              (S("a", "half-size x", 2.0, POS), S("b", "half-size y", 1.0, POS), S("c", "half-size z", 1.5, POS),
               S("d", "rounding", 0.3, 0.0)),
              "exact", lambda d: _sym(d[0], d[1], d[2]),
              note="IQ's current form: rounding inside the half-sizes (capped at the smallest)"),
    Primitive(33, "VerticalCapsule", "sdVerticalCapsule",
              (S("a", "half-length", 1.2, 0.0), S("b", "radius", 0.8, POS)),
              "exact", lambda d: _sym(d[1], d[0] + d[1], d[1])),
    Primitive(34, "CylinderAB", "sdCylinderAB",
              (_coord("a", "end A x", -1.5), _coord("b", "end A y", -1.0), _coord("c", "end A z", 0.0),
               _coord("d", "end B x", 1.5), _coord("e", "end B y", 1.0), _coord("f", "end B z", 0.5),
               S("g", "radius", 0.7, POS)),
              "exact", lambda d: _ab(d, d[6]), note="ends must differ"),
    Primitive(35, "ConeAB", "sdConeAB",
              (_coord("a", "end A x", 0.0), _coord("b", "end A y", -1.5), _coord("c", "end A z", 0.0),
               _coord("d", "end B x", 1.0), _coord("e", "end B y", 1.5), _coord("f", "end B z", 0.0),
               S("g", "radius at A", 1.2, 0.0), S("h", "radius at B", 0.4, 0.0)),
              "exact", lambda d: _ab(d, max(d[6], d[7])), note="ends must differ"),
    Primitive(36, "RoundConeAB", "sdRoundConeAB",
              (_coord("a", "centre A x", -1.0), _coord("b", "centre A y", -1.0), _coord("c", "centre A z", 0.0),
               _coord("d", "centre B x", 1.5), _coord("e", "centre B y", 1.0), _coord("f", "centre B z", 0.0),
               S("g", "radius at A", 1.0, POS), S("h", "radius at B", 0.4, POS)),
              "exact", lambda d: _ab(d, max(d[6], d[7])), note="needs |g - h| < |B - A|"),
    Primitive(37, "VesicaSegment", "sdVesicaSegment",
              (_coord("a", "tip A x", 0.0), _coord("b", "tip A y", -2.0), _coord("c", "tip A z", 0.0),
               _coord("d", "tip B x", 0.0), _coord("e", "tip B y", 2.0), _coord("f", "tip B z", 0.0),
               S("g", "half-width", 1.0, POS)),
              "exact", lambda d: _ab(d, d[6]), note="needs g < |B - A| / 2"),
    Primitive(38, "OctagonPrism", "sdOctagonPrism",
              (S("a", "apothem", 1.5, POS), S("b", "half-length (z)", 1.0, POS)),
              "exact", lambda d: _sym(1.0824 * d[0], 1.0824 * d[0], d[1])),
    Primitive(39, "Horseshoe", "sdHorseshoe",
              (S("a", "gap half-angle (rad)", 1.2, 0.0, math.pi), S("b", "radius", 1.4, POS),
               S("c", "leg length", 1.0, 0.0), S("d", "half-width (in plane)", 0.25, POS),
               S("e", "half-thickness (z)", 0.3, POS)),
              "exact", lambda d: _sym(*(d[1] + d[2] + d[3],) * 2, d[4]), note="in the xy plane, open toward +y; legs continue the arc's ends"),
    Primitive(40, "Tube", "sdTube",
              (S("a", "outer radius", 1.8, POS), S("b", "wall thickness", 0.3, POS), S("c", "half-height", 1.5, POS)),
              "exact", lambda d: _sym(d[0], d[2], d[0]), note="hollow cylinder along y"),
    Primitive(41, "Egg", "sdEgg",
              (S("a", "bottom radius", 1.5, POS), S("b", "top radius", 0.6, 0.0)),
              "exact", _egg_bounds, note="IQ's 2D egg revolved about y"),
    Primitive(42, "EquilateralPrism", "sdEquilateralPrism",
              (S("a", "half-side", 1.8, POS), S("b", "half-length (z)", 1.0, POS)),
              "exact", lambda d: ((-d[0], -0.5774 * d[0], -d[1]), (d[0], 1.1548 * d[0], d[1])),
              note="exact triangular prism, centroid at the origin"),
    Primitive(43, "PentagonPrism", "sdPentagonPrism",
              (S("a", "apothem", 1.5, POS), S("b", "half-length (z)", 0.8, POS)),
              "exact", lambda d: _sym(1.2361 * d[0], 1.2361 * d[0], d[1])),
    Primitive(44, "StarPrism", "sdStarPrism",
              (S("a", "outer radius", 2.0, POS), S("b", "inner ratio", 0.45, POS, 1.0),
               S("c", "half-length (z)", 0.4, POS)),
              "exact", lambda d: _sym(d[0], d[0], d[2]), note="five points"),
    Primitive(45, "HeartPrism", "sdHeartPrism",
              (S("a", "size", 3.0, POS), S("b", "half-length (z)", 0.5, POS)),
              "exact", lambda d: ((-0.61 * d[0], -0.5 * d[0], -d[1]), (0.61 * d[0], 0.61 * d[0], d[1]))),
    Primitive(46, "Cross", "sdCross",
              (S("a", "arm half-length", 2.0, POS), S("b", "arm half-width", 0.5, POS)),
              "bound", lambda d: _sym(*(max(d[0], d[1]),) * 3),
              note="three orthogonal bars; a union, so exact outside and a bound inside"),
    Primitive(47, "Menger", "sdMenger",
              (S("a", "half-size", 2.0, POS), S("b", "iterations", 3.0, 1.0, 6.0, whole=True)),
              "bound", lambda d: _sym(d[0], d[0], d[0]), note="Menger sponge; b floored to 1..6"),
)

BY_INDEX: dict[int, Primitive] = {p.index: p for p in PRIMITIVES}
BY_NAME: dict[str, Primitive] = {
    **{p.legacy_name.lower(): p for p in PRIMITIVES if p.legacy_name},
    **{p.name.lower(): p for p in PRIMITIVES}}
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


def markdown_table() -> str:
    """The table as Markdown, as docs/primitives.md holds it (`python -m sdfcore.primitives`)."""
    lines = ["| # | name | function | kind | slots: label = default [valid range] (dataset range) |",
             "|---|---|---|---|---|"]
    for p in PRIMITIVES:
        slots = "; ".join(
            f"{s.key} {s.label} = {s.default:g} [{s.lo:g}, {s.hi:g}]"
            + (f" ({s.gen[0]:g}..{s.gen[1]:g})" if s.gen else "") for s in p.slots)
        name = p.name + (f" (orig. {p.legacy_name})" if p.legacy_name else "")
        name += " ★" if p.dataset else ""
        lines.append(f"| {p.index} | {name} | `{p.fn}` | {p.kind} | {slots} |")
    return "\n".join(lines) + "\n"


def write_docs_table(path: str) -> None:
    """Replace the table between the markers of docs/primitives.md with the current one."""
    from pathlib import Path
    from .io_utils import atomic_write_text
    text = Path(path).read_text()
    start, end = "<!-- table:start -->\n", "<!-- table:end -->"
    if start not in text or end not in text:
        raise ValueError(f"{path}: no '{start.strip()}' ... '{end}' markers")
    head, rest = text.split(start, 1)
    atomic_write_text(path, head + start + markdown_table() + end + rest.split(end, 1)[1])


if __name__ == "__main__":
    import sys
    if sys.argv[1:2] == ["--docs"]:
        write_docs_table(sys.argv[2] if len(sys.argv) > 2 else "docs/primitives.md")
    else:
        print(markdown_table(), end="")
