// The per-pixel ray cast of the paper's §4: N samples from the front to the back point,
// first sign change of h − D, secant refinement, bump normal from the stored gradients.
#ifndef RAYCAST_GLSL
#define RAYCAST_GLSL
#include "frame.glsl"

layout(constant_id = 0) const int SAMPLES = 4;

// (dD/du, dD/dv, 0, D): the paper's combined texture. Sampled bilinear, base level.
layout(set = 1, binding = 0) uniform sampler2D height_map;
layout(set = 1, binding = 1) uniform sampler2D color_map;

float height_at(vec2 uv) {
    return textureLod(height_map, uv, 0.0).a;
}

// Parameter t in [0, 1] of the hit on the segment tf → tb (texture space), or −1 on a miss.
// Samples sit at t = i / (N − 1) (N = 4: 0, 1/3, 2/3, 1 as in the paper); N < 2 counts as 2.
// With σ = sign(s), f = σ·(h − D) is positive outside the solid (the +N side of the displaced
// surface, for either sign of the scale). The surface is two-sided: the hit is the first sign
// change of f in either direction — seen from outside the first point on or below it, from
// below or inside the first point on or above it — or the entry itself when |f| is within
// the tolerance there (shared faces leave no pinholes). A fragment behind a nearer hit loses
// the depth test.
float march(vec3 tf, vec3 tb) {
    int n = SAMPLES < 2 ? 2 : SAMPLES;
    float sigma = frame.displacement.x < 0.0 ? -1.0 : 1.0;
    float d_prev = sigma * (tf.z - height_at(tf.xy));
    if (d_prev <= 0.0 && d_prev >= -frame.displacement.z) {
        return 0.0;
    }
    // The side the entry lies on; from here on d > 0 means "still on that side".
    float side = d_prev > 0.0 ? sigma : -sigma;
    d_prev = abs(d_prev);
    float t_prev = 0.0;
    for (int i = 1; i < n; ++i) {
        float t = float(i) / float(n - 1);
        vec3 p = mix(tf, tb, t);
        float d = side * (p.z - height_at(p.xy));
        if (d <= 0.0) {
            // Secant step: zero of the line through the two differences.
            return t_prev + (t - t_prev) * d_prev / (d_prev - d);
        }
        t_prev = t;
        d_prev = d;
    }
    return -1.0;
}

// Bump-mapped normal at texture point `tex`: N − s (D_u ∇u + D_v ∇v) with
// N = sign · normalize(∇u × ∇v) (see src/shell/frame.rs), for the current scale s.
vec3 surface_normal(vec3 tex, vec3 grad_u, vec3 grad_v, float sgn) {
    vec4 g = textureLod(height_map, tex.xy, 0.0);
    vec3 n0 = normalize(cross(grad_u, grad_v)) * sgn;
    return normalize(n0 - frame.displacement.x * (g.x * grad_u + g.y * grad_v));
}

// The hit's G-buffer texel (shaded once per pixel by glsl/resolve.frag): octahedral world
// normal, view depth, and the height-map uv packed as two 16-bit unorms (1/65536 of the
// texture: finer than any texel the colour map has).
layout(location = 0) out vec4 g_buffer;

// The hit is never nearer than the front face. With reverse-Z (near = 1) "farther" is
// "less", so this is DESIGN's depth_greater in this project's depth convention.
layout(depth_less) out float gl_FragDepth;

void write_hit(vec3 tex, float z, vec3 grad_u, vec3 grad_v, float sgn) {
    gl_FragDepth = depth_from_view_z(z);
    vec2 uv = fract(tex.xy);
    g_buffer = vec4(oct_encode(surface_normal(tex, grad_u, grad_v, sgn)), z, uintBitsToFloat(packUnorm2x16(uv)));
}

#endif
