// CSG operations. Each folds a new shape's distance d into the accumulated distance acc of
// everything before it and returns vec2(distance, t), where t is the new shape's weight in the
// colour mix (col = mix(col, shapeColour, t)): distance and colour blend with one weight.
// k is the smoothing width in world units (blend factor x BLEND_SCALE); k = 0 is hard CSG.
// Smooth variants are Inigo Quilez's polynomial smooth min/max: a bound, not an exact distance.
// The torch twins live in sdfcore/sdf_torch.py under the same names.

vec2 opUnion(float acc, float d, float k) {
    if (k <= 0.0) return d < acc ? vec2(d, 1.0) : vec2(acc, 0.0);
    float h = clamp(0.5 + 0.5 * (acc - d) / k, 0.0, 1.0);
    return vec2(mix(acc, d, h) - k * h * (1.0 - h), h);
}

vec2 opIntersect(float acc, float d, float k) {
    if (k <= 0.0) return d > acc ? vec2(d, 1.0) : vec2(acc, 0.0);
    float h = clamp(0.5 + 0.5 * (d - acc) / k, 0.0, 1.0);
    return vec2(mix(acc, d, h) + k * h * (1.0 - h), h);
}

// The usual meaning: the new shape is removed from everything before it. The cut face takes
// the cutter's colour, so a carved cavity shows what carved it.
vec2 opSubtract(float acc, float d, float k) {
    if (k <= 0.0) return -d > acc ? vec2(-d, 1.0) : vec2(acc, 0.0);
    float h = clamp(0.5 + 0.5 * (-d - acc) / k, 0.0, 1.0);
    return vec2(mix(acc, -d, h) + k * h * (1.0 - h), h);
}

// The original SDFNet's subtract: the new shape minus everything before it. Only CSV import
// with the legacy option produces it.
vec2 opSubtractReversed(float acc, float d, float k) {
    if (k <= 0.0) return d > -acc ? vec2(d, 1.0) : vec2(-acc, 0.0);
    float h = clamp(0.5 + 0.5 * (d + acc) / k, 0.0, 1.0);
    return vec2(mix(-acc, d, h) + k * h * (1.0 - h), h);
}
