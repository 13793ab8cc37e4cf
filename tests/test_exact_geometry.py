"""Every primitive against answers derived here from its geometry, not from its formula.

GLSL and torch are two hand-written copies of each formula, so tests/test_parity.py passes a
mistake made in both. This file checks the torch copy (and so, through parity, the GLSL) two
independent ways:

- volume: where the solid has a closed-form volume (or a one-dimensional integral of a profile
  derived here), it must match a Monte-Carlo estimate of the SDF's interior: N = 400,000
  uniform points in the table's bounding box (grown 2%), fixed seed, interior fraction p,
  estimate p * V_box, standard error sigma = V_box * sqrt(p (1 - p) / N); the test allows
  4.5 sigma (0.3-3% of the volume, by shape; a 4.5-sigma miss has probability 7e-6). Two
  dimension sets per primitive (the defaults and a set with distinct values, so swapped slots
  show). Measured: all 84 estimates within 2.5 sigma.
- distance: at a few points constructed from the shape's description (on an axis, beyond a
  vertex, off the middle of a face or edge along its normal, at a centre inside), the distance
  worked out by hand. Exact and unsigned primitives must give it to 1e-6 (the formulas'
  constants are written to 6-8 digits); a bound must have its sign and never exceed it in size
  (and be 0 on the surface).

This found that IQ's pyramid measured its four sides only: 0.71 instead of 0.5 under the base's
centre, and a jump from -0.48 to +0.49 across the base (fixed in both copies).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from scipy import integrate

from sdfcore import primitives as prims
from sdfcore import sdf_torch
from sdfcore.scene import Scene, Shape

N_MC = 400_000
SIGMAS = 4.5
EXACT_TOL = 1e-6       # the formulas' constants (sqrt 3, cos 30, ...) are written to 6-8 digits
SQ3 = math.sqrt(3.0)
IDS = [f"{p.index}-{p.name}" for p in prims.PRIMITIVES]


@pytest.fixture(scope="module", autouse=True)
def _one_torch_thread():
    from sdfcore.mesh.field import torch_threads
    with torch_threads(1):
        yield


def dims_of(index: int, **slots) -> list[float]:
    d = prims.get(index).defaults()
    for key, v in slots.items():
        d[prims.SLOT_KEYS.index(key)] = float(v)
    return d


def sdf(index: int, dims, pts) -> np.ndarray:
    p = prims.get(index)
    fn = getattr(sdf_torch, p.fn)
    args = [torch.tensor(dims[s.index], dtype=torch.float64) for s in p.slots]
    with torch.no_grad():
        return fn(torch.as_tensor(np.asarray(pts, float).reshape(-1, 3)), *args).numpy()


def unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def perpendicular(axis) -> np.ndarray:
    """A unit vector perpendicular to axis."""
    a = unit(axis)
    other = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    return unit(np.cross(a, other))


def seg_dist2d(p, a, b) -> float:
    """Distance from 2D point p to the segment ab."""
    p, a, b = (np.asarray(v, float) for v in (p, a, b))
    t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(p - a - t * (b - a)))


def sphere_cap(r, height):
    """Volume of a cap of a sphere of radius r, `height` thick."""
    return math.pi * height ** 2 * (3 * r - height) / 3


def frustum(length, r1, r2):
    return math.pi * length / 3 * (r1 * r1 + r1 * r2 + r2 * r2)


def round_cone_volume(r1, r2, length):
    """Convex hull of balls r1 and r2 whose centres are `length` apart: the hull's side touches
    ball i where the radius makes the angle asin((r1 - r2) / length) with the normal plane."""
    b = (r1 - r2) / length
    a = math.sqrt(1 - b * b)
    return (sphere_cap(r1, r1 * (1 + b)) + sphere_cap(r2, r2 * (1 - b))
            + frustum(length * a * a, r1 * a, r2 * a))


def minkowski_box(lx, ly, lz, r):
    """A box of side lengths l grown by a ball of radius r (Steiner's formula)."""
    return (lx * ly * lz + 2 * r * (lx * ly + ly * lz + lz * lx)
            + math.pi * r * r * (lx + ly + lz) + 4 / 3 * math.pi * r ** 3)


def revolved(profile, y0, y1):
    """Volume of the solid of revolution about y of radius profile(y) on [y0, y1]."""
    return integrate.quad(lambda y: math.pi * max(profile(y), 0.0) ** 2, y0, y1, limit=200,
                          epsabs=1e-11, epsrel=1e-11)[0]


def egg_profile(ra, rb):
    """IQ's 2D egg of bottom radius ra: a half-disk of radius r = ra - rb under y = 0, an arc of
    radius 2r about (-r, 0) from y = 0 up to the tip (0, sqrt3 r), then grown by rb."""
    r = ra - rb
    y1 = (2 * r + rb) * SQ3 / 2          # where the arc's offset meets the tip's circle

    def x(y):
        if y < 0:
            return math.sqrt(max(ra * ra - y * y, 0.0))
        if y < y1:
            return math.sqrt((2 * r + rb) ** 2 - y * y) - r
        return math.sqrt(max(rb * rb - (y - SQ3 * r) ** 2, 0.0))
    return x, -ra, SQ3 * r + rb, y1


def vesica_volume(length, w):
    """The lens of half-length r = length / 2 and half-width w (two circular arcs of radius
    R = d + w about (-d, 0) and (d, 0), d = (r^2 - w^2) / 2w) revolved about its long axis."""
    r = length / 2
    d = (r * r - w * w) / (2 * w)
    big = d + w
    return math.pi * (2 * r * big * big - 2 * r ** 3 / 3 - 2 * d * big * big * math.asin(r / big))


def two_sphere_lens(R, r, d):
    """Volume of the intersection of balls R and r whose centres are d apart."""
    return math.pi * (R + r - d) ** 2 * (d * d + 2 * d * r - 3 * r * r + 2 * d * R + 6 * r * R - 3 * R * R) / (12 * d)


def hollow_cap_volume(r, h, t):
    """Points within t of the part y <= h of the sphere of radius r: the part swept along its
    normals (area 2 pi r (r + h), each element sweeping (2t + 2t^3 / 3r^2) dA) and the rim
    circle's half-disks of radius t on the far side of the rim's normal (Pappus)."""
    w = math.sqrt(r * r - h * h)
    sweep = 2 * math.pi * r * (r + h) * (2 * t + 2 * t ** 3 / (3 * r * r))
    rim = 2 * math.pi * (w - 4 * t * h / (3 * math.pi * r)) * (math.pi * t * t / 2)
    return sweep + rim


# --- volumes: index -> (formula of the 12 dims, the second dims set) --------------------------

def _d(index, **slots):
    return dims_of(index, **slots)


VOLUMES = {
    0: (lambda d: math.pi * d[0] ** 2 * 2 * d[1], _d(0, a=1.1, b=2.3)),
    1: (lambda d: frustum(2 * d[0], d[1], d[2]), _d(1, a=1.2, b=0.8, c=2.1)),
    2: (lambda d: 4 / 3 * math.pi * d[0] ** 3, _d(2, a=3.3)),
    3: (lambda d: 2 * math.pi ** 2 * d[0] * d[1] ** 2, _d(3, a=1.7, b=0.9)),
    # the tube swept along an arc of angle 2c (Pappus) and the two half-balls closing its ends
    4: (lambda d: math.pi * d[1] ** 2 * d[0] * 2 * d[2] + 4 / 3 * math.pi * d[1] ** 3, _d(4, a=1.6, b=0.3, c=1.1)),
    # a tube of radius c along two half-circles of radius b joined by straights 2a long
    5: (lambda d: math.pi * d[2] ** 2 * (2 * math.pi * d[1] + 4 * d[0]), _d(5, a=1.6, b=0.9, c=0.3)),
    6: (lambda d: math.pi * (d[2] * d[0] / d[1]) ** 2 * d[2] / 3, _d(6, a=0.12, b=0.19, c=2.5)),
    9: (lambda d: 2 * SQ3 * d[0] ** 2 * 2 * d[1], _d(9, a=2.2, b=0.6)),
    # IQ's triangle: |x| cos 30 + y sin 30 <= s/2 and y >= -s/2: inradius s/2, area 3 sqrt3 (s/2)^2
    10: (lambda d: 3 * SQ3 * (d[0] / 2) ** 2 * 2 * d[1], _d(10, a=3.1, b=0.7)),
    11: (lambda d: (math.pi * d[6] ** 2 * math.dist(d[0:3], d[3:6]) + 4 / 3 * math.pi * d[6] ** 3),
         _d(11, a=0.3, b=1.1, c=-0.4, d=-0.5, e=-1.2, f=0.6, g=0.7)),
    13: (lambda d: (2 * d[0]) ** 3, _d(13, a=2.2)),
    14: (lambda d: minkowski_box(*(2 * d[0],) * 3, d[1]), _d(14, a=0.9, b=0.7)),
    # a cylinder of radius 2a - b and half-height c grown by a ball of radius b
    15: (lambda d: revolved(lambda y: 2 * d[0] - d[1] + math.sqrt(max(d[1] ** 2 - max(abs(y) - d[2], 0) ** 2, 0)),
                            -d[2] - d[1], d[2] + d[1]), _d(15, a=1.3, b=0.5, c=0.8)),
    16: (lambda d: frustum(2 * d[0], d[1], d[2]), _d(16, a=0.9, b=0.6, c=1.7)),
    # twelve bars of square section (2e)^2 along the box's edges; each corner cube counted once
    17: (lambda d: 4 * (2 * d[3]) ** 2 * 2 * (d[0] + d[1] + d[2]) - 16 * (2 * d[3]) ** 3,
         _d(17, a=1.3, b=2.1, c=1.7, d=0.3)),
    18: (lambda d: 2 / 3 * math.pi * d[2] ** 3 * (1 - math.cos(math.atan2(d[0], d[1]))), _d(18, a=0.9, b=0.3, c=2.0)),
    19: (lambda d: sphere_cap(d[0], d[0] - d[1]), _d(19, a=2.4, b=0.7)),
    20: (lambda d: hollow_cap_volume(d[0], d[1], d[2]), _d(20, a=1.7, b=-0.4, c=0.25)),
    21: (lambda d: 4 / 3 * math.pi * d[0] ** 3 - two_sphere_lens(d[0], d[1], d[2]), _d(21, a=2.0, b=1.1, c=1.9)),
    22: (lambda d: round_cone_volume(d[0], d[1], d[2]), _d(22, a=0.7, b=1.3, c=2.1)),
    23: (lambda d: 4 / 3 * math.pi * d[0] * d[1] * d[2], _d(23, a=1.4, b=2.6, c=2.0)),
    # a rhombus (area 2ab) grown by d in its plane, extruded 2c
    24: (lambda d: (2 * d[0] * d[1] + 4 * math.hypot(d[0], d[1]) * d[3] + math.pi * d[3] ** 2) * 2 * d[2],
         _d(24, a=1.1, b=2.3, c=0.8, d=0.1)),
    25: (lambda d: 4 / 3 * d[0] ** 3, _d(25, a=3.1)),
    26: (lambda d: d[0] / 3, _d(26, a=4.5)),
    31: (lambda d: 8 * d[0] * d[1] * d[2], _d(31, a=0.7, b=1.9, c=1.3)),
    32: (lambda d: minkowski_box(*(2 * (v - min(d[3], *d[0:3])) for v in d[0:3]), min(d[3], *d[0:3])),
         _d(32, a=1.2, b=2.0, c=0.9, d=0.45)),
    33: (lambda d: math.pi * d[1] ** 2 * 2 * d[0] + 4 / 3 * math.pi * d[1] ** 3, _d(33, a=0.5, b=1.2)),
    34: (lambda d: math.pi * d[6] ** 2 * math.dist(d[0:3], d[3:6]),
         _d(34, a=0.4, b=1.2, c=-0.7, d=-0.9, e=-0.8, f=0.6, g=0.5)),
    35: (lambda d: frustum(math.dist(d[0:3], d[3:6]), d[6], d[7]),
         _d(35, a=0.5, b=0.9, c=-0.3, d=-1.0, e=-1.1, f=0.4, g=0.3, h=1.1)),
    36: (lambda d: round_cone_volume(d[6], d[7], math.dist(d[0:3], d[3:6])),
         _d(36, a=0.6, b=-1.3, c=0.2, d=-0.8, e=1.4, f=-0.5, g=0.5, h=0.9)),
    37: (lambda d: vesica_volume(math.dist(d[0:3], d[3:6]), d[6]),
         _d(37, a=-1.2, b=0.5, c=0.3, d=1.6, e=-0.4, f=-0.8, g=0.7)),
    38: (lambda d: 8 * d[0] ** 2 * math.tan(math.pi / 8) * 2 * d[1], _d(38, a=0.9, b=1.7)),
    # a band 2d wide along an arc of radius b over 2 pi - 2a and two straight legs c long,
    # the legs' ends rounded in the plane (two half-disks of radius d), extruded 2e
    39: (lambda d: ((2 * d[3] * (d[1] * (2 * math.pi - 2 * d[0]) + 2 * d[2]) + math.pi * d[3] ** 2) * 2 * d[4]),
         _d(39, a=0.8, b=1.6, c=0.6, d=0.35, e=0.2)),
    40: (lambda d: math.pi * (d[0] ** 2 - (d[0] - d[1]) ** 2) * 2 * d[2], _d(40, a=1.2, b=0.5, c=2.1)),
    41: (lambda d: revolved(*egg_profile(d[0], d[1])[:3]), _d(41, a=1.9, b=0.4)),
    42: (lambda d: SQ3 * d[0] ** 2 * 2 * d[1], _d(42, a=1.2, b=1.6)),
    43: (lambda d: 5 * d[0] ** 2 * math.tan(math.pi / 5) * 2 * d[1], _d(43, a=2.1, b=0.5)),
    # ten triangles (centre, a tip at radius a, a notch at radius a*b, 36 degrees apart)
    44: (lambda d: 5 * d[0] * d[0] * d[1] * math.sin(math.pi / 5) * 2 * d[2], _d(44, a=2.6, b=0.3, c=0.9)),
    # IQ's heart in units of a: the triangle (0,0), (0,1), (1/2,1/2) and the half-disk of radius
    # sqrt2/4 about (1/4, 3/4) beyond x + y = 1, mirrored: area (1/2 + pi/8) a^2
    45: (lambda d: (0.5 + math.pi / 8) * d[0] ** 2 * 2 * d[1], _d(45, a=2.2, b=0.9)),
    # three bars 2a x 2b x 2b through the origin; the central cube (2b)^3 counted once
    46: (lambda d: 3 * 2 * d[0] * (2 * d[1]) ** 2 - 2 * (2 * d[1]) ** 3, _d(46, a=1.5, b=0.8)),
    # each iteration keeps 20 of the 27 sub-cubes
    47: (lambda d: (2 * d[0]) ** 3 * (20 / 27) ** int(d[1]), _d(47, a=1.4, b=2.0)),
}

# Bounded solids without a closed-form volume here, and why; unbounded ones and the unsigned
# triangle and quad (no interior) need none.
NO_VOLUME = {
    29: "Sierpinski tetrahedron by folding: a measure-zero limit; the bound's interior at n folds "
        "is not the union of 4^n tetrahedra",
    30: "a union of 32 capsules overlapping at the 16 corners: no closed form",
}


def monte_carlo_volume(index, dims, seed):
    p = prims.get(index)
    lo, hi = (np.asarray(v, float) for v in p.bounds(dims))
    pad = 0.02 * (hi - lo) + 1e-3
    lo, hi = lo - pad, hi + pad
    rng = np.random.default_rng(seed)
    inside = 0
    for _ in range(4):
        pts = rng.uniform(lo, hi, (N_MC // 4, 3))
        inside += int((sdf(index, dims, pts) < 0).sum())
    frac = inside / N_MC
    box = float(np.prod(hi - lo))
    return frac * box, box * math.sqrt(frac * (1 - frac) / N_MC)


def test_every_bounded_solid_has_a_volume_check_or_a_reason():
    solids = {p.index for p in prims.PRIMITIVES if p.bounded and p.kind != "unsigned"}
    assert set(VOLUMES) | set(NO_VOLUME) == solids
    assert not set(VOLUMES) & set(NO_VOLUME)


@pytest.mark.parametrize("index", sorted(VOLUMES), ids=[IDS[i] for i in sorted(VOLUMES)])
def test_volume_matches_the_formula(index):
    formula, second = VOLUMES[index]
    for k, dims in enumerate((prims.get(index).defaults(), second)):
        Scene([Shape(index=index, dims=tuple(dims))]).validate()     # inside the slots' ranges
        expected = formula(dims)
        got, sigma = monte_carlo_volume(index, dims, seed=1000 * k + index)
        assert abs(got - expected) <= SIGMAS * sigma, (
            f"{prims.get(index).name} dims={dims[:len(prims.get(index).slots)]}: Monte-Carlo "
            f"{got:.5f} +- {sigma:.5f}, formula {expected:.5f} ({(got - expected) / sigma:+.1f} sigma)")


# --- distances at constructed points ----------------------------------------------------------
# Each entry: dims -> [(point, distance)], the distance worked out from the shape's description.
# 2D helpers work in the plane of an axis of revolution (radial x, axial y).

def _rot(radial, y):
    """A 3D point at distance `radial` from the y axis (in the x-z diagonal) and height y."""
    return (radial / math.sqrt(2), y, radial / math.sqrt(2))


def _cylinder(d):
    r, h = d[0], d[1]
    return [((r + 1, 0, 0), 1.0), ((0, h + 0.5, 0), 0.5), (_rot(r + 0.3, h + 0.4), 0.5),
            ((0, 0, 0), -min(r, h)), ((r, 0.2 * h, 0), 0.0), ((0.1 * r, h - 0.2 * min(r, h), 0), -0.2 * min(r, h))]


def _capped_cone(d):
    h, r1, r2 = d[0], d[1], d[2]
    side = np.array([r2 - r1, 2 * h])
    n = unit([2 * h, r1 - r2])                             # outward normal of the slant side
    mid = np.array([(r1 + r2) / 2, 0.0])
    out = mid + 0.7 * n
    return [((0, h + 1, 0), 1.0), ((0, -h - 0.5, 0), 0.5), (_rot(out[0], out[1]), 0.7),
            ((0, 0, 0), -min(h, (r1 + r2) * h / np.linalg.norm(side))),
            # off the larger cap, farther out than the smaller one reaches
            (_rot((r1 + r2) / 2, -h - 0.3 if r1 > r2 else h + 0.3), 0.3)]


def _sphere(d):
    r = d[0]
    return [((0, 0, r + 1), 1.0), ((0, 0, 0), -r), (tuple(np.full(3, r / SQ3)), 0.0), ((-0.3 * r, 0, 0), -0.7 * r)]


def _torus(d):
    R, r = d[0], d[1]
    return [((R, 0, 0), -r), ((0, 0, 0), R - r), ((0, 0, 1), math.hypot(R, 1) - r),
            ((R + r + 0.5, 0, 0), 0.5), ((0, -R, r + 0.25), 0.25), ((R / 2 ** 0.5, R / 2 ** 0.5, 0), -r)]


def _capped_torus(d):
    R, r, c = d[0], d[1], d[2]
    end = np.array([R * math.sin(c), R * math.cos(c), 0.0])
    return [((0, R, 0), -r), ((0, R, r + 0.3), 0.3), ((0, 0, 0), R - r),
            ((0, -R, 0), float(np.linalg.norm(end - (0, -R, 0))) - r), ((-end[0], end[1], 0), -r)]


def _link(d):
    le, R, r = d[0], d[1], d[2]
    return [((R, 0, 0), -r), ((0, 0, 0), R - r), ((0, le + R, 0), -r), ((0, -le - R - r - 0.4, 0), 0.4),
            ((0, 0, 1), math.hypot(R, 1) - r), ((-R, 0.5 * le, r + 0.2), 0.2)]


def _cone(d):
    s, c, h = d[0], d[1], d[2]
    rho = h * s / c                                    # base radius at y = -h
    n = unit([h, rho])                                 # outward normal of the side (radial, y)
    mid = np.array([rho / 2, -h / 2])
    out = mid + 0.4 * n
    slant = math.hypot(rho, h)
    return [((0, 0.5, 0), 0.5), ((0, -h - 0.3, 0), 0.3), (_rot(out[0], out[1]), 0.4),
            ((0, -0.9 * h, 0), -min(0.1 * h, 0.9 * h * rho / slant))]


def _inf_cone(d):
    sa, ca = unit([d[0], d[1]])
    side = np.array([sa, -ca])                         # down the surface (radial, y)
    out = 2.0 * side + 0.5 * np.array([ca, sa])
    return [((0, 1, 0), 1.0), ((0, -2, 0), -2 * sa), (_rot(out[0], out[1]), 0.5), (_rot(*(3.0 * side)), 0.0)]


def _plane(d):
    n, off = np.array(d[0:3]), d[3]
    foot = -off * n / np.dot(n, n)
    t = perpendicular(n)
    return [((0, 0, 0), off / np.linalg.norm(n)), (tuple(foot + 2 * t), 0.0),
            (tuple(foot + 2 * t + 0.7 * unit(n)), 0.7), (tuple(foot - 1.3 * unit(n)), -1.3)]


def _hex_prism(d):
    ha, hz = d[0], d[1]                                # flat sides at y = +-ha, vertices on x
    vx = 2 * ha / SQ3
    return [((0, ha + 0.5, 0), 0.5), ((0, 0, hz + 0.3), 0.3), ((0, 0, 0), -min(ha, hz)),
            ((vx + 0.5, 0, 0), 0.5), ((0.75 * vx + 0.4 * SQ3 / 2, 0.5 * ha + 0.2, 0), 0.4)]    # off a slanted side's middle


def _tri_prism(d):
    s, hz = d[0], d[1]                                 # inradius s/2, a vertex at y = s
    return [((0, -s / 2 - 1, 0), 1.0), ((0, -s / 2, 0), 0.0), ((0, 0, hz), 0.0),
            ((0, 0, 0), -min(s / 2, hz)), ((0, s + 1, 0), ("bound", 1.0))]


def _capsule(d):
    a, b, r = np.array(d[0:3]), np.array(d[3:6]), d[6]
    ax, n = unit(b - a), perpendicular(b - a)
    return [(tuple((a + b) / 2 + (r + 0.5) * n), 0.5), (tuple(b + (r + 0.4) * ax), 0.4), (tuple(a), -r),
            (tuple(a - ax * 0.5 * r), -0.5 * r)]


def _inf_cylinder(d):
    cx, cz, r = d[0], d[1], d[2]
    return [((cx + r + 1, 7, cz), 1.0), ((cx, -5, cz), -r), ((cx, 3, cz - r), 0.0)]


def _box(d):
    s = d[0]
    return [((s + 1, 0, 0), 1.0), ((s + 0.3, s + 0.4, 0), 0.5), ((s + 0.2, s + 0.2, s + 0.1), 0.3),
            ((0, 0, 0), -s), ((0.5 * s, 0.2 * s, 0), -0.5 * s)]


def _round_box(d):
    a, b = d[0], d[1]
    return [((a + b + 1, 0, 0), 1.0), (tuple(np.full(3, a) + (b + 0.5) / SQ3), 0.5), ((0, 0, 0), -(a + b)),
            ((a + 0.3 * b, a + 0.4 * b, 0), -0.5 * b)]


def _rounded_cylinder(d):
    ra, rb, h = d[0], d[1], d[2]
    core = 2 * ra - rb
    rim = np.array([core, h]) + (rb + 0.3) * unit([1, 1])
    return [((2 * ra + 0.5, 0, 0), 0.5), ((0, h + rb + 0.5, 0), 0.5), (_rot(*rim), 0.3),
            ((0, 0, 0), -min(2 * ra, h + rb))]


def _box_frame(d):
    bx, by, bz, e = d[0], d[1], d[2], d[3]
    t = 2 * e                                          # the bars' square section is 2e across
    centre = min(math.hypot(by - t, bz - t), math.hypot(bx - t, bz - t), math.hypot(bx - t, by - t))
    return [((0, by + 0.5, bz - e), 0.5), ((0, by - e, bz - e), -e), ((0, 0, 0), centre),
            ((bx + 0.3, by + 0.4, 0), 0.5), ((0, by - t - 0.2, bz - e), 0.2)]


def _solid_angle(d):
    sa, ca = unit([d[0], d[1]])
    ra = d[2]
    y = 0.5 * ra
    return [((0, ra + 0.5, 0), 0.5), ((0, y, 0), -min(ra - y, y * sa)), ((0, -1, 0), 1.0),
            (_rot(*(ra * np.array([sa, ca]) * 1.2)), 0.2 * ra)]


def _cut_sphere(d):
    r, h = d[0], d[1]
    w = math.sqrt(r * r - h * h)
    return [((0, r + 0.5, 0), 0.5), ((0, h - 0.5, 0), 0.5), ((0, (h + r) / 2, 0), -(r - h) / 2),
            (_rot(w, h - 0.4), 0.4), ((0.5 * w, h, 0), 0.0)]


def _cut_hollow_sphere(d):
    r, h, t = d[0], d[1], d[2]
    w = math.sqrt(r * r - h * h)
    return [((0, -r, 0), -t), ((0, 0, 0), r - t), (_rot(w, h + 0.5), 0.5 - t), ((0, -r - 0.5, 0), 0.5 - t)]


def _death_star(d):
    ra, rb, off = d[0], d[1], d[2]
    return [((-ra - 0.5, 0, 0), 0.5), ((0, 0, 0), -min(ra, off - rb)), ((off, 0, 0), rb),
            ((0, 0, ra + 0.3), 0.3)]


def _round_cone(d):
    r1, r2, h = d[0], d[1], d[2]
    b = (r1 - r2) / h
    n = np.array([math.sqrt(1 - b * b), b])            # the side's outward normal (radial, y)
    mid = (r1 * n + (np.array([0.0, h]) + r2 * n)) / 2
    out = mid + 0.5 * n
    return [((0, -r1 - 0.5, 0), 0.5), ((0, h + r2 + 0.5, 0), 0.5), ((0, 0, 0), -r1), (_rot(*out), 0.5),
            ((0, h, 0), -r2)]


def _ellipsoid(d):
    a, b, c = d[0], d[1], d[2]
    return [((a, 0, 0), 0.0), ((0, b, 0), 0.0), ((0, 0, c), 0.0), ((a + 1, 0, 0), ("bound", 1.0)),
            ((0, -b - 0.5, 0), ("bound", 0.5)), ((0, 0, 0), ("bound", -min(a, b, c)))]


def _rhombus(d):
    la, lb, h, ra = d[0], d[1], d[2], d[3]
    n = unit([lb, la])                                  # normal of the edge (la, 0)-(0, lb)
    edge = np.array([la / 2, lb / 2]) + (ra + 0.5) * n
    inner = la * lb / math.hypot(la, lb) + ra
    return [((0, 0, h + 0.4), 0.4), ((la + ra + 0.5, 0, 0), 0.5), ((edge[0], edge[1], 0), 0.5),
            ((0, 0, 0), -min(h, inner)), ((-edge[0], edge[1], -0.5 * h), 0.5)]


def _octahedron(d):
    s = d[0]
    return [((s + 0.5, 0, 0), 0.5), (tuple(np.full(3, s / 3 + 0.4 / SQ3)), 0.4), ((0, 0, 0), -s / SQ3),
            ((s / 2 + 0.3 / 2 ** 0.5, 0, s / 2 + 0.3 / 2 ** 0.5), 0.3)]


def _pyramid(d):
    h = d[0]                                           # unit square base in y = 0, apex (0, h, 0)
    n = unit([0, 0.5, h])                              # the +z face's outward normal
    centroid = np.array([0, h / 3, 1 / 3])
    face = (0.5 * h - 0.5 * 0.1) / math.hypot(h, 0.5)
    return [((0, -0.5, 0), 0.5), ((0, h + 0.5, 0), 0.5), (tuple(centroid + 0.3 * n), 0.3),
            ((0, 0.1, 0), -min(0.1, face)), ((0.5 + 0.3, -0.4, 0.5 + 0.0), 0.5)]


def _triangle(d):
    a, b, c = np.array(d[0:3]), np.array(d[3:6]), np.array(d[6:9])
    n = unit(np.cross(b - a, c - a))
    g = (a + b + c) / 3
    edge = unit(np.cross(n, b - a))                    # in the plane, across ab, away from c
    if np.dot(edge, g - (a + b) / 2) > 0:
        edge = -edge
    return [(tuple(g), 0.0), (tuple(g + 0.7 * n), 0.7), (tuple(g - 1.1 * n), 1.1),
            (tuple((a + b) / 2 + 0.6 * edge + 0.8 * n), 1.0), (tuple(a), 0.0)]


def _quad(d):
    a, b, c, e = (np.array(d[i:i + 3]) for i in (0, 3, 6, 9))
    n = unit(np.cross(b - a, c - a))
    g = (a + b + c + e) / 4
    out = unit(np.cross(n, b - a))
    if np.dot(out, g - (a + b) / 2) > 0:
        out = -out
    return [(tuple(g + 0.9 * n), 0.9), (tuple((a + b) / 2 + 0.3 * out - 0.4 * n), 0.5),
            (tuple((c + e) / 2), 0.0), (tuple(c), 0.0)]


def _fractal(d):
    of = d[2]
    v = np.full(3, of)                                  # a vertex of the tetrahedron: a fixed point of each fold
    return [(tuple(v), 0.0), (tuple(v * 1.2), ("bound", 0.2 * of * SQ3)),
            ((of, -of, -of), 0.0)]


def _tesseract(d):
    a, b, r = d[0], d[1], d[2]
    return [((0, a, a), -r), ((0, a + r + 0.5, a), 0.5), ((0, 0, 0), b * 2 ** 0.5 - r),
            (tuple(np.full(3, (a + b) / 2)), -r), ((0, b, -b), -r)]


def _box3(d):
    bx, by, bz = d[0], d[1], d[2]
    return [((bx + 1, 0, 0), 1.0), ((0, 0, 0), -min(bx, by, bz)), (tuple(np.array([bx, by, bz]) + 0.5 / SQ3), 0.5),
            ((bx + 0.3, by + 0.4, 0), 0.5), ((0, 0, -bz - 0.2), 0.2)]


def _round_box3(d):
    b, r = np.array(d[0:3]), min(d[3], *d[0:3])         # rounding inside, capped at the smallest
    return [((b[0] + 0.5, 0, 0), 0.5), (tuple(b - r + (r + 0.5) / SQ3), 0.5), ((0, 0, 0), -b.min()),
            ((0, b[1] + 0.2, 0), 0.2)]


def _vertical_capsule(d):
    h, r = d[0], d[1]
    return [((0, h + r + 0.5, 0), 0.5), ((r + 0.5, 0.3 * h, 0), 0.5), ((0, 0, 0), -r), ((0, -h, 0), -r)]


def _frame(d):
    a, b = np.array(d[0:3]), np.array(d[3:6])
    return a, b, unit(b - a), perpendicular(b - a), float(np.linalg.norm(b - a))


def _cylinder_ab(d):
    a, b, ax, n, L = _frame(d)
    r = d[6]
    m = (a + b) / 2
    return [(tuple(m + (r + 0.5) * n), 0.5), (tuple(b + 0.4 * ax), 0.4),
            (tuple(b + (r + 0.4) * n + 0.3 * ax), 0.5), (tuple(m), -min(r, L / 2))]


def _cone_ab(d):
    a, b, ax, n, L = _frame(d)
    ra, rb = d[6], d[7]
    nn = unit([ra - rb, L])                             # outward normal of the side (axial, radial)
    mid = np.array([L / 2, (ra + rb) / 2]) + 0.4 * nn
    return [(tuple(a - 0.5 * ax), 0.5), (tuple(b + 0.3 * ax), 0.3), (tuple(a + mid[0] * ax + mid[1] * n), 0.4)]


def _round_cone_ab(d):
    a, b, ax, n, L = _frame(d)
    r1, r2 = d[6], d[7]
    s = (r1 - r2) / L
    nn = np.array([s, math.sqrt(1 - s * s)])            # side normal (axial, radial)
    mid = (r1 * nn + np.array([L, 0]) + r2 * nn) / 2 + 0.5 * nn
    return [(tuple(a - (r1 + 0.5) * ax), 0.5), (tuple(b + (r2 + 0.5) * ax), 0.5), (tuple(a), -r1),
            (tuple(a + mid[0] * ax + mid[1] * n), 0.5)]


def _vesica(d):
    a, b, ax, n, L = _frame(d)
    w = d[6]
    return [(tuple((a + b) / 2 + (w + 0.5) * n), 0.5), (tuple(b + 0.5 * ax), 0.5), (tuple((a + b) / 2), -w),
            (tuple(a), 0.0)]


def _octagon_prism(d):
    r, h = d[0], d[1]                                   # flat sides every 45 degrees from +y
    rv = r / math.cos(math.pi / 8)
    v = np.array([math.sin(math.pi / 8), math.cos(math.pi / 8)]) * (rv + 0.3)
    return [((0, r + 0.5, 0), 0.5), ((r + 0.5, 0, 0), 0.5), (tuple(np.array([1, 1, 0]) * (r + 0.5) / 2 ** 0.5), 0.5),
            ((v[0], v[1], 0), 0.3), ((0, 0, h + 0.2), 0.2), ((0, 0, 0), -min(r, h))]


def _horseshoe(d):
    an, r, le, wx, wz = d[0], d[1], d[2], d[3], d[4]
    end = r * np.array([math.sin(an), math.cos(an)])    # the arc's end; the arc runs through -y
    t = np.array([-math.cos(an), math.sin(an)])         # the leg goes on along the arc's tangent
    tip = end + le * t
    leg = end + 0.5 * le * t
    out = tip + (wx + 0.3) * t                          # the leg's end is rounded in the plane
    return [((0, -r, 0), -min(wx, wz)), ((0, -r, wz + 0.5), 0.5), ((0, -r - wx - 0.4, 0), 0.4),
            ((0, 0, 0), r - wx), ((leg[0], leg[1], 0), -min(wx, wz)), ((-out[0], out[1], 0), 0.3)]


def _tube(d):
    r, t, h = d[0], d[1], d[2]
    return [((r + 0.5, 0, 0), 0.5), ((r - t - 0.3 * (r - t), 0, 0), 0.3 * (r - t)), ((r - t / 2, 0, 0), -t / 2),
            (_rot(r - t / 2, h + 0.4), 0.4), ((0, 0, 0), r - t)]


def _egg(d):
    ra, rb = d[0], d[1]
    r = ra - rb
    x, _, top, y1 = egg_profile(ra, rb)
    y = 0.4 * y1
    edge = np.array([x(y), y])
    out = edge + 0.3 * unit(edge - (-r, 0))             # along the radius of the side arc
    return [((0, -ra - 0.5, 0), 0.5), ((0, top + 0.5, 0), 0.5), ((0, 0, 0), -min(ra, top)),
            ((ra + 0.5, 0, 0), 0.5), (_rot(*out), 0.3)]


def _equilateral_prism(d):
    s, h = d[0], d[1]                                   # side 2s, centroid at 0, a vertex up
    return [((0, -s / SQ3 - 0.5, 0), 0.5), ((0, 2 * s / SQ3 + 0.5, 0), 0.5), ((0, 0, 0), -min(s / SQ3, h)),
            ((0, 0, h + 0.3), 0.3), ((s + 0.4 * SQ3 / 2, -s / SQ3 - 0.2, 0), 0.4)]


def _pentagon_prism(d):
    r, h = d[0], d[1]                                   # flat side at y = r, a vertex at -y
    rv = r / math.cos(math.pi / 5)
    return [((0, r + 0.5, 0), 0.5), ((0, -rv - 0.4, 0), 0.4), ((0, 0, 0), -min(r, h)), ((0, 0, -h - 0.3), 0.3)]


def _star_prism(d):
    r, rf, h = d[0], d[1], d[2]                         # tips at radius r (one at +y), notches at r*rf
    notch = r * rf * np.array([math.sin(math.pi / 5), math.cos(math.pi / 5)])
    inner = seg_dist2d((0, 0), (0, r), notch)
    return [((0, r + 0.5, 0), 0.5), ((0, 0, 0), -min(inner, h)), ((0, 0, h + 0.3), 0.3),
            ((notch[0], notch[1], 0), 0.0)]


def _heart_prism(d):
    s, h = d[0], d[1]                                   # tip (0, -s/2), lobes about (+-s/4, s/4)
    lobe_top = (0.75 + math.sqrt(2) / 4) * s - 0.5 * s
    return [((0, -0.5 * s - 0.4, 0), 0.4), ((0.25 * s, lobe_top + 0.3, 0), 0.3), ((0, 0.5 * s, 0), 0.0),
            ((0, 0, h + 0.2), 0.2), ((-0.25 * s, 0.25 * s, 0), -min(h, math.sqrt(2) / 4 * s))]


def _cross(d):
    l, w = d[0], d[1]
    return [((l + 0.5, 0, 0), 0.5), ((0, -l - 0.3, 0), 0.3), (tuple(np.array([l, w, w]) + 0.3 / SQ3), 0.3),
            ((0, 0, 0), ("bound", -w * 2 ** 0.5)), ((w + 0.2, w + 0.2, 0.0), 0.2)]


def _menger(d):
    s = d[0]
    return [((s, s, s), 0.0), ((s + 0.5, s, s), ("bound", 0.5)), ((0, 0, 0), ("bound", s * 2 ** 0.5 / 3)),
            ((s, s, 0), 0.0)]


DISTANCES = {
    0: _cylinder, 1: _capped_cone, 2: _sphere, 3: _torus, 4: _capped_torus, 5: _link, 6: _cone,
    7: _inf_cone, 8: _plane, 9: _hex_prism, 10: _tri_prism, 11: _capsule, 12: _inf_cylinder,
    13: _box, 14: _round_box, 15: _rounded_cylinder, 16: _capped_cone, 17: _box_frame,
    18: _solid_angle, 19: _cut_sphere, 20: _cut_hollow_sphere, 21: _death_star, 22: _round_cone,
    23: _ellipsoid, 24: _rhombus, 25: _octahedron, 26: _pyramid, 27: _triangle, 28: _quad,
    29: _fractal, 30: _tesseract, 31: _box3, 32: _round_box3, 33: _vertical_capsule,
    34: _cylinder_ab, 35: _cone_ab, 36: _round_cone_ab, 37: _vesica, 38: _octagon_prism,
    39: _horseshoe, 40: _tube, 41: _egg, 42: _equilateral_prism, 43: _pentagon_prism,
    44: _star_prism, 45: _heart_prism, 46: _cross, 47: _menger,
}

# second dimension sets for the primitives the volume table does not give one
SECOND = {7: _d(7, a=0.8, b=0.6), 8: _d(8, a=0.3, b=-2.0, c=1.1, d=-0.7), 12: _d(12, a=0.6, b=-1.2, c=1.7),
          27: _d(27, a=-1.0, b=-0.5, c=0.7, d=1.5, e=-1.5, f=-0.3, g=0.4, h=1.8, i=0.2),
          28: _d(28, a=-1.5, b=-1.0, c=0.4, d=1.8, e=-1.2, f=0.4, g=1.0, h=1.3, i=0.4, j=-1.1, k=1.0, l=0.4),
          29: _d(29, a=3.0, b=2.0, c=1.5), 30: _d(30, a=1.6, b=0.5, c=0.12)}


def test_every_primitive_has_constructed_distances():
    assert set(DISTANCES) == set(prims.BY_INDEX)
    assert set(SECOND) | set(VOLUMES) | set(NO_VOLUME) >= set(prims.BY_INDEX)


@pytest.mark.parametrize("p", prims.PRIMITIVES, ids=IDS)
def test_distances_at_constructed_points(p):
    second = SECOND[p.index] if p.index in SECOND else VOLUMES[p.index][1]
    for dims in (p.defaults(), second):
        Scene([Shape(index=p.index, dims=tuple(dims))]).validate()
        cases = DISTANCES[p.index](dims)
        assert len(cases) >= 3, p.name
        pts = np.array([c[0] for c in cases], float)
        got = sdf(p.index, dims, pts)
        for (pt, want), d in zip(cases, got):
            where = f"{p.name} dims={dims[:len(p.slots)]} at {tuple(np.round(pt, 4))}"
            if isinstance(want, tuple):                 # a bound's check: sign, never larger
                _, true = want
                assert p.kind == "bound", where
                assert np.sign(d) == np.sign(true) and abs(d) <= abs(true) + EXACT_TOL, f"{where}: {d} vs {true}"
            elif p.kind == "bound" and want != 0.0:
                assert abs(d - want) <= EXACT_TOL, f"{where}: {d}, expected {want} (exact here)"
            else:
                assert abs(d - want) <= EXACT_TOL * max(1.0, abs(want)), f"{where}: {d}, expected {want}"
