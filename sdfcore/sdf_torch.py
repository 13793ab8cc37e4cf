"""The torch twin of shaders/primitives.glsl (operations: ops_torch.py, built-ins: glsl_builtins.py).

One function per primitive, with the GLSL name. ``p`` is an (N, 3) tensor of
points in the primitive's local frame; every slot argument is a tensor broadcastable to (N,)
(a 0-d tensor for one shape, (N,) when shapes are batched). Formulas follow the GLSL line for
line so that tests/test_parity.py can hold them to 1e-4; keep them that way when editing.
The functions are differentiable wherever the GLSL is smooth.
"""
from __future__ import annotations

import torch

from .glsl_builtins import (  # noqa: F401  (GLSL spellings the formulas below use)
    length, dot, dot2, ndot, clamp, mix,
    vec2, vec3, maxv, minv, sign, xz,
    xy, _s, sqrt0, cross, _rect,
)

Tensor = torch.Tensor


# --- primitives ------------------------------------------------------------------------------
# In the order of shaders/primitives.glsl; each follows its GLSL twin line by line. Where the
# GLSL writes sqrt(x) of a quantity that is >= 0 in exact arithmetic, torch writes sqrt0(x):
# the clamp keeps gradients finite where x touches 0 (also in branches torch.where discards).

def udSegment(p: Tensor, a: Tensor, b: Tensor) -> Tensor:
    pa = p - a
    ba = b - a
    h = clamp(dot(pa, ba) / torch.clamp(dot2(ba), min=1e-12), 0.0, 1.0)
    return length(pa - ba * _s(h))


def extrude(d: Tensor, pz: Tensor, h: Tensor) -> Tensor:
    return _rect(d, torch.abs(pz) - h)


def sdCylinder(p: Tensor, r: Tensor, h: Tensor) -> Tensor:
    d = torch.abs(vec2(length(xz(p)), p[..., 1])) - vec2(r, h)
    return torch.clamp(torch.maximum(d[..., 0], d[..., 1]), max=0.0) + length(maxv(d, 0.0))


def sdCappedCone(p: Tensor, h: Tensor, r1: Tensor, r2: Tensor) -> Tensor:
    q = vec2(length(xz(p)), p[..., 1])
    k1 = vec2(r2, h)
    k2 = vec2(r2 - r1, 2.0 * h)
    qx, qy = q[..., 0], q[..., 1]
    ca = vec2(qx - torch.minimum(qx, torch.where(qy < 0.0, r1, r2)), torch.abs(qy) - h)
    cb = q - k1 + k2 * _s(clamp(dot(k1 - q, k2) / dot2(k2), 0.0, 1.0))
    s = torch.where((cb[..., 0] < 0.0) & (ca[..., 1] < 0.0), -1.0, 1.0).to(p.dtype)
    return s * torch.sqrt(torch.clamp(torch.minimum(dot2(ca), dot2(cb)), min=1e-30))


def sdSphere(p: Tensor, r: Tensor) -> Tensor:
    return length(p) - r


def sdTorus(p: Tensor, ra: Tensor, rb: Tensor) -> Tensor:
    q = vec2(length(xy(p)) - ra, p[..., 2])
    return length(q) - rb


def sdCappedTorus(p: Tensor, ra: Tensor, rb: Tensor, an: Tensor) -> Tensor:
    sc = vec2(torch.sin(an), torch.cos(an))
    px, py, pz = torch.abs(p[..., 0]), p[..., 1], p[..., 2]
    pxy = vec2(px, py)
    k = torch.where(sc[..., 1] * px > sc[..., 0] * py, dot(pxy, sc), length(pxy))
    return sqrt0(px * px + py * py + pz * pz + ra * ra - 2.0 * ra * k) - rb


def sdLink(p: Tensor, le: Tensor, r1: Tensor, r2: Tensor) -> Tensor:
    q = vec3(p[..., 0], torch.clamp(torch.abs(p[..., 1]) - le, min=0.0), p[..., 2])
    return length(vec2(length(xy(q)) - r1, q[..., 2])) - r2


def sdCone(p: Tensor, s: Tensor, c: Tensor, h: Tensor) -> Tensor:
    q = _s(h) * vec2(s / c, -torch.ones_like(s))
    w = vec2(length(xz(p)), p[..., 1])
    a = w - q * _s(clamp(dot(w, q) / dot(q, q), 0.0, 1.0))
    b = w - q * vec2(clamp(w[..., 0] / q[..., 0], 0.0, 1.0), torch.ones_like(w[..., 0]))
    d = torch.minimum(dot(a, a), dot(b, b))
    t = torch.maximum(-(w[..., 0] * q[..., 1] - w[..., 1] * q[..., 0]), -(w[..., 1] - q[..., 1]))
    return sqrt0(d) * sign(t)


def _unit2(s: Tensor, c: Tensor) -> Tensor:
    v = vec2(s, c)
    return v / _s(torch.clamp(length(v), min=1e-6))


def sdInfCone(p: Tensor, s: Tensor, c: Tensor) -> Tensor:
    cs = _unit2(s, c)
    q = vec2(length(xz(p)), -p[..., 1])
    d = length(q - cs * _s(torch.clamp(dot(q, cs), min=0.0)))
    return torch.where(q[..., 0] * cs[..., 1] - q[..., 1] * cs[..., 0] < 0.0, -d, d)


def sdPlane(p: Tensor, nx: Tensor, ny: Tensor, nz: Tensor, d: Tensor) -> Tensor:
    n = vec3(nx, ny, nz)
    return (dot(p, n) + d) / torch.clamp(length(n), min=1e-6)


def sdHexPrism(p: Tensor, ha: Tensor, hz: Tensor) -> Tensor:
    kx, ky, kz = -0.8660254, 0.5, 0.57735
    p = torch.abs(p)
    m = torch.clamp(kx * p[..., 0] + ky * p[..., 1], max=0.0)
    px, py = p[..., 0] - 2.0 * m * kx, p[..., 1] - 2.0 * m * ky
    dx = length(vec2(px - clamp(px, -kz * ha, kz * ha), py - ha)) * sign(py - ha)
    return _rect(dx, p[..., 2] - hz)


def sdTriPrism(p: Tensor, s: Tensor, hz: Tensor) -> Tensor:
    q = torch.abs(p)
    return torch.maximum(q[..., 2] - hz,
                         torch.maximum(q[..., 0] * 0.866025 + p[..., 1] * 0.5, -p[..., 1]) - s * 0.5)


def sdCapsule(p, ax, ay, az, bx, by, bz, r) -> Tensor:
    return udSegment(p, vec3(ax, ay, az), vec3(bx, by, bz)) - r


def sdInfiniteCylinder(p: Tensor, cx: Tensor, cz: Tensor, r: Tensor) -> Tensor:
    return length(xz(p) - vec2(cx, cz)) - r


def sdBox(p: Tensor, s: Tensor) -> Tensor:
    q = torch.abs(p) - _s(s)
    return length(maxv(q, 0.0)) + torch.clamp(q.max(-1).values, max=0.0)


def sdRoundBox(p: Tensor, s: Tensor, r: Tensor) -> Tensor:
    q = torch.abs(p) - _s(s)
    return length(maxv(q, 0.0)) + torch.clamp(q.max(-1).values, max=0.0) - r


def sdRoundedCylinder(p: Tensor, ra: Tensor, rb: Tensor, h: Tensor) -> Tensor:
    return _rect(length(xz(p)) - 2.0 * ra + rb, torch.abs(p[..., 1]) - h) - rb


def _box_part(x: Tensor, y: Tensor, z: Tensor) -> Tensor:
    return (length(maxv(vec3(x, y, z), 0.0))
            + torch.clamp(torch.maximum(x, torch.maximum(y, z)), max=0.0))


def sdBoxFrame(p: Tensor, bx: Tensor, by: Tensor, bz: Tensor, e: Tensor) -> Tensor:
    p = torch.abs(p) - vec3(bx, by, bz)
    q = torch.abs(p + _s(e)) - _s(e)
    (px, py, pz), (qx, qy, qz) = p.unbind(-1), q.unbind(-1)
    return torch.minimum(torch.minimum(_box_part(px, qy, qz), _box_part(qx, py, qz)),
                         _box_part(qx, qy, pz))


def sdSolidAngle(p: Tensor, s: Tensor, c: Tensor, ra: Tensor) -> Tensor:
    cs = _unit2(s, c)
    q = vec2(length(xz(p)), p[..., 1])
    l = length(q) - ra
    m = length(q - cs * _s(clamp(dot(q, cs), 0.0, ra)))
    return torch.maximum(l, m * sign(cs[..., 1] * q[..., 0] - cs[..., 0] * q[..., 1]))


def sdCutSphere(p: Tensor, r: Tensor, h: Tensor) -> Tensor:
    h = clamp(h, -r, r)
    w = sqrt0(r * r - h * h)
    q = vec2(length(xz(p)), p[..., 1])
    qx, qy = q[..., 0], q[..., 1]
    s = torch.maximum((h - r) * qx * qx + w * w * (h + r - 2.0 * qy), h * qx - w * qy)
    return torch.where(s < 0.0, length(q) - r,
                       torch.where(qx < w, h - qy, length(q - vec2(w, h))))


def sdCutHollowSphere(p: Tensor, r: Tensor, h: Tensor, t: Tensor) -> Tensor:
    h = clamp(h, -r, r)
    w = sqrt0(r * r - h * h)
    q = vec2(length(xz(p)), p[..., 1])
    return torch.where(h * q[..., 0] < w * q[..., 1], length(q - vec2(w, h)),
                       torch.abs(length(q) - r)) - t


def sdDeathStar(p2: Tensor, ra: Tensor, rb: Tensor, d: Tensor) -> Tensor:
    a = (ra * ra - rb * rb + d * d) / (2.0 * d)
    b = sqrt0(ra * ra - a * a)
    p = vec2(p2[..., 0], length(p2[..., [1, 2]]))
    cond = p[..., 0] * b - p[..., 1] * a > d * torch.clamp(b - p[..., 1], min=0.0)
    return torch.where(cond, length(p - vec2(a, b)),
                       torch.maximum(length(p) - ra, -(length(p - vec2(d, torch.zeros_like(d))) - rb)))


def sdRoundCone(p: Tensor, r1: Tensor, r2: Tensor, h: Tensor) -> Tensor:
    b = (r1 - r2) / h
    a = sqrt0(1.0 - b * b)
    q = vec2(length(xz(p)), p[..., 1])
    k = dot(q, vec2(-b, a))
    return torch.where(k < 0.0, length(q) - r1,
                       torch.where(k > a * h, length(q - vec2(torch.zeros_like(h), h)) - r2,
                                   dot(q, vec2(a, b)) - r1))


def sdEllipsoid(p: Tensor, rx: Tensor, ry: Tensor, rz: Tensor) -> Tensor:
    r = vec3(rx, ry, rz)
    k0 = length(p / r)
    k1 = length(p / (r * r))
    rmin = torch.minimum(rx, torch.minimum(ry, rz))
    return torch.where(k1 < 1e-12, -rmin + torch.zeros_like(k1),
                       torch.maximum(k0 * (k0 - 1.0) / torch.clamp(k1, min=1e-12), -rmin))


def sdRhombus(p: Tensor, la: Tensor, lb: Tensor, h: Tensor, ra: Tensor) -> Tensor:
    p = torch.abs(p)
    b = vec2(la, lb)
    f = clamp(ndot(b, b - 2.0 * xy(p)) / dot(b, b), -1.0, 1.0)
    b0, b1 = b[..., 0], b[..., 1]
    qx = (length(xy(p) - 0.5 * b * vec2(1.0 - f, 1.0 + f))
          * sign(p[..., 0] * b1 + p[..., 1] * b0 - b0 * b1) - ra)
    return _rect(qx, p[..., 2] - h)


def sdOctahedron(p: Tensor, s: Tensor) -> Tensor:
    p = torch.abs(p)
    m = p[..., 0] + p[..., 1] + p[..., 2] - s
    c1, c2, c3 = 3.0 * p[..., 0] < m, 3.0 * p[..., 1] < m, 3.0 * p[..., 2] < m
    q = torch.where(c1.unsqueeze(-1), p,
                    torch.where(c2.unsqueeze(-1), p[..., [1, 2, 0]], p[..., [2, 0, 1]]))
    k = clamp(0.5 * (q[..., 2] - q[..., 1] + s), 0.0, s)
    face = length(vec3(q[..., 0], q[..., 1] - s + k, q[..., 2] - k))
    return torch.where(c1 | c2 | c3, face, m * 0.57735027)


def sdPyramid(p: Tensor, h: Tensor) -> Tensor:
    m2 = h * h + 0.25
    ax, az = torch.abs(p[..., 0]), torch.abs(p[..., 2])
    swap = az > ax
    px, pz = torch.where(swap, az, ax) - 0.5, torch.where(swap, ax, az) - 0.5
    py = p[..., 1]
    qx, qy, qz = pz, h * py - 0.5 * px, h * px + 0.5 * py
    s = torch.clamp(-qx, min=0.0)
    t = clamp((qy - 0.5 * pz) / (m2 + 0.25), 0.0, 1.0)
    a = m2 * (qx + s) * (qx + s) + qy * qy
    b = m2 * (qx + 0.5 * t) * (qx + 0.5 * t) + (qy - m2 * t) * (qy - m2 * t)
    d2 = torch.where(torch.minimum(qy, -qx * m2 - qy * 0.5) > 0.0, torch.zeros_like(a),
                     torch.minimum(a, b))
    sides = sqrt0((d2 + qz * qz) / m2) * sign(torch.maximum(qz, -py))
    base = length(vec3(torch.clamp(px, min=0.0), py, torch.clamp(pz, min=0.0)))
    return torch.where(py < 0.0, base, torch.maximum(sides, -py))


def _edge2(e: Tensor, pe: Tensor) -> Tensor:
    """Squared distance from pe (relative to the edge's start) to the edge vector e."""
    return dot2(e * _s(clamp(dot(e, pe) / dot2(e), 0.0, 1.0)) - pe)


def sdTriangle(p, ax, ay, az, bx, by, bz, cx, cy, cz) -> Tensor:
    a, b, c = vec3(ax, ay, az), vec3(bx, by, bz), vec3(cx, cy, cz)
    ba, pa = b - a, p - a
    cb, pb = c - b, p - b
    ac, pc = a - c, p - c
    nor = cross(ba, ac)
    inside = (sign(dot(cross(ba, nor), pa)) + sign(dot(cross(cb, nor), pb))
              + sign(dot(cross(ac, nor), pc)))
    edges = torch.minimum(torch.minimum(_edge2(ba, pa), _edge2(cb, pb)), _edge2(ac, pc))
    face = dot(nor, pa) * dot(nor, pa) / dot2(nor)
    return sqrt0(torch.where(inside < 2.0, edges, face))


def sdQuad(p, ax, ay, az, bx, by, bz, cx, cy, cz, dx, dy, dz) -> Tensor:
    return torch.minimum(sdTriangle(p, ax, ay, az, bx, by, bz, cx, cy, cz),
                         sdTriangle(p, ax, ay, az, cx, cy, cz, dx, dy, dz))


def sdFractal(p: Tensor, it: Tensor, sc: Tensor, of: Tensor) -> Tensor:
    n = clamp(torch.floor(it), 1.0, 12.0)
    z = p
    for i in range(12):
        active = i < n
        if not bool(torch.any(active)):
            break
        x, y, w = z.unbind(-1)
        f = x + y < 0.0
        x, y = torch.where(f, -y, x), torch.where(f, -x, y)
        f = x + w < 0.0
        x, w = torch.where(f, -w, x), torch.where(f, -x, w)
        f = y + w < 0.0
        y, w = torch.where(f, -w, y), torch.where(f, -y, w)
        folded = vec3(x, y, w) * _s(sc) - _s(of * (sc - 1.0))
        z = torch.where(_s(active), folded, z)
    x, y, w = z.unbind(-1)
    tet = torch.maximum(torch.maximum(-x - y - w, x + y - w), torch.maximum(x - y + w, -x + y + w))
    return (tet - of) * 0.57735027 * torch.pow(sc, -n)


def sdTesseract(p: Tensor, a: Tensor, b: Tensor, r: Tensor) -> Tensor:
    p = torch.abs(p)
    o = torch.zeros_like(a)
    va, vb = vec3(a, a, a), vec3(b, b, b)
    d = udSegment(p, va, vb)
    for end in (vec3(o, a, a), vec3(a, o, a), vec3(a, a, o)):
        d = torch.minimum(d, udSegment(p, va, end))
    for end in (vec3(o, b, b), vec3(b, o, b), vec3(b, b, o)):
        d = torch.minimum(d, udSegment(p, vb, end))
    return d - r


def sdBox3(p: Tensor, bx: Tensor, by: Tensor, bz: Tensor) -> Tensor:
    q = torch.abs(p) - vec3(bx, by, bz)
    return length(maxv(q, 0.0)) + torch.clamp(q.max(-1).values, max=0.0)


def sdRoundBox3(p: Tensor, bx: Tensor, by: Tensor, bz: Tensor, r: Tensor) -> Tensor:
    rr = torch.minimum(r, torch.minimum(bx, torch.minimum(by, bz)))
    q = torch.abs(p) - vec3(bx, by, bz) + _s(rr)
    return length(maxv(q, 0.0)) + torch.clamp(q.max(-1).values, max=0.0) - rr


def sdVerticalCapsule(p: Tensor, h: Tensor, r: Tensor) -> Tensor:
    y = p[..., 1] - clamp(p[..., 1], -h, h)
    return length(vec3(p[..., 0], y, p[..., 2])) - r


def sdCylinderAB(p, ax, ay, az, bx, by, bz, r) -> Tensor:
    ba = vec3(bx, by, bz) - vec3(ax, ay, az)
    pa = p - vec3(ax, ay, az)
    baba = dot(ba, ba)
    paba = dot(pa, ba)
    x = length(pa * _s(baba) - ba * _s(paba)) - r * baba
    y = torch.abs(paba - baba * 0.5) - baba * 0.5
    x2 = x * x
    y2 = y * y * baba
    zero = torch.zeros_like(x2)
    d = torch.where(torch.maximum(x, y) < 0.0, -torch.minimum(x2, y2),
                    torch.where(x > 0.0, x2, zero) + torch.where(y > 0.0, y2, zero))
    return sign(d) * sqrt0(torch.abs(d)) / baba


def sdConeAB(p, ax, ay, az, bx, by, bz, ra, rb) -> Tensor:
    a, b = vec3(ax, ay, az), vec3(bx, by, bz)
    rba = rb - ra
    baba = dot(b - a, b - a)
    papa = dot(p - a, p - a)
    paba = dot(p - a, b - a) / baba
    x = sqrt0(papa - paba * paba * baba)
    cax = torch.clamp(x - torch.where(paba < 0.5, ra, rb), min=0.0)
    cay = torch.abs(paba - 0.5) - 0.5
    k = rba * rba + baba
    f = clamp((rba * (x - ra) + paba * baba) / k, 0.0, 1.0)
    cbx = x - ra - f * rba
    cby = paba - f
    d = torch.minimum(cax * cax + cay * cay * baba, cbx * cbx + cby * cby * baba)
    return torch.where((cbx < 0.0) & (cay < 0.0), -1.0, 1.0).to(p.dtype) * sqrt0(d)


def sdRoundConeAB(p, ax, ay, az, bx, by, bz, r1, r2) -> Tensor:
    ba = vec3(bx, by, bz) - vec3(ax, ay, az)
    l2 = dot(ba, ba)
    rr = r1 - r2
    a2 = l2 - rr * rr
    il2 = 1.0 / l2
    pa = p - vec3(ax, ay, az)
    y = dot(pa, ba)
    z = y - l2
    x2 = dot2(pa * _s(l2) - ba * _s(y))
    y2 = y * y * l2
    z2 = z * z * l2
    k = sign(rr) * rr * rr * x2
    return torch.where(sign(z) * a2 * z2 > k, sqrt0(x2 + z2) * il2 - r2,
                       torch.where(sign(y) * a2 * y2 < k, sqrt0(x2 + y2) * il2 - r1,
                                   (sqrt0(x2 * a2 * il2) + y * rr) * il2 - r1))


def sdVesicaSegment(p, ax, ay, az, bx, by, bz, w) -> Tensor:
    a, b = vec3(ax, ay, az), vec3(bx, by, bz)
    c = (a + b) * 0.5
    l = length(b - a)
    v = (b - a) / _s(l)
    y = dot(p - c, v)
    q = vec2(length(p - c - _s(y) * v), torch.abs(y))
    r = 0.5 * l
    d = 0.5 * (r * r - w * w) / w
    tip = r * q[..., 0] < d * (q[..., 1] - r)
    zero = torch.zeros_like(q[..., 0])
    hx = torch.where(tip, zero, -d + zero)
    hy = torch.where(tip, r + zero, zero)
    hz = torch.where(tip, zero, d + w + zero)
    return length(q - vec2(hx, hy)) - hz


def sdOctagonPrism(p: Tensor, r: Tensor, h: Tensor) -> Tensor:
    kx, ky, kz = -0.9238795325, 0.3826834323, 0.4142135623
    p = torch.abs(p)
    px, py = p[..., 0], p[..., 1]
    m = torch.clamp(kx * px + ky * py, max=0.0)
    px, py = px - 2.0 * m * kx, py - 2.0 * m * ky
    m = torch.clamp(-kx * px + ky * py, max=0.0)
    px, py = px + 2.0 * m * kx, py - 2.0 * m * ky
    px, py = px - clamp(px, -kz * r, kz * r), py - r
    return _rect(length(vec2(px, py)) * sign(py), p[..., 2] - h)


def sdHorseshoe(p: Tensor, an: Tensor, r: Tensor, le: Tensor, wx: Tensor, wz: Tensor) -> Tensor:
    cx, cy = torch.cos(an), torch.sin(an)
    px, py = torch.abs(p[..., 0]), p[..., 1]
    l = length(vec2(px, py))
    px, py = -cx * px + cy * py, cy * px + cx * py
    px, py = torch.where((py > 0.0) | (px > 0.0), px, l * sign(-cx)), torch.where(px > 0.0, py, l)
    px, py = px - le, torch.abs(py - r)
    qx = length(maxv(vec2(px, py), 0.0)) + torch.clamp(torch.maximum(px, py), max=0.0)
    return _rect(torch.abs(qx) - wx, torch.abs(p[..., 2]) - wz)


def sdTube(p: Tensor, r: Tensor, t: Tensor, h: Tensor) -> Tensor:
    return _rect(torch.abs(length(xz(p)) - r + 0.5 * t) - 0.5 * t, torch.abs(p[..., 1]) - h)


def sdEgg(p: Tensor, ra: Tensor, rb: Tensor) -> Tensor:
    k = 1.7320508
    qx, qy = length(xz(p)), p[..., 1]
    r = torch.clamp(ra - rb, min=0.0)
    d = torch.where(qy < 0.0, length(vec2(qx, qy)) - r,
                    torch.where(k * (qx + r) < qy, length(vec2(qx, qy - k * r)),
                                length(vec2(qx + r, qy)) - 2.0 * r))
    return d - rb


def sdEquilateralPrism(p: Tensor, s: Tensor, h: Tensor) -> Tensor:
    k = 1.7320508
    qx, qy = torch.abs(p[..., 0]) - s, p[..., 1] + s / k
    f = qx + k * qy > 0.0
    qx, qy = torch.where(f, (qx - k * qy) / 2.0, qx), torch.where(f, (-k * qx - qy) / 2.0, qy)
    qx = qx - clamp(qx, -2.0 * s, 0.0)
    return extrude(-length(vec2(qx, qy)) * sign(qy), p[..., 2], h)


def _reflect_min(q: Tensor, kx: float, ky: float, use_max: bool = False) -> Tensor:
    """q -= 2 min(dot(k, q), 0) k (max with use_max), as in the GLSL polygon folds."""
    t = kx * q[..., 0] + ky * q[..., 1]
    t = torch.clamp(t, min=0.0) if use_max else torch.clamp(t, max=0.0)
    return vec2(q[..., 0] - 2.0 * t * kx, q[..., 1] - 2.0 * t * ky)


def sdPentagonPrism(p: Tensor, r: Tensor, h: Tensor) -> Tensor:
    kx, ky, kz = 0.809016994, 0.587785252, 0.726542528
    q = vec2(torch.abs(p[..., 0]), p[..., 1])
    q = _reflect_min(q, -kx, ky)
    q = _reflect_min(q, kx, ky)
    q = q - vec2(clamp(q[..., 0], -r * kz, r * kz), r + torch.zeros_like(q[..., 0]))
    return extrude(length(q) * sign(q[..., 1]), p[..., 2], h)


def sdStarPrism(p: Tensor, r: Tensor, rf: Tensor, h: Tensor) -> Tensor:
    k1x, k1y = 0.809016994375, -0.587785252292
    q = vec2(torch.abs(p[..., 0]), p[..., 1])
    q = _reflect_min(q, k1x, k1y, use_max=True)
    q = _reflect_min(q, -k1x, k1y, use_max=True)
    q = vec2(torch.abs(q[..., 0]), q[..., 1] - r)
    ba = vec2(rf * -k1y, rf * k1x - 1.0)
    t = clamp(dot(q, ba) / dot(ba, ba), 0.0, r)
    d = length(q - ba * _s(t)) * sign(q[..., 1] * ba[..., 0] - q[..., 0] * ba[..., 1])
    return extrude(d, p[..., 2], h)


def sdHeartPrism(p: Tensor, s: Tensor, h: Tensor) -> Tensor:
    q = vec2(torch.abs(p[..., 0]), p[..., 1] + 0.5 * s) / _s(s)
    qx, qy = q[..., 0], q[..., 1]
    lobe = sqrt0(dot2(q - vec2(0.25, 0.75).to(q.dtype))) - 0.35355339
    tip = sqrt0(torch.minimum(dot2(q - vec2(0.0, 1.0).to(q.dtype)),
                              dot2(q - 0.5 * torch.clamp(qx + qy, min=0.0).unsqueeze(-1)))) * sign(qx - qy)
    return extrude(torch.where(qy + qx > 1.0, lobe, tip) * s, p[..., 2], h)


def sdCross(p: Tensor, l: Tensor, w: Tensor) -> Tensor:
    dx = sdBox3(p, l, w, w)
    dy = sdBox3(p, w, l, w)
    dz = sdBox3(p, w, w, l)
    return torch.minimum(dx, torch.minimum(dy, dz))


def sdMenger(p: Tensor, s: Tensor, it: Tensor) -> Tensor:
    n = clamp(torch.floor(it), 1.0, 6.0)
    u = p / _s(s)
    one = torch.ones_like(s)
    d = sdBox3(u, one, one, one)
    m = 1.0
    for i in range(6):
        active = i < n
        if not bool(torch.any(active)):
            break
        a = torch.remainder(u * m, 2.0) - 1.0
        m *= 3.0
        r = torch.abs(1.0 - 3.0 * torch.abs(a))
        da = torch.maximum(r[..., 0], r[..., 1])
        db = torch.maximum(r[..., 1], r[..., 2])
        dc = torch.maximum(r[..., 2], r[..., 0])
        c = (torch.minimum(da, torch.minimum(db, dc)) - 1.0) / m
        d = torch.where(active, torch.maximum(d, c), d)
    return d * s
