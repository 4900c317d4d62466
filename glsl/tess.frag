#version 460
// The tessellated surface's G-buffer texel; its depth is the rasterised one.
#include "baseline.glsl"
#include "surface.glsl"

layout(location = 0) in vec2 v_uv;
layout(location = 1) in vec3 v_grad_u;
layout(location = 2) in vec3 v_grad_v;
layout(location = 3) flat in float v_sign;

void main() {
    write_surface(v_uv, v_grad_u, v_grad_v, v_sign);
}
