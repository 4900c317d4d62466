// The projected tetrahedra's ray cast, in two builds like include/tetra_vert.glsl:
// glsl/tetra.frag (affine) and glsl/tetra_smooth.frag (SMOOTH_VARYINGS).
// Misses terminate instead of demoting to helpers: nothing after the march needs
// derivatives, and terminated lanes skip the normal and G-buffer work helpers would do.
#extension GL_EXT_terminate_invocation : require
#extension GL_EXT_demote_to_helper_invocation : require
// The prism's row and its hand-over's records, read by the vertex stage (tetra.vert;
// smooth.glsl, prism_data and handover_edge).
#ifdef SMOOTH_VARYINGS
layout(location = 7) flat in vec4 v_prism[9];
#define PRISM_INPUTS v_prism
layout(location = 16) flat in vec4 v_handover[12];
#define HANDOVER_INPUTS v_handover
#endif
#include "raycast.glsl"

layout(location = 0) in vec4 v_front;
layout(location = 1) in vec4 v_back;
layout(location = 2) in vec3 v_grad_u;
layout(location = 3) in vec3 v_grad_v;
layout(location = 4) in float v_sign;
layout(location = 5) flat in float v_flat;
layout(location = 6) flat in uint v_tetrahedron;
layout(location = 28) flat in vec2 v_range;  // prism_height_range, read per vertex
layout(location = 29) in vec3 v_grad_u_back;  // · v_back.w, as v_back
layout(location = 30) in vec3 v_grad_v_back;

void main() {
    // gl_FragCoord.w = 1 / w_front; v_back.w = w_front / w_back (see tetra.vert).
    vec3 tf = v_front.xyz;
    float zf = 1.0 / gl_FragCoord.w;
    vec3 tb = v_back.xyz / v_back.w;
    float zb = zf / v_back.w;
    uint path = v_flat >= 0.0 ? PROBE_FLAT : (MAPPING_SMOOTH ? PROBE_SMOOTH : 0u)
              | (INTERSECT_EXACT ? PROBE_EXACT : 0u);
    instrument_begin(v_tetrahedron, path, vec4(tf, zf), vec4(tb, zb));
    // gl_FragCoord.z is the front point's depth (gl_Position is the front point).
    if (behind_nearest_hit(gl_FragCoord.z)) {
        instrument_end(PROBE_EARLY_OUT, -1.0, 0.0);
        END_FRAGMENT();
    }
    // Where the map is flat over the tetrahedron the surface is the plane h = v_flat (the
    // shell sets it only where the smooth map is the affine one, i.e. over flat prisms).
    vec3 tex;
    float t = march_tet(tf, tb, v_flat, v_range, zf, zb, v_tetrahedron / 3u, tex);
    if (t < 0.0) {
        instrument_end(0u, -1.0, 0.0);
        END_FRAGMENT();
    }
    float z = mix(zf, zb, t);
    instrument_end(PROBE_HIT, t, depth_from_view_z(z));
    // The shading frame at the hit, as the exact reference and the traversal take it: the
    // frame is affine in the tetrahedron, and so is the point along the segment, so it is the
    // front and back points' mixed at t. The front point's alone differs from it along the
    // ray wherever the frame varies through the shell, enough on the torus to flip the
    // two-sided lighting of near-grazing pixels (ꟻLIP 0.046 against the reference, 0.004 at
    // the hit; docs/defaults.md).
    float back_w = v_back.w;
    vec3 gu = mix(v_grad_u, v_grad_u_back / back_w, t);
    vec3 gv = mix(v_grad_v, v_grad_v_back / back_w, t);
    write_hit(tex, z, gu, gv, v_sign);
}
