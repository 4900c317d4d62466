#version 460
// Affine mapping: see include/tetra_frag.glsl.
#include "tetra_frag.glsl"
