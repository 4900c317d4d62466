// The smooth mapping (--mapping smooth, src/shell/mapping.rs): a sample point x on the ray is
// mapped through its prism's smooth shell X(b, h) = P(b) + s·h·N̂(b) — the (b, h) with
// X(b, h) = x, by Newton's method from the tetrahedron's affine estimate — so that h = D(uv(b))
// is the smooth displaced surface instead of the tetrahedra's affine approximation.
// Included by raycast.glsl after height_at, sample_count, secant_zero and illinois_step.
#ifndef SMOOTH_GLSL
#define SMOOTH_GLSL

#include "prism.glsl"

// Steps from the affine estimate: the affine and the smooth map differ by the tetrahedral
// distortion (≲ 1e-2 of the shell), so two steps reach ~1e-6 of it.
const int SMOOTH_ITERATIONS = 2;

// X(b, h) − x.
vec3 smooth_residual(PrismData P, vec3 x, vec3 bh) {
    vec3 nb = P.n2.xyz + bh.x * P.f0.xyz + bh.y * P.f1.xyz;
    return (P.p2.xyz - x) + bh.x * P.e0.xyz + bh.y * P.e1.xyz
         + (P.p2.w * bh.z * inversesqrt(dot(nb, nb))) * nb;
}

bool sane_bh(vec3 bh) {
    return all(greaterThan(bh.xy, vec2(-0.5))) && bh.x + bh.y < 1.5
        && !any(isnan(bh)) && !any(isinf(bh));
}

// The smooth map's (b0, b1, h) of world point x minus the affine estimate `start` there, by
// SMOOTH_ITERATIONS chord steps with the inverse Jacobian `jinv` (one per segment: the
// Jacobian changes little across one tetrahedron, so the steps converge almost as fast as
// Newton's). Safeguarded: a non-finite value or a b far outside the prism keeps the affine
// estimate, offset 0 (the CPU's src/shell/mapping.rs is full Newton with a line search).
vec3 smooth_offset(PrismData P, vec3 x, vec3 start, mat3 jinv) {
    vec3 bh = start;
    for (int i = 0; i < SMOOTH_ITERATIONS; ++i) {
        bh -= smooth_residual(P, x, bh) * jinv;
    }
    return sane_bh(bh) ? bh - start : vec3(0.0);
}

// How far outside its prism's triangle (in barycentrics) a point must lie to be handed to
// the neighbour: ten times what two chord steps in f32 leave of b (~1e-6), so that rounding
// alone never moves a point across an edge. Nearer the edge the prism's own extension
// stands; it meets the neighbour's map on the edge and is off by that distance times the
// change of the normal and uv fields across it.
const float CROSS_EPS = 1e-5;

vec3 weights(vec3 bh) {
    return vec3(bh.x, bh.y, 1.0 - bh.x - bh.y);
}

// The record of edge k of the prism: from the flat inputs HANDOVER_INPUTS where the
// including shader has them (tetra.frag: its vertex stage read the prism's three records,
// as it reads the prism's own), else from the table (a texel buffer: as a storage buffer,
// which llvmpipe read lane by lane, the torus preset's draw at N = 4 measured 340–400 ms
// against 251–262 ms from the vertex stage).
HandoverEdge handover_edge(uint prism, int k) {
#ifdef HANDOVER_INPUTS
    return k == 0 ? HandoverEdge(HANDOVER_INPUTS[0], HANDOVER_INPUTS[1], HANDOVER_INPUTS[2],
                                 HANDOVER_INPUTS[3])
         : k == 1 ? HandoverEdge(HANDOVER_INPUTS[4], HANDOVER_INPUTS[5], HANDOVER_INPUTS[6],
                                 HANDOVER_INPUTS[7])
                  : HandoverEdge(HANDOVER_INPUTS[8], HANDOVER_INPUTS[9], HANDOVER_INPUTS[10],
                                 HANDOVER_INPUTS[11]);
#else
    return load_handover_edge(3u * prism + uint(k));
#endif
}

// The hand-over (Prism::cross_over on the CPU). Two prisms' smooth shells meet in the ruled
// surface over their shared edge, but their tetrahedra meet in its flat two-triangle split,
// so between the two a point lies in P's tetrahedra and on the neighbour Q's shell. A point
// p = (u, v, h) that P's own map places beyond the edge (ε = −w_k > 0) has Q's (u, v, h)
// p + Δ, Δ = ε·G(w, h) + S(w) by the fitted correction (src/shell/handover_fit.rs; on the
// torus preset it errs by at most 4.3e-4 in h − D where P's own map errs by 1.7e-2).
// G = g0 + w g1 + h (g2 + w g3); S = seam + w·slope; w = w_{k+1} as an affine form of uv
// (weight_form).
void handover_terms(HandoverEdge f, vec3 w_form, vec3 p, out vec3 g, out vec2 seam) {
    float w = dot(w_form.xy, p.xy) + w_form.z;
    g = f.g0.xyz + w * f.g1.xyz + p.z * (f.g2.xyz + w * f.g3.xyz);
    seam = vec2(f.g0.w, f.g1.w) + w * vec2(f.g2.w, f.g3.w);
}

// One segment's hand-over as its samples apply it: ε as an affine form of uv, and G and S
// linear in t between their values at the segment's ends. Along one segment w and h are
// nearly affine in t (their offset from affine is the small tetrahedral distortion), so G
// and S are too (up to the w·h term, off linear by Δw·Δh/4 · |g3|). Per sample that leaves
// ~12 operations on 13 live floats instead of ~27 on 22 for G and S at the sample; measured
// (torus and earth, N = 16 and 32, one interleaved run) 0.73–0.98× the frame time of that,
// with the same depth to four digits against both references.
struct SegmentHandover {
    vec3 eps;
    vec3 g_start;
    vec3 g_end;
    vec2 seam_start;
    vec2 seam_end;
};

// Across edge k of the prism, for the segment from p_start to p_end.
SegmentHandover segment_handover(PrismData P, uint prism, int k, vec3 p_start, vec3 p_end) {
    HandoverEdge f = handover_edge(prism, k);
    vec3 w_form = weight_form(P, k == 2 ? 0 : k + 1);
    SegmentHandover h;
    h.eps = -weight_form(P, k);
    handover_terms(f, w_form, p_start, h.g_start, h.seam_start);
    handover_terms(f, w_form, p_end, h.g_end, h.seam_end);
    return h;
}

// Sample p at t, handed over where it lies beyond the edge by more than CROSS_EPS (nearer,
// P's own map stands: it meets the neighbour's on the edge, and rounding alone must never
// move a point across).
vec3 handed_over(SegmentHandover h, vec3 p, float t) {
    float eps = dot(h.eps.xy, p.xy) + h.eps.z;
    vec3 d = eps * mix(h.g_start, h.g_end, t);
    d.xy += mix(h.seam_start, h.seam_end, t);
    return eps > CROSS_EPS ? p + d : p;
}

// The power-basis coefficients (of r, r², r³) of the cubic through v0..v3 at r = 0, ⅓, ⅔, 1:
// Newton's forward form on 3r, v0 + 3r (Δ1 + (3r − 1)(Δ2/2 + (3r − 2) Δ3/6)), expanded.
void cubic_through(vec3 v0, vec3 v1, vec3 v2, vec3 v3, out vec3 m1, out vec3 m2, out vec3 m3) {
    vec3 f1 = v1 - v0;
    vec3 f2 = 0.5 * (v2 - 2.0 * v1 + v0);
    vec3 f3 = (1.0 / 6.0) * (v3 - 3.0 * (v2 - v1) - v0);
    m1 = 3.0 * (f1 - f2 + 2.0 * f3);
    m2 = 9.0 * (f2 - 3.0 * f3);
    m3 = 27.0 * f3;
}

// march() under the smooth map: the same samples, rule and secant step in t, with each
// sample's (uv, h) moved from the affine map's to the smooth map's. Newton runs at four
// points of the segment, t = 0, ⅓, ⅔, 1; in between, the smooth map's offset from the affine
// one, δ(t) = bh_smooth(t) − bh_affine(t), is interpolated by the cubic through them. δ is
// smooth along the segment (the normalisation and the prism's bilinear term are both
// quadratic in b), so the cubic errs far below the distortion it removes, at a per-sample
// cost of a few multiply-adds. Measured against the tessellated smooth reference (bench,
// 320², N = 16, p99 off depth edges / s): a quadratic through t = 0, ½, 1 left 7.7e-3 on the
// thick torus shell, the cubic 2.7e-3, Newton at every sample 2.5e-3.
// Where a Newton point lies beyond an edge of the prism's triangle, the segment crosses into
// a neighbour's shell, which the prism's own map only approximates: every sample beyond that
// edge is handed over (handed_over). One edge per segment, the one its Newton points lie
// furthest beyond; a segment leaving by two edges near a corner keeps the prism's own map
// across the other.
// Samples are the affine march's mix(tf, tb, t) plus δ in texture space, and δ is exactly 0
// over a flat prism (a select, not a branch: llvmpipe runs both sides of a branch), so there
// this is march() bit for bit. On a hit, `hit_tex` is the smooth (u, v, h) of the hit point.
// The chord steps use the inverse Jacobian of X at the segment's middle.
float march_smooth_with(PrismData P, uint prism, vec3 tf, vec3 tb, float zf, float zb,
                        out vec3 hit_tex) {
    vec3 eye = frame.eye.xyz;
    vec3 d = ray_direction_world(gl_FragCoord.xy);
    vec3 af = affine_bh(P, tf);
    vec3 ab = affine_bh(P, tb);
    mat3 jinv = smooth_jacobian_inverse(P, 0.5 * (af + ab));
    bool curved = P.n2.w == 0.0;
    const float THIRD = 1.0 / 3.0;
    vec3 y0 = curved ? smooth_offset(P, eye + zf * d, af, jinv) : vec3(0.0);
    vec3 y1 = curved ? smooth_offset(P, eye + mix(zf, zb, THIRD) * d, mix(af, ab, THIRD), jinv)
                     : vec3(0.0);
    vec3 y2 = curved ? smooth_offset(P, eye + mix(zf, zb, 2.0 * THIRD) * d,
                                     mix(af, ab, 2.0 * THIRD), jinv)
                     : vec3(0.0);
    vec3 y3 = curved ? smooth_offset(P, eye + zb * d, ab, jinv) : vec3(0.0);
    // The cubic in Newton's forward form on r = 3t,
    // δ = y0 + r (Δ1 + (r − 1)(Δ2/2 + (r − 2) Δ3/6)), expanded in t and carried into
    // texture space (uv is affine in b). Its constant term goes into the affine march's ends,
    // so a sample is mix(a, b, t) + t (c1 + t (c2 + t c3)): five live vectors instead of tf,
    // tb and four offsets, and over a flat prism a = tf, b = tb and the c are 0 exactly.
    // (Folding tf and tb into the cubic as well would leave four, but changes a flat prism's
    // rounding; on llvmpipe the three forms' per-sample costs were within the host's noise.)
    vec3 m1, m2, m3;
    cubic_through(y0, y1, y2, y3, m1, m2, m3);
    mat2 uv_of_b = mat2(P.uv.zw, P.uv_e1.xy);
    vec3 e0 = vec3(uv_of_b * y0.xy, y0.z);
    vec3 a = tf + e0;
    vec3 b = tb + e0;
    vec3 c1 = vec3(uv_of_b * m1.xy, m1.z);
    vec3 c2 = vec3(uv_of_b * m2.xy, m2.z);
    vec3 c3 = vec3(uv_of_b * m3.xy, m3.z);
    int n = sample_count(tf, tb);
    SegmentHandover handover;
    vec3 p0 = a;
    // The if on the constant itself lets the driver's compiler drop all of it where the
    // shell needs no hand-over (as one operand of a select or a loop bound the constant was
    // not folded away: measured, the head preset, which needs none, paid the full cost).
    if (SMOOTH_HANDOVER) {
        // Per corner, the smallest weight of the four Newton points: where one is negative
        // the segment leaves the prism's triangle by the edge opposite that corner.
        vec3 lowest = min(min(weights(af + y0), weights(mix(af, ab, THIRD) + y1)),
                          min(weights(mix(af, ab, 2.0 * THIRD) + y2), weights(ab + y3)));
        float outside = min(lowest.x, min(lowest.y, lowest.z));
        int k = lowest.x == outside ? 0 : (lowest.y == outside ? 1 : 2);
        handover = segment_handover(P, prism, k, a, b + c1 + c2 + c3);
        p0 = handed_over(handover, p0, 0.0);
    }
    float sigma = frame.displacement.x < 0.0 ? -1.0 : 1.0;
    float d0 = sigma * (p0.z - height_at(p0.xy));
    instrument_sample(0.0, d0);
    hit_tex = p0;
    bool entry = d0 <= 0.0 && d0 >= -frame.displacement.z;
    float t_hit = entry ? 0.0 : -1.0;
    float side = d0 > 0.0 ? sigma : -sigma;
    float d_prev = abs(d0);
    float t_prev = 0.0;
    int n_cubic = entry ? 0 : n;
    bool bracketed = false;
    float t_next = 0.0;
    float d_next = 0.0;
    for (int i = 1; i < n_cubic; ++i) {
        float t = float(i) / float(n - 1);
        vec3 p = mix(a, b, t) + t * (c1 + t * (c2 + t * c3));
        if (SMOOTH_HANDOVER) {
            p = handed_over(handover, p, t);
        }
        float dd = side * (p.z - height_at(p.xy));
        instrument_sample(t, dd);
        if (dd <= 0.0) {
            bracketed = true;
            t_next = t;
            d_next = dd;
            break;
        }
        t_prev = t;
        d_prev = dd;
    }
    // raycast.glsl's refine_bracket (Illinois regula falsi) on the smooth samples, after the
    // loop for the reason below.
    if (bracketed) {
        float last = 0.0;
        for (int k = 0; k < SECANT_STEPS; ++k) {
            float tm = secant_zero(t_prev, d_prev, t_next, d_next);
            vec3 p = mix(a, b, tm) + tm * (c1 + tm * (c2 + tm * c3));
            if (SMOOTH_HANDOVER) {
                p = handed_over(handover, p, tm);
            }
            float dm = side * (p.z - height_at(p.xy));
            instrument_sample(tm, dm);
            illinois_step(tm, dm, t_prev, d_prev, t_next, d_next, last);
        }
        t_hit = secant_zero(t_prev, d_prev, t_next, d_next);
    }
    // The hit's (u, v, h) after the loop, not in its hit branch: llvmpipe runs an if's body
    // at every sample, masked, whether a lane takes it or not. Moved here, the torus preset's
    // frame went from 1.70× to 1.58× the affine one at N = 16 and from 1.48× to 1.33× at
    // N = 32 (one interleaved run, four rounds), with bit-identical images.
    if (!entry) {
        hit_tex = mix(a, b, t_hit) + t_hit * (c1 + t_hit * (c2 + t_hit * c3));
        if (SMOOTH_HANDOVER) {
            hit_tex = handed_over(handover, hit_tex, t_hit);
        }
    }
    return t_hit;
}

// The prism's table row: from the flat inputs PRISM_INPUTS where the including shader has
// them (tetra.frag: its vertex stage read the row, tetra.vert), else from the table.
PrismData prism_data(uint prism) {
#ifdef PRISM_INPUTS
    return PrismData(PRISM_INPUTS[0], PRISM_INPUTS[1], PRISM_INPUTS[2], PRISM_INPUTS[3],
                     PRISM_INPUTS[4], PRISM_INPUTS[5], PRISM_INPUTS[6], PRISM_INPUTS[7],
                     PRISM_INPUTS[8]);
#else
    return load_prism(prism);
#endif
}

// march_smooth_with() for the segment's prism (prism_data).
float march_smooth(vec3 tf, vec3 tb, float zf, float zb, uint prism, out vec3 hit_tex) {
    return march_smooth_with(prism_data(prism), prism, tf, tb, zf, zb, hit_tex);
}

#endif
