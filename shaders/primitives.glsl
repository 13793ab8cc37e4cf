// The primitive library: one function per primitive, named sd<Name>, point p first, then the
// dimension slots the primitive uses as floats, in the order listed in sdfcore/primitives.py.
// Every function returns a distance in the primitive's local frame: exact, a bound (never more
// than the true distance), or unsigned, as its table row says. The torch twin of each function
// lives in sdfcore/sdf_torch.py under the same name, and tests/test_parity.py proves they agree.
//
// Layout rules that sdfcore/codegen.py relies on to pick only what a scene uses:
// every function starts at column 0 with its return type (braces balanced; no braces in comments);
// helpers (dot2, ndot) are functions too and are pulled in when a primitive calls them.

float dot2(vec2 v) { return dot(v, v); }

float dot2(vec3 v) { return dot(v, v); }

float ndot(vec2 a, vec2 b) { return a.x * b.x - a.y * b.y; }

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

// 13: cube of half-size s. Exact.
float sdBox(vec3 p, float s) {
    vec3 q = abs(p) - vec3(s);
    return length(max(q, 0.0)) + min(max(q.x, max(q.y, q.z)), 0.0);
}
