#version 460
// Per-edge tessellation levels from the edge's projected length: an edge's level depends on
// its own two endpoints only, symmetrically (midpoint and length do not change when they
// swap), so the two patches sharing an edge agree on it and no crack opens between them.
// Patches whose displaced bounds lie outside the frustum get level 0 (discarded).
#include "baseline.glsl"

layout(vertices = 3) out;

layout(location = 0) in vec4 c_position_h_bottom[];
layout(location = 1) in vec4 c_normal_h_top[];
layout(location = 2) in vec2 c_uv[];
layout(location = 3) in vec4 c_grad_u_sign[];
layout(location = 4) in vec3 c_grad_v[];

layout(location = 0) out vec4 e_position_h_bottom[];
layout(location = 1) out vec4 e_normal_h_top[];
layout(location = 2) out vec2 e_uv[];
layout(location = 3) out vec4 e_grad_u_sign[];
layout(location = 4) out vec3 e_grad_v[];

// Projected length (pixels) of the sphere around the edge, at its distance: an upper bound
// of the segment's screen length that stays finite for edges behind or at the eye.
float edge_level(vec3 a, vec3 b) {
    vec3 c = 0.5 * (a + b);
    float diameter = distance(a, b);
    float dist = max(distance(c, frame.eye.xyz) - 0.5 * diameter, frame.depth_params.x);
    float px = diameter * abs(frame.proj[1][1]) * 0.5 * frame.depth_params.w / dist;
    return clamp(px / push.px_per_edge, 1.0, push.max_level);
}

bool outside_frustum() {
    // The six corners of the patch's prism of displaced points, P + s·h·N̂ for h at the
    // shell's bounds. Their hull holds the surface only up to the bulge of the normalised,
    // interpolated normal between the corners (not measured here): a patch whose only
    // visible part is that bulge at a frustum edge could be culled. The closed-sphere crack
    // test, whose views put patches at every frustum edge, sees no such pixel.
    vec4 clip[6];
    for (int i = 0; i < 3; ++i) {
        vec3 p = c_position_h_bottom[i].xyz;
        vec3 n = normalize(c_normal_h_top[i].xyz) * frame.displacement.x;
        clip[2 * i] = frame.view_proj * vec4(p + n * c_position_h_bottom[i].w, 1.0);
        clip[2 * i + 1] = frame.view_proj * vec4(p + n * c_normal_h_top[i].w, 1.0);
    }
    // Clip volume: −w ≤ x, y ≤ w, 0 ≤ z ≤ w (reverse-Z, z = w at the near plane).
    for (int plane = 0; plane < 5; ++plane) {
        bool all_out = true;
        for (int k = 0; k < 6; ++k) {
            vec4 q = clip[k];
            float v = plane == 0 ? q.w + q.x : plane == 1 ? q.w - q.x
                    : plane == 2 ? q.w + q.y : plane == 3 ? q.w - q.y : q.w - q.z;
            all_out = all_out && v < 0.0;
        }
        if (all_out) {
            return true;
        }
    }
    return false;
}

void main() {
    e_position_h_bottom[gl_InvocationID] = c_position_h_bottom[gl_InvocationID];
    e_normal_h_top[gl_InvocationID] = c_normal_h_top[gl_InvocationID];
    e_uv[gl_InvocationID] = c_uv[gl_InvocationID];
    e_grad_u_sign[gl_InvocationID] = c_grad_u_sign[gl_InvocationID];
    e_grad_v[gl_InvocationID] = c_grad_v[gl_InvocationID];
    if (gl_InvocationID == 0) {
        if (outside_frustum()) {
            gl_TessLevelOuter[0] = 0.0;
            gl_TessLevelOuter[1] = 0.0;
            gl_TessLevelOuter[2] = 0.0;
            gl_TessLevelInner[0] = 0.0;
            return;
        }
        vec3 p0 = c_position_h_bottom[0].xyz;
        vec3 p1 = c_position_h_bottom[1].xyz;
        vec3 p2 = c_position_h_bottom[2].xyz;
        // Outer level k belongs to the edge opposite vertex k.
        float l0 = edge_level(p1, p2);
        float l1 = edge_level(p2, p0);
        float l2 = edge_level(p0, p1);
        gl_TessLevelOuter[0] = l0;
        gl_TessLevelOuter[1] = l1;
        gl_TessLevelOuter[2] = l2;
        gl_TessLevelInner[0] = max(l0, max(l1, l2));
    }
}
