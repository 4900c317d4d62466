#version 460
// Smooth mapping: see include/tetra_vert.glsl.
#define SMOOTH_VARYINGS
#include "tetra_vert.glsl"
