#version 460
// Faces of tetrahedra that cross the near plane, drawn as plain triangles (the rasteriser
// clips them); the fragment shader finds the ray's own entry and exit.
#include "frame.glsl"

layout(location = 0) in vec3 in_position;
layout(location = 1) in uint in_tet;

layout(location = 0) flat out uint v_tet;

void main() {
    gl_Position = frame.view_proj * vec4(in_position, 1.0);
    v_tet = in_tet;
}
