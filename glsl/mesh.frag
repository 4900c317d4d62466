#version 460
#include "shading.glsl"

layout(location = 0) in vec3 v_world;
layout(location = 1) in vec3 v_normal;

layout(location = 0) out vec4 out_color;

void main() {
    vec3 n = normalize(v_normal);
    out_color = vec4(phong(n, normalize(frame.eye.xyz - v_world), frame.albedo.rgb), 1.0);
}
