#version 460
// Misses terminate instead of demoting to helpers: nothing after the march needs
// derivatives, and terminated lanes skip the normal and G-buffer work helpers would do.
#extension GL_EXT_terminate_invocation : require
#include "raycast.glsl"

layout(location = 0) in vec4 v_front;
layout(location = 1) in vec4 v_back;
layout(location = 2) in vec3 v_grad_u;
layout(location = 3) in vec3 v_grad_v;
layout(location = 4) in float v_sign;
layout(location = 5) flat in float v_flat;
layout(location = 6) flat in uint v_prism;

void main() {
    // gl_FragCoord.z is the front point's depth (gl_Position is the front point).
    if (behind_nearest_hit(gl_FragCoord.z)) {
        terminateInvocation;
    }
    // gl_FragCoord.w = 1 / w_front; v_back.w = w_front / w_back (see tetra.vert).
    vec3 tf = v_front.xyz;
    float zf = 1.0 / gl_FragCoord.w;
    vec3 tb = v_back.xyz / v_back.w;
    float zb = zf / v_back.w;
    // Where the map is flat over the tetrahedron the surface is the plane h = v_flat (the
    // shell sets it only where the smooth map is the affine one, i.e. over flat prisms).
    vec3 tex;
    float t;
    if (v_flat >= 0.0) {
        t = march_plane(tf, tb, v_flat);
        tex = mix(tf, tb, t);
    } else if (MAPPING_SMOOTH) {
        t = march_smooth(tf, tb, zf, zb, v_prism, tex);
    } else {
        t = march(tf, tb);
        tex = mix(tf, tb, t);
    }
    if (t < 0.0) {
        terminateInvocation;
    }
    float z = mix(zf, zb, t);
    write_hit(tex, z, v_grad_u, v_grad_v, v_sign);
}
