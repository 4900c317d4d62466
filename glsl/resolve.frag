#version 460
// Deferred shading of the tetrahedral renderer: Phong once per covered pixel from the
// G-buffer the ray cast wrote, instead of once per rasterised tetrahedron fragment (most of
// which miss or are hidden: on a CPU rasteriser that overdraw is paid in full).
#include "frame.glsl"
#include "shading.glsl"

#include "spec_constants.glsl"  // SPEC_* IDs, generated from src/layout/spec_table.rs
// Whether the scene has a colour texture: a specialisation constant, not a uniform branch.
// Besides removing the sampling where no texture exists, it avoids a lavapipe (Mesa 22.3)
// leak: a fragment shader that samples a texture inside a branch on a uniform value loses
// ~1 MB of host memory per frame (measured: RSS over 1000 frames grows with the branch,
// stays flat without it; README, "lavapipe notes").
layout(constant_id = SPEC_COLOR_TEXTURE) const bool COLOR_TEXTURE = false;

layout(set = 1, binding = 1) uniform sampler2D color_map;
layout(set = 2, binding = 0) uniform usampler2D g_buffer;

layout(location = 0) out vec4 out_color;
layout(early_fragment_tests) in;

// Only covered pixels run: the pass tests the ray cast's depth (read-only, a full-screen
// triangle at depth 0 passes where a hit was written), so no discard is needed and early
// depth rejection skips the background.
void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    uvec2 g = texelFetch(g_buffer, p, 0).xy;
    // The texture coordinate's screen derivatives; where the neighbour is another surface or
    // background (its G-buffer texel cleared to 0) they overestimate, which only blurs the
    // colour texture at silhouettes.
    vec2 uv = unpackUnorm2x16(g.y) * frame.texture_uv.xy + frame.texture_uv.zw;
    vec2 duv_dx = dFdx(uv);
    vec2 duv_dy = dFdy(uv);
    // Across the u = 0/1 seam the packed uv jumps by one whole period: not a derivative.
    duv_dx -= round(duv_dx);
    duv_dy -= round(duv_dy);
    vec3 albedo = frame.albedo.rgb;
    if (COLOR_TEXTURE) {
        albedo = textureGrad(color_map, uv, duv_dx, duv_dy).rgb;
    }
    // The surface lies on the pixel's ray, so the direction to the eye is minus the ray's.
    vec3 v = -normalize(ray_direction_world(gl_FragCoord.xy));
    out_color = vec4(phong(oct_decode(unpackSnorm2x16(g.x)), v, albedo), 1.0);
}
