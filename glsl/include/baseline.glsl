// What the baseline renderers (render::method: tess, pom, prism) share: the textures of set 1
// and their push constants (`BaselinePush` in src/layout/baseline.rs).
#ifndef BASELINE_GLSL
#define BASELINE_GLSL
#include "frame.glsl"
// END_FRAGMENT(): how a fragment that writes nothing ends (terminate, or --no-terminate).
#include "end_fragment.glsl"

layout(set = 1, binding = 0) uniform sampler2D height_map;
layout(set = 1, binding = 2) uniform sampler2D height_only;

layout(push_constant, std430) uniform BaselinePush {
    // tess: target projected length of a generated edge (pixels), and the device's cap.
    float px_per_edge;
    float max_level;
    // pom: linear steps at normal and at grazing incidence, and the refinement (0: one
    // secant step; k > 0: k bisections).
    int pom_min;
    int pom_max;
    int pom_refine;
} push;

float height_at(vec2 uv) {
    return textureLod(height_only, uv, 0.0).r;
}

#endif
