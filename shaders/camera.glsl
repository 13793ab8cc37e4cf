// The pinhole camera, shared by raymarch.glsl and deferred.glsl (render.py sets these uniforms
// for both in one place): the view ray through a point of the image in [-1, 1]^2.
uniform vec3 u_cam_pos;
uniform vec3 u_cam_fwd;
uniform vec3 u_cam_right;
uniform vec3 u_cam_up;
uniform float u_tan_half_fov;
uniform vec2 u_resolution;

vec3 viewRay(vec2 ndc) {
    float aspect = u_resolution.x / u_resolution.y;
    return normalize(u_cam_fwd + ndc.x * u_tan_half_fov * aspect * u_cam_right
                     + ndc.y * u_tan_half_fov * u_cam_up);
}
