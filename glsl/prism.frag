#version 460
// The paper's §3: from the entry point the ray's exit is found in the prism-aligned local
// coordinates, where the prism is a ≥ 0, b ≥ 0, a + b ≤ 1, 0 ≤ level ≤ 1 and the distance to
// the far side is a difference of coordinates to 0 or 1; the segment entry → exit is then
// sampled N times in texture space (N from the frame's sampling rule, as the tetrahedral
// renderer's), with the secant step between the bracketing samples. The faces are assumed
// flat and the maps affine: where they are not, the entry and exit disagree — the error the
// authors dropped the method for.
#extension GL_EXT_terminate_invocation : require
#extension GL_EXT_demote_to_helper_invocation : require
#include "frame.glsl"

layout(location = 0) in vec3 v_tex;
layout(location = 1) in vec3 v_local;
layout(location = 2) in vec3 v_view_t;
layout(location = 3) in vec3 v_view_l;
layout(location = 4) in vec3 v_view_w;
layout(location = 5) in vec3 v_grad_u;
layout(location = 6) in vec3 v_grad_v;
layout(location = 7) flat in float v_sign;

#include "raycast.glsl"

// The smallest λ ≥ 0 at which o + λ·dir leaves the local prism (the planes the ray moves
// towards; the entry face's own plane is moved away from).
float exit_distance(vec3 o, vec3 dir) {
    float lambda = 1e30;
    if (dir.x < 0.0) lambda = min(lambda, -o.x / dir.x);
    if (dir.y < 0.0) lambda = min(lambda, -o.y / dir.y);
    float s = dir.x + dir.y;
    if (s > 0.0) lambda = min(lambda, (1.0 - o.x - o.y) / s);
    if (dir.z < 0.0) lambda = min(lambda, -o.z / dir.z);
    if (dir.z > 0.0) lambda = min(lambda, (1.0 - o.z) / dir.z);
    return max(lambda, 0.0);
}

void main() {
    float lambda = exit_distance(v_local, v_view_l);
    if (!(lambda < 1e29)) {
        END_FRAGMENT();
    }
    vec3 tf = v_tex;
    vec3 tb = v_tex + lambda * v_view_t;
    float t = march(tf, tb);
    if (t < 0.0) {
        END_FRAGMENT();
    }
    // The world hit, along the same interpolated direction the local ones were built from:
    // the entry's view depth plus the segment's depth along it.
    float z_entry = 1.0 / gl_FragCoord.w;
    vec3 forward = -vec3(frame.view[0][2], frame.view[1][2], frame.view[2][2]);
    float z = z_entry + t * lambda * dot(v_view_w, forward);
    write_hit(mix(tf, tb, t), z, v_grad_u, v_grad_v, v_sign);
}
