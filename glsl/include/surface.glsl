// What every displacement renderer writes for a hit (write_surface): its bump-mapped normal
// and uv in the G-buffer (shaded once per pixel by glsl/resolve.frag), or, built with
// FORWARD_SHADING, its shaded colour. Needs `height_map` (set 1, binding 0) declared before
// it.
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

#ifdef FORWARD_SHADING
// Built a second time with FORWARD_SHADING (build.rs): the hit is shaded here, into the
// target, instead of into the G-buffer for glsl/resolve.frag. The depth test still keeps the
// nearest hit's colour, so the image is the resolve's wherever a pixel has one hit; each
// further hit a pixel has is shaded once more (the heat map's hits plane counts them). No
// colour texture: its screen derivatives would be taken across lanes that the march ended
// (render::core::options::Shading says so).
#include "shading.glsl"
layout(location = 0) out vec4 out_color;

void write_surface(vec2 uv, vec3 grad_u, vec3 grad_v, float sgn) {
    // The surface lies on the pixel's ray, so the direction to the eye is minus the ray's.
    vec3 v = -normalize(ray_direction_world(gl_FragCoord.xy));
    out_color = vec4(phong(surface_normal(uv, grad_u, grad_v, sgn), v, frame.albedo.rgb), 1.0);
}
#else
// The hit's G-buffer texel (shaded once per pixel by glsl/resolve.frag), 8 bytes: the
// octahedral world normal as two 16-bit snorms (~1e-4 rad) and the height-map uv as two
// 16-bit unorms (1/65536 of the texture: finer than any texel the colour map has). The hit's
// depth is in the depth buffer, which also tells the resolve which pixels are covered.
layout(location = 0) out uvec2 g_buffer;

void write_surface(vec2 uv, vec3 grad_u, vec3 grad_v, float sgn) {
    g_buffer = uvec2(packSnorm2x16(oct_encode(surface_normal(uv, grad_u, grad_v, sgn))),
                     packUnorm2x16(fract(uv)));
}
#endif

#endif
