#version 460
// The paper's §3 single-pass prism renderer: each prism drawn as its eight boundary
// triangles. At every corner the viewing direction is moved into texture space and into the
// prism-aligned local coordinates with the corner's own bases (B_World → B_Texture and
// B_Local); both directions are then interpolated linearly over the face, as the paper does.
#include "frame.glsl"

layout(location = 0) in vec4 in_position_level;
layout(location = 1) in vec4 in_f1_a;
layout(location = 2) in vec4 in_f2_b;
layout(location = 3) in vec3 in_extrusion;
layout(location = 4) in vec3 in_tex;
layout(location = 5) in vec3 in_e1;
layout(location = 6) in vec3 in_e2;
layout(location = 7) in vec3 in_e3;
layout(location = 8) in vec4 in_g;
layout(location = 9) in vec4 in_grad_u_sign;
layout(location = 10) in vec3 in_grad_v;

layout(location = 0) out vec3 v_tex;      // entry point (u, v, h)
layout(location = 1) out vec3 v_local;    // entry point O = (a, b, level)
layout(location = 2) out vec3 v_view_t;   // View_T
layout(location = 3) out vec3 v_view_l;   // View_L
layout(location = 4) out vec3 v_view_w;   // the world viewing direction the two came from
layout(location = 5) out vec3 v_grad_u;
layout(location = 6) out vec3 v_grad_v;
layout(location = 7) flat out float v_sign;

void main() {
    vec3 p = in_position_level.xyz;
    gl_Position = frame.view_proj * vec4(p, 1.0);
    vec3 view = normalize(p - frame.eye.xyz);
    // c: the viewing direction in B_World = (f1, f2, E).
    mat3 b_world = mat3(in_f1_a.xyz, in_f2_b.xyz, in_extrusion);
    vec3 c = inverse(b_world) * view;
    v_view_t = mat3(in_e1, in_e2, in_e3) * c;
    v_view_l = vec3(c.x * in_g.xy + c.y * in_g.zw, c.z);
    v_view_w = view;
    v_tex = in_tex;
    v_local = vec3(in_f1_a.w, in_f2_b.w, in_position_level.w);
    v_grad_u = in_grad_u_sign.xyz;
    v_grad_v = in_grad_v;
    v_sign = in_grad_u_sign.w;
}
