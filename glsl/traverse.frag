#version 460
// Single-pass tetrahedral traversal (--mode traverse): one fragment per pixel and entry
// instead of one per crossed tetrahedron. Drawn on the shell's boundary faces that face the
// eye (and on the back faces of the tetrahedra the near plane cuts, for an eye inside the
// shell), the fragment walks the view ray front to back from tetrahedron to tetrahedron
// through each one's exit face (plane tests on its four faces), marching each segment with
// the same sampling rule as the projected tetrahedra, until a hit or the shell's boundary.
// Where the ray leaves a non-convex shell and enters it again, the re-entry face is another
// boundary face facing the eye: its own fragment walks from there, and the depth test keeps
// the nearest hit (no peeling needed).
#extension GL_EXT_terminate_invocation : require
#include "raycast.glsl"
#include "tet.glsl"

layout(location = 0) flat in uint v_tet;

// Per tetrahedron and face: 4 × neighbour + its face there; on the boundary the top bit and
// the row (after the tetrahedra's) of the boundary faces across the face's three edges,
// 4 × tetrahedron + face each (~0u: none).
layout(set = 2, binding = 4, std430) readonly buffer Neighbours {
    uvec4 neighbours[];
};

// More tetrahedra than any ray crosses in the presets by far (a bound against cycles).
const int MAX_WALK = 1024;

void main() {
    vec3 eye = frame.eye.xyz;
    vec3 d = ray_direction_world(gl_FragCoord.xy);   // a point at view depth z is eye + z d
    uint ti = v_tet;
    uint from_face = 4u;
    float z_in = frame.depth_params.x;
    bool first = true;
    // The instruments see one fragment per walk; its samples are all the walk's.
    instrument_begin(v_tet, 0u, vec4(0.0), vec4(0.0));
    for (int step = 0; step < MAX_WALK; ++step) {
        // Only the planes and the texture map per step; the shading frame at the hit.
        float z_out = 3.0e38;
        int exit_face = -1;
        // The entry face, if the ray leaves through its plane too: where the ray only grazes
        // this tetrahedron near an edge (float rounding chose the wrong neighbour), going
        // back lets the previous one choose its other face at the same edge.
        float z_back = 3.0e38;
        for (int i = 0; i < 4; ++i) {
            vec4 plane = tets[ti].planes[i];
            float den = dot(plane.xyz, d);
            float num = plane.w - dot(plane.xyz, eye);
            if (den < 0.0) {
                if (first) {
                    z_in = max(z_in, num / den);
                }
            } else if (den > 0.0) {
                float z = num / den;
                if (uint(i) == from_face) {
                    z_back = z;
                } else if (z < z_out) {
                    z_out = z;
                    exit_face = i;
                }
            }
        }
        if (exit_face < 0) {
            if (from_face > 3u || z_back > 1.0e38) {
                break;
            }
            exit_face = int(from_face);
            z_out = z_in;
        }
        z_out = max(z_out, z_in);
        if (z_out > z_in) {
            vec4 r0 = tets[ti].tex_rows[0], r1 = tets[ti].tex_rows[1], r2 = tets[ti].tex_rows[2];
            uvec4 meta = tets[ti].meta;
            vec3 xf = eye + z_in * d;
            vec3 xb = eye + z_out * d;
            vec3 tf = vec3(dot(r0, vec4(xf, 1.0)), dot(r1, vec4(xf, 1.0)), dot(r2, vec4(xf, 1.0)));
            vec3 tb = vec3(dot(r0, vec4(xb, 1.0)), dot(r1, vec4(xb, 1.0)), dot(r2, vec4(xb, 1.0)));
            float flat_d = uintBitsToFloat(meta.z);
            vec3 tex;
            float t;
            if (flat_d >= 0.0) {
                t = march_plane(tf, tb, flat_d);
                tex = mix(tf, tb, t);
            } else if (MAPPING_SMOOTH) {
                t = march_smooth(tf, tb, z_in, z_out, meta.x, tex);
            } else {
                t = march(tf, tb);
                tex = mix(tf, tb, t);
            }
            if (t >= 0.0) {
                float z = mix(z_in, z_out, t);
                vec3 x = eye + z * d;
                TetData td = tets[ti];
                vec3 b = vec3(dot(td.bary_rows[0], vec4(x, 1.0)), dot(td.bary_rows[1], vec4(x, 1.0)), dot(td.bary_rows[2], vec4(x, 1.0)));
                vec4 w = vec4(b, 1.0 - b.x - b.y - b.z);
                vec3 gu = w.x * td.grad_u[0].xyz + w.y * td.grad_u[1].xyz + w.z * td.grad_u[2].xyz + w.w * td.grad_u[3].xyz;
                vec3 gv = w.x * td.grad_v[0].xyz + w.y * td.grad_v[1].xyz + w.z * td.grad_v[2].xyz + w.w * td.grad_v[3].xyz;
                instrument_end(PROBE_HIT, t, depth_from_view_z(z));
                write_hit(tex, z, gu, gv, td.grad_u[0].w);
                return;
            }
        }
        uint next = neighbours[ti][exit_face];
        if ((next & 0x80000000u) != 0u) {
            // The ray leaves the shell. Where the boundary folds, it enters again at once
            // through a boundary face across an edge of this one; that face need not own the
            // pixel in rasterisation (the pixel centre can lie on the fold's silhouette
            // edge), so the walk continues through it here.
            uvec4 around = neighbours[next & 0x7fffffffu];
            bool again = false;
            for (int k = 0; k < 3 && !again; ++k) {
                uint f = around[k];
                if (f == 0xffffffffu) {
                    continue;
                }
                uint t2 = f >> 2;
                uint m2 = f & 3u;
                vec4 pl = tets[t2].planes[m2];
                float den = dot(pl.xyz, d);
                if (!(den < 0.0)) {
                    continue;
                }
                float z2 = (pl.w - dot(pl.xyz, eye)) / den;
                if (abs(z2 - z_out) > 1e-4 * z_out) {
                    continue;
                }
                // And the point lies on that face: inside its tetrahedron's other planes.
                vec3 x = eye + z2 * d;
                bool inside = true;
                for (int i = 0; i < 4; ++i) {
                    vec4 q = tets[t2].planes[i];
                    if (uint(i) != m2 && dot(q.xyz, x) - q.w > 1e-4 * length(q.xyz) * (1.0 + length(x))) {
                        inside = false;
                    }
                }
                if (inside) {
                    ti = t2;
                    from_face = m2;
                    z_in = max(z_out, z2);
                    again = true;
                }
            }
            if (!again) {
                break;
            }
            first = false;
            continue;
        }
        ti = next >> 2;
        from_face = next & 3u;
        z_in = z_out;
        first = false;
    }
    instrument_end(0u, -1.0, 0.0);
    END_FRAGMENT();
}
