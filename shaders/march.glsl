// Ray and tap geometry shared by raymarch.glsl and deferred.glsl, so that both paths take the
// same samples to the last bit: a ray's span on a sphere, the normal's four tetrahedral taps
// and the five ambient-occlusion taps along the normal, and what those taps give.

const int BISECT_STEPS = 12;   // halvings of the step that landed inside a surface

// (entry, exit) of the ray on a sphere (centre, radius); exit < entry when it misses
vec2 sphereSpan(vec3 ro, vec3 rd, vec4 s) {
    vec3 oc = ro - s.xyz;
    float b = dot(oc, rd);
    float disc = b * b - (dot(oc, oc) - s.w * s.w);
    if (disc < 0.0) return vec2(1.0, -1.0);
    float r = sqrt(disc);
    return vec2(-b - r, -b + r);
}

// tap k (0-3) of the tetrahedral central differences: the normal is the sum of tap * mapD(p +
// tap * h), with no axis bias
vec3 normalTap(int k) {
    return vec3(((k + 1) & 2) == 0 ? 1.0 : -1.0, (k & 2) == 0 ? -1.0 : 1.0,
                (k == 1 || k == 3) ? 1.0 : -1.0);
}

const int AO_TAPS = 5;

// how far along the normal occlusion tap k (0 to AO_TAPS - 1) lies
float occlusionTapHeight(int k) {
    return 0.02 + 0.15 * float(k);
}

// folds the scene's distance d at occlusion tap k into occ (sca: tap k's weight, from 1.0)
void occlusionStep(float d, int k, inout float occ, inout float sca) {
    occ += (occlusionTapHeight(k) - d) * sca;
    sca *= 0.85;
}

// the light that the folded taps leave: occlusion (occ from 0.0) and soft shadow (sha)
float occlusionLight(float occ) {
    return clamp(1.0 - 1.5 * occ, 0.0, 1.0);
}

float shadowLight(float sha) {
    return smoothstep(0.0, 1.0, clamp(sha, 0.0, 1.0));
}
