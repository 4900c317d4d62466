#version 460
// Misses terminate instead of demoting to helpers: nothing after the march needs
// derivatives, and terminated lanes skip the normal and G-buffer work helpers would do.
#extension GL_EXT_terminate_invocation : require
#extension GL_EXT_demote_to_helper_invocation : require
// Near-plane tetrahedra: the view ray is intersected with the tetrahedron's four planes,
// its entry clamped to the near plane (the camera may be inside), then marched as usual.
#include "raycast.glsl"
#include "tet.glsl"

layout(location = 0) flat in uint v_tet;

void main() {
    TetData td = load_tet(v_tet);
    uint path = PROBE_NEAR | (MAPPING_SMOOTH ? PROBE_SMOOTH : 0u) | (INTERSECT_EXACT ? PROBE_EXACT : 0u);
    vec3 eye = frame.eye.xyz;
    vec3 d = ray_direction_world(gl_FragCoord.xy);   // a point at view depth z is eye + z d
    float z_in = frame.depth_params.x;
    float z_out = 3.0e38;
    for (int i = 0; i < 4; ++i) {
        float den, num;
        ray_plane(td.planes[i], eye, d, den, num);
        if (den < 0.0) {
            z_in = max(z_in, num / den);
        } else if (den > 0.0) {
            z_out = min(z_out, num / den);
        } else if (num < 0.0) {
            z_out = -1.0;  // parallel to the face and outside it
        }
    }
    if (z_in >= z_out) {
        instrument_begin(tet_id(td), path, vec4(0.0), vec4(0.0));
        instrument_end(PROBE_OUTSIDE, -1.0, 0.0);
        END_FRAGMENT();
    }
    vec3 xf = eye + z_in * d;
    vec3 xb = eye + z_out * d;
    vec3 tf = tet_tex(td, xf);
    vec3 tb = tet_tex(td, xb);
    instrument_begin(tet_id(td), path, vec4(tf, z_in), vec4(tb, z_out));
    if (behind_nearest_hit(depth_from_view_z(z_in))) {
        instrument_end(PROBE_EARLY_OUT, -1.0, 0.0);
        END_FRAGMENT();
    }
    vec3 tex;
    float t = march_mapped(tf, tb, z_in, z_out, td.meta.x, tex);
    if (t < 0.0) {
        instrument_end(0u, -1.0, 0.0);
        END_FRAGMENT();
    }
    float z = mix(z_in, z_out, t);
    instrument_end(PROBE_HIT, t, depth_from_view_z(z));
    vec3 x = eye + z * d;
    vec3 gu, gv;
    float sgn;
    tet_frame(td, x, gu, gv, sgn);
    write_hit(tex, z, gu, gv, sgn);
}
