// The sky behind every miss, shared by raymarch.glsl and deferred.glsl (its sky and resolve
// passes), which declare the outputs f_colour and f_data before including this file: a
// gradient from u_sky_bottom at the image's bottom (y = 0) to u_sky_top at its top (y = 1).
uniform vec3 u_sky_bottom;
uniform vec3 u_sky_top;

void writeSky(float y) {
    f_colour = vec4(mix(u_sky_bottom, u_sky_top, y), 1.0);
    f_data = vec4(0.0, -1.0, 0.0, 0.0);     // (distance, shape id -1 for sky, no hit, depth)
}
