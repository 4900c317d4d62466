#version 460
// Hardware tessellation baseline: the base mesh's vertices pass through to the control stage.
layout(location = 0) in vec4 in_position_h_bottom;
layout(location = 1) in vec4 in_normal_h_top;
layout(location = 2) in vec2 in_uv;
layout(location = 3) in vec4 in_grad_u_sign;
layout(location = 4) in vec3 in_grad_v;

layout(location = 0) out vec4 c_position_h_bottom;
layout(location = 1) out vec4 c_normal_h_top;
layout(location = 2) out vec2 c_uv;
layout(location = 3) out vec4 c_grad_u_sign;
layout(location = 4) out vec3 c_grad_v;

void main() {
    c_position_h_bottom = in_position_h_bottom;
    c_normal_h_top = in_normal_h_top;
    c_uv = in_uv;
    c_grad_u_sign = in_grad_u_sign;
    c_grad_v = in_grad_v;
}
