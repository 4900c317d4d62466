#version 460
// Parallax occlusion mapping (Tatarchuk 2006) draws the top of the shell, P + s·h_top·N̂:
// the march starts where the view ray enters the shell from above.
#include "frame.glsl"

layout(location = 0) in vec4 in_position_h_bottom;
layout(location = 1) in vec4 in_normal_h_top;
layout(location = 2) in vec2 in_uv;
layout(location = 3) in vec4 in_grad_u_sign;
layout(location = 4) in vec3 in_grad_v;

layout(location = 0) out vec3 v_tex_top;     // (u, v, h_top)
layout(location = 1) out float v_h_bottom;
layout(location = 2) out vec3 v_normal;      // N̂
layout(location = 3) out vec3 v_grad_u;
layout(location = 4) out vec3 v_grad_v;
layout(location = 5) out float v_sign;

void main() {
    vec3 n = normalize(in_normal_h_top.xyz);
    vec3 top = in_position_h_bottom.xyz + frame.displacement.x * in_normal_h_top.w * n;
    gl_Position = frame.view_proj * vec4(top, 1.0);
    v_tex_top = vec3(in_uv, in_normal_h_top.w);
    v_h_bottom = in_position_h_bottom.w;
    v_normal = n;
    v_grad_u = in_grad_u_sign.xyz;
    v_grad_v = in_grad_v;
    v_sign = in_grad_u_sign.w;
}
