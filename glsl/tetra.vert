#version 460
// Projected-tetrahedron triangles: clip position of the front point; front and back
// attributes as (a/w, 1/w) without perspective so the fragment divides them itself, each for
// its own plane (the paper's homogeneous texture coordinates).
#include "frame.glsl"

layout(location = 0) in vec4 in_clip;
layout(location = 1) in vec4 in_front_tex_back_w;
layout(location = 2) in vec4 in_back_tex_sign;
layout(location = 3) in vec3 in_grad_u;
layout(location = 4) in vec3 in_grad_v;

layout(location = 0) noperspective out vec4 v_front;
layout(location = 1) noperspective out vec4 v_back;
layout(location = 2) out vec3 v_grad_u;
layout(location = 3) out vec3 v_grad_v;
layout(location = 4) out float v_sign;

void main() {
    gl_Position = in_clip;
    v_front = vec4(in_front_tex_back_w.xyz, 1.0) / in_clip.w;
    v_back = vec4(in_back_tex_sign.xyz, 1.0) / in_front_tex_back_w.w;
    v_grad_u = in_grad_u;
    v_grad_v = in_grad_v;
    v_sign = in_back_tex_sign.w;
}
