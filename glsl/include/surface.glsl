// What every displacement renderer writes for a hit: its bump-mapped normal and uv in the
// G-buffer (shaded once per pixel by glsl/resolve.frag). Needs `height_map` (set 1,
// binding 0) declared before it.
#ifndef SURFACE_GLSL
#define SURFACE_GLSL
#include "frame.glsl"

#include "spec_constants.glsl"  // SPEC_* IDs, generated from src/layout/spec_table.rs
// Bump-mapped normal at texture point `uv`: N − s (D_u ∇u + D_v ∇v) with
// N = sign · normalize(∇u × ∇v) (see src/shell/frame.rs), for the current scale s.
// Off where the map is constant (its gradients are 0): the base normal, without the fetch.
layout(constant_id = SPEC_BUMP) const bool BUMP = true;

vec3 surface_normal(vec2 uv, vec3 grad_u, vec3 grad_v, float sgn) {
    vec3 n0 = normalize(cross(grad_u, grad_v)) * sgn;
    if (!BUMP) {
        return n0;
    }
    vec4 g = textureLod(height_map, uv, 0.0);
    return normalize(n0 - frame.displacement.x * (g.x * grad_u + g.y * grad_v));
}

// The hit's G-buffer texel (shaded once per pixel by glsl/resolve.frag), 8 bytes: the
// octahedral world normal as two 16-bit snorms (~1e-4 rad) and the height-map uv as two
// 16-bit unorms (1/65536 of the texture: finer than any texel the colour map has). The hit's
// depth is in the depth buffer, which also tells the resolve which pixels are covered.
layout(location = 0) out uvec2 g_buffer;

void write_gbuffer(vec2 uv, vec3 grad_u, vec3 grad_v, float sgn) {
    g_buffer = uvec2(packSnorm2x16(oct_encode(surface_normal(uv, grad_u, grad_v, sgn))),
                     packUnorm2x16(fract(uv)));
}

#endif
