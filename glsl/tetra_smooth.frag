#version 460
// Smooth mapping: see include/tetra_frag.glsl.
#define SMOOTH_VARYINGS
#include "tetra_frag.glsl"
