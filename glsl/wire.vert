#version 460
// Tetrahedron edges overlaid on the render (as the paper's figures show them).
#include "frame.glsl"
layout(location = 0) in vec3 in_position;
void main() {
    gl_Position = frame.view_proj * vec4(in_position, 1.0);
}
