// The per-pixel ray cast of the paper's §4: N samples from the front to the back point,
// first sign change of h − D, secant refinement, bump normal from the stored gradients.
#ifndef RAYCAST_GLSL
#define RAYCAST_GLSL
#include "frame.glsl"
#include "shading.glsl"

// World position on this fragment's view ray at view depth z. The ray is rebuilt from
// gl_FragCoord: a view-space point at depth z is z · (ndc.x / P00, ndc.y / P11, −1), and the
// view matrix is rigid, so its inverse rotation is the transpose.
vec3 ray_direction_world() {
    vec2 ndc = gl_FragCoord.xy / frame.depth_params.zw * 2.0 - 1.0;
    vec3 d_view = vec3(ndc.x / frame.proj[0][0], ndc.y / frame.proj[1][1], -1.0);
    return transpose(mat3(frame.view)) * d_view;
}

layout(constant_id = 0) const int SAMPLES = 4;

// (dD/du, dD/dv, 0, D): the paper's combined texture. Sampled bilinear, base level.
layout(set = 1, binding = 0) uniform sampler2D height_map;
layout(set = 1, binding = 1) uniform sampler2D color_map;

float height_at(vec2 uv) {
    return textureLod(height_map, uv, 0.0).a;
}

// Parameter t in [0, 1] of the hit on the segment tf → tb (texture space), or −1 on a miss.
// Samples sit at t = i / (N − 1) (N = 4: 0, 1/3, 2/3, 1 as in the paper); N < 2 counts as 2.
float march(vec3 tf, vec3 tb) {
    int n = SAMPLES < 2 ? 2 : SAMPLES;
    float d_prev = tf.z - height_at(tf.xy);
    if (d_prev <= 0.0) {
        // Entry already on or below the surface: a hit at the entry within the tolerance
        // (shared faces leave no pinholes), else hidden by a nearer tetrahedron or solid.
        return d_prev >= -frame.displacement.z ? 0.0 : -1.0;
    }
    float t_prev = 0.0;
    for (int i = 1; i < n; ++i) {
        float t = float(i) / float(n - 1);
        vec3 p = mix(tf, tb, t);
        float d = p.z - height_at(p.xy);
        if (d <= 0.0) {
            // Secant step: zero of the line through the two differences.
            return t_prev + (t - t_prev) * d_prev / (d_prev - d);
        }
        t_prev = t;
        d_prev = d;
    }
    return -1.0;
}

// Shaded colour of the hit at texture point `tex`, view depth `z`. The normal is
// N − s (D_u ∇u + D_v ∇v), N = sign · normalize(∇u × ∇v) (see src/shell/frame.rs).
vec3 shade_hit(vec3 tex, float z, vec3 grad_u, vec3 grad_v, float sgn, vec2 duv_dx, vec2 duv_dy) {
    vec4 g = textureLod(height_map, tex.xy, 0.0);
    vec3 n0 = normalize(cross(grad_u, grad_v)) * sgn;
    vec3 n = normalize(n0 - frame.displacement.x * (g.x * grad_u + g.y * grad_v));
    vec3 albedo = frame.albedo.rgb;
    if (frame.displacement.w > 0.5) {
        vec2 uv = tex.xy * frame.texture_uv.xy + frame.texture_uv.zw;
        // Explicit gradients (of the front face's uv, taken in uniform control flow):
        // implicit derivatives are undefined after the data-dependent march and discard.
        albedo = textureGrad(color_map, uv, duv_dx * frame.texture_uv.xy, duv_dy * frame.texture_uv.xy).rgb;
    }
    vec3 world = frame.eye.xyz + z * ray_direction_world();
    return phong(n, world, albedo);
}

#endif
