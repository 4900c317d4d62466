// Phong shading shared by the renderers.
#ifndef SHADING_GLSL
#define SHADING_GLSL
#include "frame.glsl"

#include "spec_constants.glsl"  // SPEC_* IDs, generated from src/layout/spec_table.rs
// The shininess as a whole number, when it is one (a specialisation constant; 0 otherwise):
// x^k by squaring is exact and far cheaper than pow's exp2/log2 on a CPU rasteriser.
layout(constant_id = SPEC_SHININESS_INT) const int SHININESS_INT = 0;

float specular_power(float x) {
    if (SHININESS_INT <= 0) {
        return pow(x, frame.material.z);
    }
    float result = 1.0;
    float base = x;
    for (int k = SHININESS_INT; k > 0; k >>= 1) {
        if ((k & 1) != 0) {
            result *= base;
        }
        base *= base;
    }
    return result;
}

// n: surface normal, v: unit direction from the surface towards the eye. frame.light_dir
// is normalised on the CPU once per frame.
vec3 phong(vec3 n, vec3 v, vec3 albedo) {
    // Two-sided: a surface seen from behind is lit as its front.
    if (dot(n, v) < 0.0) n = -n;
    vec3 l = frame.light_dir.xyz;
    float ndl = max(dot(n, l), 0.0);
    vec3 r = reflect(-l, n);
    float spec = ndl > 0.0 ? specular_power(max(dot(r, v), 0.0)) : 0.0;
    return frame.light_color.rgb * (albedo * (frame.light_color.a + frame.material.x * ndl))
         + frame.light_color.rgb * (frame.material.y * spec);
}

#endif
