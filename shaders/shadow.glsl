// Inigo Quilez's improved soft shadow, shared by raymarch.glsl and deferred.glsl (which declare
// u_bound before including this file). A shadow ray from p toward the light (tl) marches at most
// to where it leaves the scene's bounding sphere, never beyond 40 units nor SHADOW_STEPS steps.
const int SHADOW_STEPS = 64;

float shadowFar(vec3 p, vec3 tl) {
    if (u_bound.w <= 0.0) return 40.0;
    vec3 oc = p - u_bound.xyz;
    float b = dot(oc, tl);
    return min(40.0, -b + sqrt(max(b * b - dot(oc, oc) + u_bound.w * u_bound.w, 0.0)));
}

// One step at ray distance st with the scene's distance d there (sph: the previous step's d):
// darkens sha by how closely the ray passed a surface, and moves st on.
void softShadowStep(float d, inout float sha, inout float sph, inout float st) {
    float y = d * d / (2.0 * sph);
    float e = sqrt(max(d * d - y * y, 0.0));
    sha = min(sha, 16.0 * e / max(1e-4, st - y));
    sph = d;
    st += clamp(d, 0.01, 0.5);
}
