// The smooth mapping's per-prism table (src/layout: PrismData) and what both the vertex and
// the fragment stage compute from it: the affine estimate of (b, h) and the inverse Jacobian
// of the smooth shell X(b, h) = P(b) + s·h·N̂(b).
#ifndef PRISM_GLSL
#define PRISM_GLSL

#include "spec_constants.glsl"  // SPEC_* IDs, generated from src/layout/spec_table.rs
layout(constant_id = SPEC_MAPPING_SMOOTH) const bool MAPPING_SMOOTH = false;

struct PrismData {
    vec4 p2;      // xyz: P2, w: the shell's geometric scale s
    vec4 e0;      // xyz: P0 − P2, w: dmin of the map over the prism's uv triangle
    vec4 e1;      // xyz: P1 − P2, w: dmax
    vec4 n2;      // xyz: N2, w: 1 where the prism is flat (all normals equal), else 0
    vec4 f0;      // xyz: N0 − N2, w: 1 where e0.w, e1.w hold the height range
    vec4 f1;      // xyz: N1 − N2
    vec4 uv;      // xy: uv2, zw: uv0 − uv2
    vec4 uv_e1;   // xy: uv1 − uv2
    vec4 uv_inv;  // rows of [uv0 − uv2, uv1 − uv2]⁻¹
};

// The prism table (binding 2) and the hand-over table (binding 5) are texel buffers of raw
// 32-bit words, PRISM_TEXELS and HANDOVER_TEXELS texels a record, each member at its
// PRISM_<MEMBER> / HANDOVER_<MEMBER> texel (tests/layout.rs checks them against
// `layout::PrismData` and `layout::HandoverEdge`). Not storage buffers: llvmpipe loads those
// lane by lane with a bounds check per component, where a texel fetch is one vector gather
// (docs/lavapipe.md), and the traversal reads its prism at every step of its walk.
const uint PRISM_P2 = 0u;
const uint PRISM_E0 = 1u;
const uint PRISM_E1 = 2u;
const uint PRISM_N2 = 3u;
const uint PRISM_F0 = 4u;
const uint PRISM_F1 = 5u;
const uint PRISM_UV = 6u;
const uint PRISM_UV_E1 = 7u;
const uint PRISM_UV_INV = 8u;
const uint PRISM_TEXELS = 9u;

layout(set = 2, binding = 2) uniform usamplerBuffer prism_table;

vec4 prism_vec4(uint p, uint k) {
    return uintBitsToFloat(texelFetch(prism_table, int(p * PRISM_TEXELS + k)));
}

// Prism p's record.
PrismData load_prism(uint p) {
    return PrismData(prism_vec4(p, PRISM_P2), prism_vec4(p, PRISM_E0), prism_vec4(p, PRISM_E1),
                     prism_vec4(p, PRISM_N2), prism_vec4(p, PRISM_F0), prism_vec4(p, PRISM_F1),
                     prism_vec4(p, PRISM_UV), prism_vec4(p, PRISM_UV_E1),
                     prism_vec4(p, PRISM_UV_INV));
}

// The heights (h) where a segment in prism p can meet the map: [dmin, dmax] of the map over
// the prism's uv triangle (src/shell/mod.rs, prism_height_ranges), widened by the
// entry tolerance `tol` and by 1e-5 (the filter's rounding, a few ulps of values ≤ 1) on
// both sides, so that where a clipped segment starts the entry rule cannot hold. Unbounded
// where the range is not known and under the smooth mapping (its samples can leave the
// triangle's uv).
vec2 widened_height_range(float dmin, float dmax, float tol) {
    if (MAPPING_SMOOTH) {
        return vec2(-3.0e38, 3.0e38);
    }
    float margin = tol + 1e-5;
    return vec2(dmin - margin, dmax + margin);
}

// Prism p's range, from the prism table (f0.w = 0: none).
vec2 prism_height_range(uint p, float tol) {
    if (!MAPPING_SMOOTH && prism_vec4(p, PRISM_F0).w == 0.0) {
        return vec2(-3.0e38, 3.0e38);
    }
    return widened_height_range(prism_vec4(p, PRISM_E0).w, prism_vec4(p, PRISM_E1).w, tol);
}

// The hand-over to neighbouring prisms (smooth.glsl, handed_over), specialised in only where
// some prism of the shell has an edge that needs it (RenderOptions::handover,
// Shell::handover): a few multiply-adds per sample, which llvmpipe runs whether a sample
// needs them or not, and the prism's three records below.
layout(constant_id = SPEC_SMOOTH_HANDOVER) const bool SMOOTH_HANDOVER = false;

// Per prism, per edge k (opposite corner k), the fitted correction from the prism's own
// (uv, h) beyond the edge to the neighbour's (src/shell/handover_fit.rs, src/layout:
// HandoverEdge): xyz of g0..g3 the coefficients of ε, ε·w, ε·h, ε·w·h; w of g0, g1 the
// seam's uv offset, of g2, g3 its slope in w.
struct HandoverEdge {
    vec4 g0;
    vec4 g1;
    vec4 g2;
    vec4 g3;
};

const uint HANDOVER_G0 = 0u;
const uint HANDOVER_G1 = 1u;
const uint HANDOVER_G2 = 2u;
const uint HANDOVER_G3 = 3u;
const uint HANDOVER_TEXELS = 4u;

// Read in tetra.vert for the projected tetrahedra, per fragment by the other paths.
layout(set = 2, binding = 5) uniform usamplerBuffer handover_table;

// Record i (3 × prism + edge).
HandoverEdge load_handover_edge(uint i) {
    int b = int(i * HANDOVER_TEXELS);
    return HandoverEdge(uintBitsToFloat(texelFetch(handover_table, b + int(HANDOVER_G0))),
                        uintBitsToFloat(texelFetch(handover_table, b + int(HANDOVER_G1))),
                        uintBitsToFloat(texelFetch(handover_table, b + int(HANDOVER_G2))),
                        uintBitsToFloat(texelFetch(handover_table, b + int(HANDOVER_G3))));
}

// The affine estimate's (b0, b1, h) of texture point `tex`.
vec3 affine_bh(PrismData P, vec3 tex) {
    vec2 r = tex.xy - P.uv.xy;
    return vec3(dot(P.uv_inv.xy, r), dot(P.uv_inv.zw, r), tex.z);
}

// Corner c's barycentric weight as an affine form of uv: w_c = dot(L.xy, uv) + L.z.
vec3 weight_form(PrismData P, int c) {
    vec2 g = c == 0 ? P.uv_inv.xy : (c == 1 ? P.uv_inv.zw : -(P.uv_inv.xy + P.uv_inv.zw));
    return vec3(g, (c == 2 ? 1.0 : 0.0) - dot(g, P.uv.xy));
}

// Rows of the inverse Jacobian of X at bh (zero rows where it is singular: no step).
mat3 smooth_jacobian_inverse(PrismData P, vec3 bh) {
    float s = P.p2.w;
    vec3 nb = P.n2.xyz + bh.x * P.f0.xyz + bh.y * P.f1.xyz;
    float inv_len = inversesqrt(dot(nb, nb));
    vec3 nh = nb * inv_len;
    // ∂N̂/∂b_k = (F_k − N̂ (N̂·F_k)) / |N|.
    float k = s * bh.z * inv_len;
    vec3 j0 = P.e0.xyz + k * (P.f0.xyz - nh * dot(nh, P.f0.xyz));
    vec3 j1 = P.e1.xyz + k * (P.f1.xyz - nh * dot(nh, P.f1.xyz));
    vec3 j2 = s * nh;
    vec3 c0 = cross(j1, j2);
    float det = dot(j0, c0);
    if (!(abs(det) > 1e-30)) {
        return mat3(0.0);
    }
    // Columns of the returned matrix are the rows of J⁻¹ (so that J⁻¹ r = r * m).
    return mat3(c0, cross(j2, j0), cross(j0, j1)) * (1.0 / det);
}

#endif
