// Phong shading shared by the renderers.
#ifndef SHADING_GLSL
#define SHADING_GLSL
#include "frame.glsl"

// n: surface normal, v: unit direction from the surface towards the eye. frame.light_dir
// is normalised on the CPU once per frame.
vec3 phong(vec3 n, vec3 v, vec3 albedo) {
    // Two-sided: a surface seen from behind is lit as its front.
    if (dot(n, v) < 0.0) n = -n;
    vec3 l = frame.light_dir.xyz;
    float ndl = max(dot(n, l), 0.0);
    vec3 r = reflect(-l, n);
    float spec = ndl > 0.0 ? pow(max(dot(r, v), 0.0), frame.material.z) : 0.0;
    return frame.light_color.rgb * (albedo * (frame.light_color.a + frame.material.x * ndl))
         + frame.light_color.rgb * (frame.material.y * spec);
}

#endif
