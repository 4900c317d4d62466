#version 460
// Each generated vertex is the base point at its barycentric coordinates displaced along
// the interpolated, normalised normal by s·D(uv): the smooth-shell surface, sampled at the
// tessellation's vertices and linear between them.
#include "baseline.glsl"

layout(triangles, equal_spacing, ccw) in;

layout(location = 0) in vec4 e_position_h_bottom[];
layout(location = 1) in vec4 e_normal_h_top[];
layout(location = 2) in vec2 e_uv[];
layout(location = 3) in vec4 e_grad_u_sign[];
layout(location = 4) in vec3 e_grad_v[];

layout(location = 0) out vec2 v_uv;
layout(location = 1) out vec3 v_grad_u;
layout(location = 2) out vec3 v_grad_v;
layout(location = 3) flat out float v_sign;

// No contraction into FMAs: the vertices on a shared edge are computed from the same two
// endpoints by both patches, and must come out bit-identical.
precise gl_Position;

void main() {
    precise vec3 b = gl_TessCoord;
    precise vec3 p = b.x * e_position_h_bottom[0].xyz + b.y * e_position_h_bottom[1].xyz
                   + b.z * e_position_h_bottom[2].xyz;
    precise vec3 n = b.x * e_normal_h_top[0].xyz + b.y * e_normal_h_top[1].xyz
                   + b.z * e_normal_h_top[2].xyz;
    precise vec2 uv = b.x * e_uv[0] + b.y * e_uv[1] + b.z * e_uv[2];
    precise vec3 x = p + normalize(n) * (frame.displacement.x * height_at(uv));
    gl_Position = frame.view_proj * vec4(x, 1.0);
    v_uv = uv;
    v_grad_u = b.x * e_grad_u_sign[0].xyz + b.y * e_grad_u_sign[1].xyz + b.z * e_grad_u_sign[2].xyz;
    v_grad_v = b.x * e_grad_v[0] + b.y * e_grad_v[1] + b.z * e_grad_v[2];
    v_sign = e_grad_u_sign[0].w;
}
