#version 460
// Deferred shading of the tetrahedral renderer: Phong once per covered pixel from the
// G-buffer the ray cast wrote, instead of once per rasterised tetrahedron fragment (most of
// which miss or are hidden: on a CPU rasteriser that overdraw is paid in full).
#include "frame.glsl"
#include "shading.glsl"

layout(set = 1, binding = 1) uniform sampler2D color_map;
layout(set = 2, binding = 0) uniform sampler2D g_normal_depth;
layout(set = 2, binding = 1) uniform sampler2D g_uv_lod;

layout(location = 0) out vec4 out_color;

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec4 a = texelFetch(g_normal_depth, p, 0);
    if (a.w <= 0.0) {
        discard;  // no hit: keep the clear colour
    }
    vec4 b = texelFetch(g_uv_lod, p, 0);
    vec3 albedo = frame.albedo.rgb;
    if (frame.displacement.w > 0.5) {
        albedo = textureLod(color_map, b.xy * frame.texture_uv.xy + frame.texture_uv.zw, b.z).rgb;
    }
    vec3 world = frame.eye.xyz + a.w * ray_direction_world(gl_FragCoord.xy);
    out_color = vec4(phong(a.xyz, world, albedo), 1.0);
}
