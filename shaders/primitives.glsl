// The primitive library: one function per primitive, named sd<Name>, point p first, then the
// dimension slots the primitive uses as floats, in the order listed in sdfcore/primitives.py.
// Every function returns a distance in the primitive's local frame: exact, a bound (never more
// than the true distance), or unsigned, as its table row says. The torch twin of each function
// lives in sdfcore/sdf_torch.py under the same name, and tests/test_parity.py proves they agree.
// Most formulas are Inigo Quilez's (iquilezles.org/articles/distfunctions), adapted to the
// original SDFNet's slot meanings; where a guard was added (a clamp under a sqrt, a normalised
// direction) the torch twin has the same guard.
//
// Layout rules that sdfcore/codegen.py relies on to pick only what a scene uses:
// every function starts at column 0 with its return type (braces balanced; no braces in comments);
// helpers (dot2, ndot, udSegment, extrude) are functions too and are pulled in when called.

float dot2(vec2 v) { return dot(v, v); }

float dot2(vec3 v) { return dot(v, v); }

float ndot(vec2 a, vec2 b) { return a.x * b.x - a.y * b.y; }

// distance from p to the segment a-b
float udSegment(vec3 p, vec3 a, vec3 b) {
    vec3 pa = p - a;
    vec3 ba = b - a;
    float h = clamp(dot(pa, ba) / max(dot2(ba), 1e-12), 0.0, 1.0);
    return length(pa - ba * h);
}

// exact extrusion along z of a 2D distance d by half-length h
float extrude(float d, float pz, float h) {
    vec2 w = vec2(d, abs(pz) - h);
    return min(max(w.x, w.y), 0.0) + length(max(w, 0.0));
}

// 0: vertical capped cylinder, radius a in xz, half-height b along y. Exact.
float sdCylinder(vec3 p, float r, float h) {
    vec2 d = abs(vec2(length(p.xz), p.y)) - vec2(r, h);
    return min(max(d.x, d.y), 0.0) + length(max(d, 0.0));
}

// 1 and 16: capped cone, half-height h, radius r1 at y = -h and r2 at y = +h. Exact.
float sdCappedCone(vec3 p, float h, float r1, float r2) {
    vec2 q = vec2(length(p.xz), p.y);
    vec2 k1 = vec2(r2, h);
    vec2 k2 = vec2(r2 - r1, 2.0 * h);
    vec2 ca = vec2(q.x - min(q.x, (q.y < 0.0) ? r1 : r2), abs(q.y) - h);
    vec2 cb = q - k1 + k2 * clamp(dot(k1 - q, k2) / dot2(k2), 0.0, 1.0);
    float s = (cb.x < 0.0 && ca.y < 0.0) ? -1.0 : 1.0;
    return s * sqrt(min(dot2(ca), dot2(cb)));
}

// 2: sphere of radius r. Exact.
float sdSphere(vec3 p, float r) {
    return length(p) - r;
}

// 3: torus, ring of radius ra in the xy plane (axis z) as the original, tube radius rb. Exact.
float sdTorus(vec3 p, float ra, float rb) {
    vec2 q = vec2(length(p.xy) - ra, p.z);
    return length(q) - rb;
}

// 4: capped torus in the xy plane, ring radius ra, tube rb, the ring kept within the half-angle
// an (radians) of +y. The original built IQ's sin/cos pair as (c, c); here c is the angle. Exact.
float sdCappedTorus(vec3 p, float ra, float rb, float an) {
    vec2 sc = vec2(sin(an), cos(an));
    p.x = abs(p.x);
    float k = (sc.y * p.x > sc.x * p.y) ? dot(p.xy, sc) : length(p.xy);
    return sqrt(max(dot(p, p) + ra * ra - 2.0 * ra * k, 0.0)) - rb;
}

// 5: chain link, straight half-length le along y, ring radius r1 (xy plane), tube r2. Exact.
float sdLink(vec3 p, float le, float r1, float r2) {
    vec3 q = vec3(p.x, max(abs(p.y) - le, 0.0), p.z);
    return length(vec2(length(q.xy) - r1, q.z)) - r2;
}

// 6: cone, apex at the origin, base at y = -h, radius over height = s / c. Exact.
float sdCone(vec3 p, float s, float c, float h) {
    vec2 q = h * vec2(s / c, -1.0);
    vec2 w = vec2(length(p.xz), p.y);
    vec2 a = w - q * clamp(dot(w, q) / dot(q, q), 0.0, 1.0);
    vec2 b = w - q * vec2(clamp(w.x / q.x, 0.0, 1.0), 1.0);
    float d = min(dot(a, a), dot(b, b));
    float t = max(-(w.x * q.y - w.y * q.x), -(w.y - q.y));
    return sqrt(d) * sign(t);
}

// 7: infinite cone, apex at the origin opening down, (s, c) the sin/cos of the half-angle
// (normalised here, so any positive pair works). Exact.
float sdInfCone(vec3 p, float s, float c) {
    vec2 cs = vec2(s, c) / max(length(vec2(s, c)), 1e-6);
    vec2 q = vec2(length(p.xz), -p.y);
    float d = length(q - cs * max(dot(q, cs), 0.0));
    return d * ((q.x * cs.y - q.y * cs.x < 0.0) ? -1.0 : 1.0);
}

// 8: plane dot(p, n) + d = 0 with n = (nx, ny, nz); divided by |n| so it is exact for any n.
float sdPlane(vec3 p, float nx, float ny, float nz, float d) {
    vec3 n = vec3(nx, ny, nz);
    return (dot(p, n) + d) / max(length(n), 1e-6);
}

// 9: hexagonal prism, apothem ha in xy, half-length hz along z. Exact.
float sdHexPrism(vec3 p, float ha, float hz) {
    const vec3 k = vec3(-0.8660254, 0.5, 0.57735);
    p = abs(p);
    p.xy -= 2.0 * min(dot(k.xy, p.xy), 0.0) * k.xy;
    vec2 d = vec2(length(p.xy - vec2(clamp(p.x, -k.z * ha, k.z * ha), ha)) * sign(p.y - ha),
                  p.z - hz);
    return min(max(d.x, d.y), 0.0) + length(max(d, 0.0));
}

// 10: triangular prism, triangle size s in xy (apex up), half-length hz along z. A bound.
float sdTriPrism(vec3 p, float s, float hz) {
    vec3 q = abs(p);
    return max(q.z - hz, max(q.x * 0.866025 + p.y * 0.5, -p.y) - s * 0.5);
}

// 11: capsule from (ax, ay, az) to (bx, by, bz), radius r. Exact.
float sdCapsule(vec3 p, float ax, float ay, float az, float bx, float by, float bz, float r) {
    return udSegment(p, vec3(ax, ay, az), vec3(bx, by, bz)) - r;
}

// 12: infinite vertical cylinder through (cx, y, cz), radius r. Exact.
float sdInfiniteCylinder(vec3 p, float cx, float cz, float r) {
    return length(p.xz - vec2(cx, cz)) - r;
}

// 13: cube of half-size s. Exact.
float sdBox(vec3 p, float s) {
    vec3 q = abs(p) - vec3(s);
    return length(max(q, 0.0)) + min(max(q.x, max(q.y, q.z)), 0.0);
}

// 14: rounded cube as the original drew it: the cube of half-size s grown by the rounding
// radius r (overall half-size s + r). Exact.
float sdRoundBox(vec3 p, float s, float r) {
    vec3 q = abs(p) - vec3(s);
    return length(max(q, 0.0)) + min(max(q.x, max(q.y, q.z)), 0.0) - r;
}

// 15: IQ's rounded cylinder: outer radius 2 ra, edge rounding rb, flat half-height h (the
// rounding adds rb above it). Exact.
float sdRoundedCylinder(vec3 p, float ra, float rb, float h) {
    vec2 d = vec2(length(p.xz) - 2.0 * ra + rb, abs(p.y) - h);
    return min(max(d.x, d.y), 0.0) + length(max(d, 0.0)) - rb;
}

// 17: box frame, half-extents (bx, by, bz), edge thickness e. Exact.
float sdBoxFrame(vec3 p, float bx, float by, float bz, float e) {
    p = abs(p) - vec3(bx, by, bz);
    vec3 q = abs(p + e) - e;
    return min(min(
        length(max(vec3(p.x, q.y, q.z), 0.0)) + min(max(p.x, max(q.y, q.z)), 0.0),
        length(max(vec3(q.x, p.y, q.z), 0.0)) + min(max(q.x, max(p.y, q.z)), 0.0)),
        length(max(vec3(q.x, q.y, p.z), 0.0)) + min(max(q.x, max(q.y, p.z)), 0.0));
}

// 18: solid angle about +y, (s, c) the sin/cos of the angle (normalised here), radius ra. Exact.
float sdSolidAngle(vec3 p, float s, float c, float ra) {
    vec2 cs = vec2(s, c) / max(length(vec2(s, c)), 1e-6);
    vec2 q = vec2(length(p.xz), p.y);
    float l = length(q) - ra;
    float m = length(q - cs * clamp(dot(q, cs), 0.0, ra));
    return max(l, m * sign(cs.y * q.x - cs.x * q.y));
}

// 19: sphere of radius r cut flat at y = h, the part above kept (h clamped to [-r, r]). Exact.
float sdCutSphere(vec3 p, float r, float h) {
    h = clamp(h, -r, r);
    float w = sqrt(max(r * r - h * h, 0.0));
    vec2 q = vec2(length(p.xz), p.y);
    float s = max((h - r) * q.x * q.x + w * w * (h + r - 2.0 * q.y), h * q.x - w * q.y);
    return (s < 0.0) ? length(q) - r : (q.x < w) ? h - q.y : length(q - vec2(w, h));
}

// 20: spherical shell of radius r, thickness t, cut at y = h (clamped to [-r, r]), the bowl
// below kept. Exact.
float sdCutHollowSphere(vec3 p, float r, float h, float t) {
    h = clamp(h, -r, r);
    float w = sqrt(max(r * r - h * h, 0.0));
    vec2 q = vec2(length(p.xz), p.y);
    return ((h * q.x < w * q.y) ? length(q - vec2(w, h)) : abs(length(q) - r)) - t;
}

// 21: death star: sphere ra minus sphere rb centred at (d, 0, 0). Exact.
float sdDeathStar(vec3 p2, float ra, float rb, float d) {
    float a = (ra * ra - rb * rb + d * d) / (2.0 * d);
    float b = sqrt(max(ra * ra - a * a, 0.0));
    vec2 p = vec2(p2.x, length(p2.yz));
    if (p.x * b - p.y * a > d * max(b - p.y, 0.0)) return length(p - vec2(a, b));
    return max(length(p) - ra, -(length(p - vec2(d, 0.0)) - rb));
}

// 22: round cone, sphere r1 at the origin, sphere r2 at y = h. Exact.
float sdRoundCone(vec3 p, float r1, float r2, float h) {
    float b = (r1 - r2) / h;
    float a = sqrt(max(1.0 - b * b, 0.0));
    vec2 q = vec2(length(p.xz), p.y);
    float k = dot(q, vec2(-b, a));
    if (k < 0.0) return length(q) - r1;
    if (k > a * h) return length(q - vec2(0.0, h)) - r2;
    return dot(q, vec2(a, b)) - r1;
}

// 23: ellipsoid of radii (rx, ry, rz). A bound.
float sdEllipsoid(vec3 p, float rx, float ry, float rz) {
    vec3 r = vec3(rx, ry, rz);
    float k0 = length(p / r);
    float k1 = length(p / (r * r));
    // Inside, no point is deeper than the smallest radius: capping there keeps the bound and
    // makes it continuous at the centre, where the formula is 0 / 0.
    float rmin = min(rx, min(ry, rz));
    if (k1 < 1e-12) return -rmin;
    return max(k0 * (k0 - 1.0) / k1, -rmin);
}

// 24: rhombus of diagonals 2 la (x) and 2 lb (y) in the xy plane, half-thickness h along z,
// rounding ra. Exact.
float sdRhombus(vec3 p, float la, float lb, float h, float ra) {
    p = abs(p);
    vec2 b = vec2(la, lb);
    float f = clamp(ndot(b, b - 2.0 * p.xy) / dot(b, b), -1.0, 1.0);
    vec2 q = vec2(length(p.xy - 0.5 * b * vec2(1.0 - f, 1.0 + f)) * sign(p.x * b.y + p.y * b.x - b.x * b.y) - ra,
                  p.z - h);
    return min(max(q.x, q.y), 0.0) + length(max(q, 0.0));
}

// 25: regular octahedron, centre-to-vertex distance s. Exact.
float sdOctahedron(vec3 p, float s) {
    p = abs(p);
    float m = p.x + p.y + p.z - s;
    vec3 q;
    if (3.0 * p.x < m) q = p.xyz;
    else if (3.0 * p.y < m) q = p.yzx;
    else if (3.0 * p.z < m) q = p.zxy;
    else return m * 0.57735027;
    float k = clamp(0.5 * (q.z - q.y + s), 0.0, s);
    return length(vec3(q.x, q.y - s + k, q.z - k));
}

// 26: pyramid of height h over the unit square base centred at the origin in y = 0. Exact.
// IQ's form measures the four sides only; the last two lines add the base: below y = 0 the
// nearest point of the solid is on the base square, inside the base may be nearer than a side.
float sdPyramid(vec3 p, float h) {
    float m2 = h * h + 0.25;
    p.xz = abs(p.xz);
    p.xz = (p.z > p.x) ? p.zx : p.xz;
    p.xz -= 0.5;
    vec3 q = vec3(p.z, h * p.y - 0.5 * p.x, h * p.x + 0.5 * p.y);
    float s = max(-q.x, 0.0);
    float t = clamp((q.y - 0.5 * p.z) / (m2 + 0.25), 0.0, 1.0);
    float a = m2 * (q.x + s) * (q.x + s) + q.y * q.y;
    float b = m2 * (q.x + 0.5 * t) * (q.x + 0.5 * t) + (q.y - m2 * t) * (q.y - m2 * t);
    float d2 = min(q.y, -q.x * m2 - q.y * 0.5) > 0.0 ? 0.0 : min(a, b);
    float sides = sqrt((d2 + q.z * q.z) / m2) * sign(max(q.z, -p.y));
    return p.y < 0.0 ? length(vec3(max(p.x, 0.0), p.y, max(p.z, 0.0))) : max(sides, -p.y);
}

// 27: unsigned distance to the triangle (ax, ay, az), (bx, by, bz), (cx, cy, cz).
float sdTriangle(vec3 p, float ax, float ay, float az, float bx, float by, float bz,
                 float cx, float cy, float cz) {
    vec3 a = vec3(ax, ay, az);
    vec3 b = vec3(bx, by, bz);
    vec3 c = vec3(cx, cy, cz);
    vec3 ba = b - a; vec3 pa = p - a;
    vec3 cb = c - b; vec3 pb = p - b;
    vec3 ac = a - c; vec3 pc = p - c;
    vec3 nor = cross(ba, ac);
    float inside = sign(dot(cross(ba, nor), pa)) + sign(dot(cross(cb, nor), pb))
                 + sign(dot(cross(ac, nor), pc));
    float edges = min(min(dot2(ba * clamp(dot(ba, pa) / dot2(ba), 0.0, 1.0) - pa),
                          dot2(cb * clamp(dot(cb, pb) / dot2(cb), 0.0, 1.0) - pb)),
                      dot2(ac * clamp(dot(ac, pc) / dot2(ac), 0.0, 1.0) - pc));
    float face = dot(nor, pa) * dot(nor, pa) / dot2(nor);
    return sqrt(max(inside < 2.0 ? edges : face, 0.0));
}

// 28: unsigned distance to the quad a, b, c, d (vertices in order, slots a..l), as the two
// triangles (a, b, c) and (a, c, d): the same as IQ's udQuad for a planar convex quad, and still
// a true distance when the four points are not coplanar.
float sdQuad(vec3 p, float ax, float ay, float az, float bx, float by, float bz,
             float cx, float cy, float cz, float dx, float dy, float dz) {
    return min(sdTriangle(p, ax, ay, az, bx, by, bz, cx, cy, cz),
               sdTriangle(p, ax, ay, az, cx, cy, cz, dx, dy, dz));
}

// 29: Sierpinski tetrahedron by the tetrahedral KIFS fold: iterations it (floored, clamped to
// 1..12), scale sc (> 1), size of the first tetrahedron (vertices at +-of on each axis) of.
// Each step folds into the corner at of * (1, 1, 1) and scales about it. A bound.
float sdFractal(vec3 p, float it, float sc, float of) {
    int n = int(clamp(floor(it), 1.0, 12.0));
    vec3 z = p;
    for (int i = 0; i < 12; i++) {
        if (i >= n) break;
        if (z.x + z.y < 0.0) z.xy = -z.yx;
        if (z.x + z.z < 0.0) z.xz = -z.zx;
        if (z.y + z.z < 0.0) z.yz = -z.zy;
        z = z * sc - vec3(of * (sc - 1.0));
    }
    float tet = max(max(-z.x - z.y - z.z, z.x + z.y - z.z), max(z.x - z.y + z.z, -z.x + z.y + z.z));
    return (tet - of) * 0.57735027 * pow(sc, -float(n));
}

// 30: tesseract as its Schlegel diagram: the outer cube frame (half-size a), the inner cube
// frame (half-size b) and the 8 edges joining their corners, all of edge radius r. Folding into
// the positive octant leaves 7 segments. Exact.
float sdTesseract(vec3 p, float a, float b, float r) {
    p = abs(p);
    float d = udSegment(p, vec3(a), vec3(b));
    d = min(d, udSegment(p, vec3(a), vec3(0.0, a, a)));
    d = min(d, udSegment(p, vec3(a), vec3(a, 0.0, a)));
    d = min(d, udSegment(p, vec3(a), vec3(a, a, 0.0)));
    d = min(d, udSegment(p, vec3(b), vec3(0.0, b, b)));
    d = min(d, udSegment(p, vec3(b), vec3(b, 0.0, b)));
    d = min(d, udSegment(p, vec3(b), vec3(b, b, 0.0)));
    return d - r;
}

// 31: box with half-extents (bx, by, bz). Exact.
float sdBox3(vec3 p, float bx, float by, float bz) {
    vec3 q = abs(p) - vec3(bx, by, bz);
    return length(max(q, 0.0)) + min(max(q.x, max(q.y, q.z)), 0.0);
}

// 32: rounded box, half-extents (bx, by, bz) with the rounding included, edge radius r
// (at most the smallest half-extent). Exact.
float sdRoundBox3(vec3 p, float bx, float by, float bz, float r) {
    float rr = min(r, min(bx, min(by, bz)));
    vec3 q = abs(p) - vec3(bx, by, bz) + rr;
    return length(max(q, 0.0)) + min(max(q.x, max(q.y, q.z)), 0.0) - rr;
}

// 33: vertical capsule, segment from y = -h to y = +h, radius r. Exact.
float sdVerticalCapsule(vec3 p, float h, float r) {
    p.y -= clamp(p.y, -h, h);
    return length(p) - r;
}

// 34: cylinder between points a and b, radius r. Exact.
float sdCylinderAB(vec3 p, float ax, float ay, float az, float bx, float by, float bz, float r) {
    vec3 ba = vec3(bx, by, bz) - vec3(ax, ay, az);
    vec3 pa = p - vec3(ax, ay, az);
    float baba = dot(ba, ba);
    float paba = dot(pa, ba);
    float x = length(pa * baba - ba * paba) - r * baba;
    float y = abs(paba - baba * 0.5) - baba * 0.5;
    float x2 = x * x;
    float y2 = y * y * baba;
    float d = (max(x, y) < 0.0) ? -min(x2, y2) : (((x > 0.0) ? x2 : 0.0) + ((y > 0.0) ? y2 : 0.0));
    return sign(d) * sqrt(abs(d)) / baba;
}

// 35: capped cone between points a (radius ra) and b (radius rb). Exact.
float sdConeAB(vec3 p, float ax, float ay, float az, float bx, float by, float bz, float ra, float rb) {
    vec3 a = vec3(ax, ay, az);
    vec3 b = vec3(bx, by, bz);
    float rba = rb - ra;
    float baba = dot(b - a, b - a);
    float papa = dot(p - a, p - a);
    float paba = dot(p - a, b - a) / baba;
    float x = sqrt(max(papa - paba * paba * baba, 0.0));
    float cax = max(0.0, x - ((paba < 0.5) ? ra : rb));
    float cay = abs(paba - 0.5) - 0.5;
    float k = rba * rba + baba;
    float f = clamp((rba * (x - ra) + paba * baba) / k, 0.0, 1.0);
    float cbx = x - ra - f * rba;
    float cby = paba - f;
    float s = (cbx < 0.0 && cay < 0.0) ? -1.0 : 1.0;
    return s * sqrt(max(min(cax * cax + cay * cay * baba, cbx * cbx + cby * cby * baba), 0.0));
}

// 36: round cone between spheres r1 at a and r2 at b. Exact.
float sdRoundConeAB(vec3 p, float ax, float ay, float az, float bx, float by, float bz, float r1, float r2) {
    vec3 ba = vec3(bx, by, bz) - vec3(ax, ay, az);
    float l2 = dot(ba, ba);
    float rr = r1 - r2;
    float a2 = l2 - rr * rr;
    float il2 = 1.0 / l2;
    vec3 pa = p - vec3(ax, ay, az);
    float y = dot(pa, ba);
    float z = y - l2;
    float x2 = dot2(pa * l2 - ba * y);
    float y2 = y * y * l2;
    float z2 = z * z * l2;
    float k = sign(rr) * rr * rr * x2;
    if (sign(z) * a2 * z2 > k) return sqrt(x2 + z2) * il2 - r2;
    if (sign(y) * a2 * y2 < k) return sqrt(x2 + y2) * il2 - r1;
    return (sqrt(max(x2 * a2 * il2, 0.0)) + y * rr) * il2 - r1;
}

// 37: vesica (two circular arcs revolved) with tips at a and b, half-width w. Exact.
float sdVesicaSegment(vec3 p, float ax, float ay, float az, float bx, float by, float bz, float w) {
    vec3 a = vec3(ax, ay, az);
    vec3 b = vec3(bx, by, bz);
    vec3 c = (a + b) * 0.5;
    float l = length(b - a);
    vec3 v = (b - a) / l;
    float y = dot(p - c, v);
    vec2 q = vec2(length(p - c - y * v), abs(y));
    float r = 0.5 * l;
    float d = 0.5 * (r * r - w * w) / w;
    vec3 h = (r * q.x < d * (q.y - r)) ? vec3(0.0, r, 0.0) : vec3(-d, 0.0, d + w);
    return length(q - h.xy) - h.z;
}

// 38: octagonal prism, apothem r in xy, half-length h along z. Exact.
float sdOctagonPrism(vec3 p, float r, float h) {
    const vec3 k = vec3(-0.9238795325, 0.3826834323, 0.4142135623);
    p = abs(p);
    p.xy -= 2.0 * min(dot(vec2(k.x, k.y), p.xy), 0.0) * vec2(k.x, k.y);
    p.xy -= 2.0 * min(dot(vec2(-k.x, k.y), p.xy), 0.0) * vec2(-k.x, k.y);
    p.xy -= vec2(clamp(p.x, -k.z * r, k.z * r), r);
    vec2 d = vec2(length(p.xy) * sign(p.y), p.z - h);
    return min(max(d.x, d.y), 0.0) + length(max(d, 0.0));
}

// 39: horseshoe in the xy plane, open toward +y: an arc of radius r about the origin with a
// gap of half-angle an (radians) around +y, straight legs of length le continuing its ends,
// cross-section half-sizes wx (in the plane) and wz (along z). Exact.
float sdHorseshoe(vec3 p, float an, float r, float le, float wx, float wz) {
    vec2 c = vec2(cos(an), sin(an));
    p.x = abs(p.x);
    float l = length(p.xy);
    p.xy = vec2(-c.x * p.x + c.y * p.y, c.y * p.x + c.x * p.y);
    p.xy = vec2((p.y > 0.0 || p.x > 0.0) ? p.x : l * sign(-c.x), (p.x > 0.0) ? p.y : l);
    p.xy = vec2(p.x, abs(p.y - r)) - vec2(le, 0.0);
    vec2 q = vec2(length(max(p.xy, 0.0)) + min(0.0, max(p.x, p.y)), p.z);
    vec2 d = abs(q) - vec2(wx, wz);
    return min(max(d.x, d.y), 0.0) + length(max(d, 0.0));
}

// 40: tube (hollow cylinder) along y, outer radius r, wall thickness t, half-height h. Exact.
float sdTube(vec3 p, float r, float t, float h) {
    vec2 d = vec2(abs(length(p.xz) - r + 0.5 * t) - 0.5 * t, abs(p.y) - h);
    return min(max(d.x, d.y), 0.0) + length(max(d, 0.0));
}

// 41: egg: revolved IQ 2D egg, bottom radius ra, top radius rb (a sphere if rb >= ra), axis y. Exact.
float sdEgg(vec3 p, float ra, float rb) {
    const float k = 1.7320508;
    vec2 q = vec2(length(p.xz), p.y);
    float r = max(ra - rb, 0.0);
    float d = (q.y < 0.0) ? length(q) - r
            : (k * (q.x + r) < q.y) ? length(vec2(q.x, q.y - k * r))
            : length(vec2(q.x + r, q.y)) - 2.0 * r;
    return d - rb;
}

// 42: equilateral triangular prism, side 2 s in xy (apex up, centroid at the origin),
// half-length h along z. Exact (unlike 10, a bound).
float sdEquilateralPrism(vec3 p, float s, float h) {
    const float k = 1.7320508;
    vec2 q = vec2(abs(p.x) - s, p.y + s / k);
    if (q.x + k * q.y > 0.0) q = vec2(q.x - k * q.y, -k * q.x - q.y) / 2.0;
    q.x -= clamp(q.x, -2.0 * s, 0.0);
    return extrude(-length(q) * sign(q.y), p.z, h);
}

// 43: pentagonal prism, apothem r in xy (a vertex up), half-length h along z. Exact.
float sdPentagonPrism(vec3 p, float r, float h) {
    const vec3 k = vec3(0.809016994, 0.587785252, 0.726542528);
    vec2 q = vec2(abs(p.x), p.y);
    q -= 2.0 * min(dot(vec2(-k.x, k.y), q), 0.0) * vec2(-k.x, k.y);
    q -= 2.0 * min(dot(vec2(k.x, k.y), q), 0.0) * vec2(k.x, k.y);
    q -= vec2(clamp(q.x, -r * k.z, r * k.z), r);
    return extrude(length(q) * sign(q.y), p.z, h);
}

// 44: five-pointed star prism, outer radius r, inner-to-outer ratio rf in (0, 1), half-length h. Exact.
float sdStarPrism(vec3 p, float r, float rf, float h) {
    const vec2 k1 = vec2(0.809016994375, -0.587785252292);
    const vec2 k2 = vec2(-0.809016994375, -0.587785252292);
    vec2 q = vec2(abs(p.x), p.y);
    q -= 2.0 * max(dot(k1, q), 0.0) * k1;
    q -= 2.0 * max(dot(k2, q), 0.0) * k2;
    q.x = abs(q.x);
    q.y -= r;
    vec2 ba = rf * vec2(-k1.y, k1.x) - vec2(0.0, 1.0);
    float t = clamp(dot(q, ba) / dot(ba, ba), 0.0, r);
    return extrude(length(q - ba * t) * sign(q.y * ba.x - q.x * ba.y), p.z, h);
}

// 45: heart prism (IQ's exact 2D heart scaled by s, centred), half-length h along z. Exact.
float sdHeartPrism(vec3 p, float s, float h) {
    vec2 q = vec2(abs(p.x), p.y + 0.5 * s) / s;
    float d = (q.y + q.x > 1.0) ? sqrt(dot2(q - vec2(0.25, 0.75))) - 0.35355339
            : sqrt(min(dot2(q - vec2(0.0, 1.0)), dot2(q - 0.5 * max(q.x + q.y, 0.0)))) * sign(q.x - q.y);
    return extrude(d * s, p.z, h);
}

// 46: 3D cross: three orthogonal square bars of half-length l and half-width w. A bound
// (a union: exact outside, a bound inside).
float sdCross(vec3 p, float l, float w) {
    float dx = sdBox3(p, l, w, w);
    float dy = sdBox3(p, w, l, w);
    float dz = sdBox3(p, w, w, l);
    return min(dx, min(dy, dz));
}

// 47: Menger sponge of half-size s, iterations it (floored, clamped to 1..6). A bound.
float sdMenger(vec3 p, float s, float it) {
    int n = int(clamp(floor(it), 1.0, 6.0));
    vec3 u = p / s;
    float d = sdBox3(u, 1.0, 1.0, 1.0);
    float m = 1.0;
    for (int i = 0; i < 6; i++) {
        if (i >= n) break;
        vec3 a = mod(u * m, 2.0) - 1.0;
        m *= 3.0;
        vec3 r = abs(1.0 - 3.0 * abs(a));
        float da = max(r.x, r.y);
        float db = max(r.y, r.z);
        float dc = max(r.z, r.x);
        d = max(d, (min(da, min(db, dc)) - 1.0) / m);
    }
    return d * s;
}
