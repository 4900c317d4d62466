#version 460
// Affine mapping: see include/tetra_vert.glsl.
#include "tetra_vert.glsl"
