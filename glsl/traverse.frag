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
#extension GL_EXT_demote_to_helper_invocation : require
#include "raycast.glsl"
#include "tet.glsl"

layout(location = 0) flat in uint v_tet;

// Per tetrahedron and face: 4 × neighbour + its face there; on the boundary the top bit and
// the row (after the tetrahedra's) of the boundary faces across the face's three edges,
// 4 × tetrahedron + face each (~0u: none).
// A texel buffer like the tetrahedron table (include/tet.glsl), read at every step.
layout(set = 2, binding = 4) uniform usamplerBuffer neighbour_table;

uvec4 neighbours_of(uint row) {
    return texelFetch(neighbour_table, int(row));
}

// More tetrahedra than any ray crosses in the presets by far (a bound against cycles).
const int MAX_WALK = 1024;

// The hit a walk found: its t on the segment tf → tb (view depths z_in → z_out), texture
// point and tetrahedron; where `refine` is set, t is the bracket's inner end and main()
// refines it (once per fragment, not at every step of the walk).
struct Hit {
    float t;
    float z_in;
    float z_out;
    vec3 tf;
    vec3 tb;
    vec3 tex;
    uint ti;
    bool refine;
    Bracket br;
};

// Walks from tetrahedron `ti` (entered through `from_face`, 4: the first, whose entry is
// its entering planes' and the near plane's) until a hit (true, `hit` set; shaded by the
// caller) or the shell's boundary: then `boundary_row` is the exit face's row of
// edge-adjacent boundary faces and `z_exit` where the ray left (~0u where the walk ended
// otherwise).
bool walk(uint ti, uint from_face, float z_in, vec3 eye, vec3 d, out uint boundary_row,
          out float z_exit, out Hit hit) {
    boundary_row = 0xffffffffu;
    z_exit = 0.0;
    hit = Hit(-1.0, 0.0, 0.0, vec3(0.0), vec3(0.0), vec3(0.0), 0u, false,
              Bracket(0.0, 0.0, 0.0, 0.0, 0.0));
    bool first = from_face > 3u;
    // The texture point where the ray left the previous tetrahedron: the next one's entry,
    // carried instead of evaluated again, since evaluating the f32 world→texture rows at an
    // f32 world point errs by ~1e-7·|x| / thickness in h, enough to flip a grazing contact
    // at the shared face (the projected tetrahedra interpolate there instead).
    vec3 carried = vec3(0.0);
    bool have_carried = false;
    // The hit is recorded in the loop and shaded after it, by main(): llvmpipe would run
    // the shading (the tetrahedron's frame rows, the G-buffer writes) at every step,
    // masked, were it in the hit branch, and once per walk were it in walk().
    for (int step = 0; step < MAX_WALK; ++step) {
        // Only the planes and the texture map per step; the shading frame at the hit.
        float z_out = 3.0e38;
        int exit_face = -1;
        // The entry face, if the ray leaves through its plane too: where the ray only grazes
        // this tetrahedron near an edge (float rounding chose the wrong neighbour), going
        // back lets the previous one choose its other face at the same edge.
        float z_back = 3.0e38;
        for (int i = 0; i < 4; ++i) {
            float den, num;
            ray_plane(tet_vec4(ti, TET_PLANES + uint(i)), eye, d, den, num);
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
                return false;
            }
            exit_face = int(from_face);
            z_out = z_in;
        }
        z_out = max(z_out, z_in);
        if (z_out > z_in) {
            vec4 r0 = tet_vec4(ti, TET_TEX_ROWS), r1 = tet_vec4(ti, TET_TEX_ROWS + 1u),
                 r2 = tet_vec4(ti, TET_TEX_ROWS + 2u);
            uvec4 meta = tet_words(ti, TET_META);
            vec3 xf = eye + z_in * d;
            vec3 tf = apply_rows(r0, r1, r2, xf);
            // The carried point where this tetrahedron's map agrees with the previous one's
            // (always but across a repeating map's seam, where u jumps by a whole period).
            if (have_carried && all(lessThan(abs(carried - tf), vec3(0.25)))) {
                tf = carried;
            }
            // Along the ray the map is affine: its derivative, not a second evaluation.
            vec3 dtex = vec3(dot(r0.xyz, d), dot(r1.xyz, d), dot(r2.xyz, d));
            vec3 tb = tf + (z_out - z_in) * dtex;
            float flat_d = uintBitsToFloat(meta.y);
            vec3 tex;
            vec2 range = tet_height_range(meta, frame.displacement.z);
            bool refine;
            Bracket br;
            float t = march_tet_bracket(tf, tb, flat_d, range, z_in, z_out, meta.x, tex, refine,
                                        br);
            if (t >= 0.0) {
                hit = Hit(t, z_in, z_out, tf, tb, tex, ti, refine, br);
                break;
            }
            carried = tb;
            have_carried = true;
        }
        uint next = neighbours_of(ti)[exit_face];
        if ((next & 0x80000000u) != 0u) {
            boundary_row = next & 0x7fffffffu;
            z_exit = z_out;
            return false;
        }
        ti = next >> 2;
        from_face = next & 3u;
        z_in = z_out;
        first = false;
    }
    return hit.t >= 0.0;
}

// Where the boundary folds, the ray that left through a boundary face at z enters again at
// once through a boundary face across one of its edges; that face need not own the pixel in
// rasterisation (the pixel centre can lie on the fold's silhouette edge, whose other side is
// culled), so the walk continues through it. True with (tetrahedron, face, entry) set.
bool fold_reentry(uint row, float z, vec3 eye, vec3 d, out uint t_next, out uint m_next, out float z_next) {
    t_next = 0u;
    m_next = 4u;
    z_next = z;
    uvec4 around = neighbours_of(row);
    for (int k = 0; k < 3; ++k) {
        uint f = around[k];
        if (f == 0xffffffffu) {
            continue;
        }
        uint t2 = f >> 2;
        uint m2 = f & 3u;
        vec4 pl = tet_vec4(t2, TET_PLANES + m2);
        float den = dot(pl.xyz, d);
        if (!(den < 0.0)) {
            continue;
        }
        float z2 = (pl.w - dot(pl.xyz, eye)) / den;
        if (abs(z2 - z) > 1e-4 * z) {
            continue;
        }
        // And the point lies on that face: inside its tetrahedron's other planes.
        vec3 x = eye + z2 * d;
        bool inside = true;
        for (int i = 0; i < 4; ++i) {
            vec4 q = tet_vec4(t2, TET_PLANES + uint(i));
            if (uint(i) != m2 && dot(q.xyz, x) - q.w > 1e-4 * length(q.xyz) * (1.0 + length(x))) {
                inside = false;
            }
        }
        if (inside) {
            t_next = t2;
            m_next = m2;
            z_next = max(z, z2);
            return true;
        }
    }
    return false;
}

void main() {
    vec3 eye = frame.eye.xyz;
    vec3 d = ray_direction_world(gl_FragCoord.xy);   // a point at view depth z is eye + z d
    // The instruments see one fragment per walk; its samples are all the walk's.
    instrument_begin(v_tet, 0u, vec4(0.0), vec4(0.0));
    // A boundary face's depth is where its walk enters the shell, and a hit is never nearer
    // than its entry; the faces of the tetrahedra the near plane cuts are back faces (their
    // walks start at the near plane), so only front faces may skip. The outer layer is
    // drawn first (src/render/method/traverse.rs), so the walks that start behind a pixel's
    // hit, on the inner layer's far side, mostly end here.
    if (gl_FrontFacing && behind_nearest_hit(gl_FragCoord.z)) {
        instrument_end(PROBE_EARLY_OUT, -1.0, 0.0);
        END_FRAGMENT();
    }
    // The walk from this face, then at most one continuation across a fold (checked once
    // per walk, not per step: llvmpipe would run a per-step check for every lane). One loop
    // for both, so that the walk is compiled once and its second pass runs only while a
    // lane needs it (an if around a second copy ran it, masked, for every lane: 11 % of
    // the draw).
    uint ti = v_tet;
    uint from_face = 4u;
    float z_in = frame.depth_params.x;
    bool found = false;
    Hit hit;
    for (int entry = 0; entry < 2; ++entry) {
        uint row;
        float z_exit;
        if (walk(ti, from_face, z_in, eye, d, row, z_exit, hit)) {
            found = true;
            break;
        }
        uint t2, m2;
        float z2;
        if (entry == 1 || row == 0xffffffffu || !fold_reentry(row, z_exit, eye, d, t2, m2, z2)) {
            break;
        }
        ti = t2;
        from_face = m2;
        z_in = z2;
    }
    if (!found) {
        instrument_end(0u, -1.0, 0.0);
        END_FRAGMENT();
    }
    // Refined and shaded once, after both walks.
    if (hit.refine) {
        hit.t = refine_bracket(hit.tf, hit.tb, hit.br);
        hit.tex = mix(hit.tf, hit.tb, hit.t);
    }
    float z = mix(hit.z_in, hit.z_out, hit.t);
    vec3 x = eye + z * d;
    vec3 gu, gv;
    float sgn;
    tet_frame(load_tet(hit.ti), x, gu, gv, sgn);
    instrument_end(PROBE_HIT, hit.t, depth_from_view_z(z));
    write_hit(hit.tex, z, gu, gv, sgn);
}
