// Per-tetrahedron table of the near-plane path and the traversal (set 2). Mirrored by
// `layout::TetData` (src/layout/mod.rs): TET_TEXELS texels per tetrahedron, each member at
// its TET_<MEMBER> texel (tests/layout.rs checks both sides agree). A texel buffer, not a
// storage buffer: llvmpipe loads a storage buffer lane by lane with a bounds check per
// component, a texel fetch with one vector gather (docs/lavapipe.md); the traversal reads
// the table at every step of its walk.
#ifndef TET_GLSL
#define TET_GLSL

#include "prism.glsl"  // widened_height_range

const uint TET_PLANES = 0u;
const uint TET_TEX_ROWS = 4u;
const uint TET_GRAD_U_ROWS = 7u;
const uint TET_GRAD_V_ROWS = 10u;
const uint TET_META = 13u;
const uint TET_SIGN_ID = 14u;
const uint TET_TEXELS = 15u;

// Raw 32-bit words (R32G32B32A32_UINT): floats come back bit for bit through uintBitsToFloat.
layout(set = 2, binding = 0) uniform usamplerBuffer tet_table;

uvec4 tet_words(uint ti, uint k) {
    return texelFetch(tet_table, int(ti * TET_TEXELS + k));
}

vec4 tet_vec4(uint ti, uint k) {
    return uintBitsToFloat(tet_words(ti, k));
}

struct TetData {
    vec4 planes[4];       // outward face planes: dot(n, x) = w
    vec4 tex_rows[3];     // world -> (u, v, h), rows of a 3x4 affine map
    vec4 grad_u_rows[3];  // world -> grad u: the vertices' interpolated barycentrically
    vec4 grad_v_rows[3];  // world -> grad v
    uvec4 meta;           // what the traversal reads per step: x: the tetrahedron's prism
                          // (smooth mapping), y: its constant height (f32 bits, -1 where the
                          // map is not flat over it), z, w: the height range its segments are
                          // clipped to (f32 bits, -+3e38 where none: layout::UNBOUNDED_HEIGHT)
    uvec4 sign_id;        // x: the frame's sign (f32 bits), y: the tetrahedron's id (tet_id)
};

// The tetrahedron's id (Shell::tet_id), for the instruments.
uint tet_id(TetData td) {
    return td.sign_id.y;
}

// The heights where the segment through the tetrahedron whose meta words are `meta` can
// meet the map, widened by the entry tolerance (prism.glsl: the prism's range, copied per
// tetrahedron so that the traversal's step reads it with the texel it reads anyway).
vec2 tet_height_range(uvec4 meta, float tol) {
    return widened_height_range(uintBitsToFloat(meta.z), uintBitsToFloat(meta.w), tol);
}

// The whole entry of tetrahedron ti.
TetData load_tet(uint ti) {
    TetData td;
    for (uint k = 0u; k < 4u; ++k) {
        td.planes[k] = tet_vec4(ti, TET_PLANES + k);
    }
    for (uint k = 0u; k < 3u; ++k) {
        td.tex_rows[k] = tet_vec4(ti, TET_TEX_ROWS + k);
        td.grad_u_rows[k] = tet_vec4(ti, TET_GRAD_U_ROWS + k);
        td.grad_v_rows[k] = tet_vec4(ti, TET_GRAD_V_ROWS + k);
    }
    td.meta = tet_words(ti, TET_META);
    td.sign_id = tet_words(ti, TET_SIGN_ID);
    return td;
}

// The affine map whose rows are r0..r2 (3×4: world → (u, v, h), or → barycentrics) at world
// point x: the rows' dot products with (x, 1).
vec3 apply_rows(vec4 r0, vec4 r1, vec4 r2, vec3 x) {
    return vec3(dot(r0, vec4(x, 1.0)), dot(r1, vec4(x, 1.0)), dot(r2, vec4(x, 1.0)));
}

// The tetrahedron's texture point (u, v, h) at world point x.
vec3 tet_tex(TetData td, vec3 x) {
    return apply_rows(td.tex_rows[0], td.tex_rows[1], td.tex_rows[2], x);
}

// The view ray eye + z·d against a face plane dot(n, x) = w: den = n·d, num = w − n·eye, so
// that the ray meets the plane at z = num / den; den < 0: it enters across the face (the
// normals point outward), den > 0: it leaves.
void ray_plane(vec4 plane, vec3 eye, vec3 d, out float den, out float num) {
    den = dot(plane.xyz, d);
    num = plane.w - dot(plane.xyz, eye);
}

// The shading frame at world point x in the tetrahedron: ∇u and ∇v interpolated from its
// vertices' by the barycentrics of x (one affine map each, composed on the CPU), and the
// sign.
void tet_frame(TetData td, vec3 x, out vec3 grad_u, out vec3 grad_v, out float sgn) {
    grad_u = apply_rows(td.grad_u_rows[0], td.grad_u_rows[1], td.grad_u_rows[2], x);
    grad_v = apply_rows(td.grad_v_rows[0], td.grad_v_rows[1], td.grad_v_rows[2], x);
    sgn = uintBitsToFloat(td.sign_id.x);
}

#endif
