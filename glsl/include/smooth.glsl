// The smooth mapping (--mapping smooth, src/shell/mapping.rs): a sample point x on the ray is
// mapped through its prism's smooth shell X(b, h) = P(b) + s·h·N̂(b) — the (b, h) with
// X(b, h) = x, by Newton's method from the tetrahedron's affine estimate — so that h = D(uv(b))
// is the smooth displaced surface instead of the tetrahedra's affine approximation.
// Included by raycast.glsl after height_at and sample_count.
#ifndef SMOOTH_GLSL
#define SMOOTH_GLSL

#include "prism.glsl"

// Steps from the affine estimate: the affine and the smooth map differ by the tetrahedral
// distortion (≲ 1e-2 of the shell), so two steps reach ~1e-6 of it.
const int SMOOTH_ITERATIONS = 2;

// The hand-over to neighbouring prisms (march_handed_over), specialised in only where the
// shell has a prism that needs it (TetraOptions::handover, Shell::handover): on llvmpipe a
// loop that no lane enters still runs its body once, masked, so the code costs every
// fragment something whether taken or not.
layout(constant_id = 14) const bool SMOOTH_HANDOVER = false;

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

float weight_min(vec3 bh) {
    vec3 w = weights(bh);
    return min(w.x, min(w.y, w.z));
}

// The start of Newton in Q for a point at bh in P: the point of their shared edge nearest b
// (P's weights clamped to the triangle), which lies on Q's edge too, so its b there solves
// the 2×2 normal equations of Q's edge vectors. h carries over (on the shared ruled surface
// both shells give a point the same h).
vec3 handover_start(PrismData P, PrismData Q, vec3 bh) {
    vec3 w = max(weights(bh), vec3(0.0));
    w /= w.x + w.y + w.z;
    vec3 r = (P.p2.xyz + w.x * P.e0.xyz + w.y * P.e1.xyz) - Q.p2.xyz;
    float a00 = dot(Q.e0.xyz, Q.e0.xyz);
    float a01 = dot(Q.e0.xyz, Q.e1.xyz);
    float a11 = dot(Q.e1.xyz, Q.e1.xyz);
    vec2 rhs = vec2(dot(Q.e0.xyz, r), dot(Q.e1.xyz, r));
    return vec3(vec2(a11 * rhs.x - a01 * rhs.y, a00 * rhs.y - a01 * rhs.x)
                    / (a00 * a11 - a01 * a01), bh.z);
}

// The hand-over (Prism::cross_over on the CPU). Two prisms' smooth shells meet in the ruled
// surface over their shared edge, but their tetrahedra meet in its flat two-triangle split,
// so between the two a point lies in P's tetrahedra and on the neighbour Q's shell. This
// marches march_smooth_with()'s samples again, each sample that P's own map (the cubic
// a, b, c1..c3) places beyond `edge` mapped through Q instead: chord steps from the shared
// edge with Q's inverse Jacobian at the segment's middle. One loop over the samples, t = 0
// included, with Q read once: on llvmpipe this body runs once, masked, in every fragment
// of the specialisation, so it is kept to one sample's work.
float march_handed_over(PrismData P, int edge, vec3 a, vec3 b, vec3 c1, vec3 c2, vec3 c3,
                        float zf, float zb, int n, out vec3 hit_tex) {
    vec3 eye = frame.eye.xyz;
    vec3 d = ray_direction_world(gl_FragCoord.xy);
    float sigma = frame.displacement.x < 0.0 ? -1.0 : 1.0;
    int next = prism_next(P, edge);
    PrismData Q = prisms[max(next, 0)];
    vec3 mid = mix(a, b, 0.5) + 0.5 * (c1 + 0.5 * (c2 + 0.5 * c3));
    mat3 qjinv = smooth_jacobian_inverse(Q, handover_start(P, Q, affine_bh(P, mid)));
    float side = sigma;
    float d_prev = 0.0;
    float t_prev = 0.0;
    vec3 p_prev = a;
    hit_tex = a;
    for (int i = 0; i < n; ++i) {
        float t = float(i) / float(n - 1);
        vec3 p = mix(a, b, t) + t * (c1 + t * (c2 + t * c3));
        vec3 bh = affine_bh(P, p);
        vec3 x = eye + mix(zf, zb, t) * d;
        vec3 qbh = handover_start(P, Q, bh);
        // One step more than from the affine estimate: the start is off by the point's
        // distance from the edge, not by the (smaller) distortion.
        for (int j = 0; j <= SMOOTH_ITERATIONS; ++j) {
            qbh -= smooth_residual(Q, x, qbh) * qjinv;
        }
        bool take = next >= 0 && weights(bh)[edge] < -CROSS_EPS && sane_bh(qbh)
                 && weight_min(qbh) >= -CROSS_EPS;
        p = take ? vec3(prism_uv(Q, qbh.xy), qbh.z) : p;
        float gap = p.z - height_at(p.xy);
        if (i == 0) {
            float f = sigma * gap;
            instrument_sample(t, f);
            hit_tex = p;
            if (f <= 0.0 && f >= -frame.displacement.z) {
                return 0.0;
            }
            side = f > 0.0 ? sigma : -sigma;
            d_prev = abs(f);
        } else {
            float dd = side * gap;
            instrument_sample(t, dd);
            if (dd <= 0.0) {
                float k = d_prev / (d_prev - dd);
                // Between two samples (u, v, h) is taken as linear, as the secant step is.
                hit_tex = mix(p_prev, p, k);
                return t_prev + (t - t_prev) * k;
            }
            d_prev = dd;
        }
        t_prev = t;
        p_prev = p;
    }
    return -1.0;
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
// a neighbour's shell (march_handed_over), which the prism's own map only approximates: if the
// march came near the surface there, it is repeated with each sample handed over.
// Samples are the affine march's mix(tf, tb, t) plus δ in texture space, and δ is exactly 0
// over a flat prism (a select, not a branch: llvmpipe runs both sides of a branch), so there
// this is march() bit for bit. On a hit, `hit_tex` is the smooth (u, v, h) of the hit point.
// The chord steps use the inverse Jacobian of X at the segment's middle.
float march_smooth_with(PrismData P, vec3 tf, vec3 tb, float zf, float zb, out vec3 hit_tex) {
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
    vec3 f1 = y1 - y0;
    vec3 f2 = 0.5 * (y2 - 2.0 * y1 + y0);
    vec3 f3 = (1.0 / 6.0) * (y3 - 3.0 * (y2 - y1) - y0);
    vec3 m1 = 3.0 * (f1 - f2 + 2.0 * f3);
    vec3 m2 = 9.0 * (f2 - 3.0 * f3);
    vec3 m3 = 27.0 * f3;
    mat2 uv_of_b = mat2(P.uv.zw, P.uv_e1.xy);
    vec3 e0 = vec3(uv_of_b * y0.xy, y0.z);
    vec3 a = tf + e0;
    vec3 b = tb + e0;
    vec3 c1 = vec3(uv_of_b * m1.xy, m1.z);
    vec3 c2 = vec3(uv_of_b * m2.xy, m2.z);
    vec3 c3 = vec3(uv_of_b * m3.xy, m3.z);
    int n = sample_count(tf, tb);
    float sigma = frame.displacement.x < 0.0 ? -1.0 : 1.0;
    vec3 p0 = a;
    float d0 = sigma * (p0.z - height_at(p0.xy));
    instrument_sample(0.0, d0);
    hit_tex = p0;
    bool entry = d0 <= 0.0 && d0 >= -frame.displacement.z;
    float t_hit = entry ? 0.0 : -1.0;
    float side = d0 > 0.0 ? sigma : -sigma;
    float d_prev = abs(d0);
    // The smallest |f| met: how near the surface the march came.
    float closest = d_prev;
    float t_prev = 0.0;
    int n_cubic = entry ? 0 : n;
    for (int i = 1; i < n_cubic; ++i) {
        float t = float(i) / float(n - 1);
        vec3 p = mix(a, b, t) + t * (c1 + t * (c2 + t * c3));
        float dd = side * (p.z - height_at(p.xy));
        instrument_sample(t, dd);
        closest = min(closest, abs(dd));
        if (dd <= 0.0) {
            t_hit = t_prev + (t - t_prev) * d_prev / (d_prev - dd);
            hit_tex = mix(a, b, t_hit) + t_hit * (c1 + t_hit * (c2 + t_hit * c3));
            break;
        }
        t_prev = t;
        d_prev = dd;
    }
    // The hand-over: the samples above mapped points beyond an edge by this prism's own map.
    // Where none of them came nearer the surface than that map can be off the neighbour's
    // (P.f1.w, Shell::handover), every sign of f and so the hit's interval are the
    // neighbour's too. Otherwise the segment is marched again with each sample handed over
    // where it lies beyond the edge (a loop that only such fragments iterate; llvmpipe still
    // runs its body once, masked, in every fragment). The if on the constant itself lets the
    // driver's compiler drop all of it where the shell needs no hand-over: as one operand of
    // the loop's bound the constant was not folded away (measured: the head preset, whose
    // margins are all 0, paid the full cost).
    if (SMOOTH_HANDOVER) {
        // Per corner, the smallest weight of the four Newton points: where one is negative
        // the segment leaves the prism's triangle by the edge opposite that corner.
        vec3 lowest = min(min(weights(af + y0), weights(mix(af, ab, THIRD) + y1)),
                          min(weights(mix(af, ab, 2.0 * THIRD) + y2), weights(ab + y3)));
        float outside = min(lowest.x, min(lowest.y, lowest.z));
        int edge = lowest.x == outside ? 0 : (lowest.y == outside ? 1 : 2);
        bool redo = curved && outside < -CROSS_EPS && closest < P.f1.w;
        for (int r = 0; r < (redo ? 1 : 0); ++r) {
            t_hit = march_handed_over(P, edge, a, b, c1, c2, c3, zf, zb, n, hit_tex);
        }
    }
    return t_hit;
}

// march_smooth_with() for the segment's prism, read from the table (the projected tetrahedra
// pass it from their vertex stage instead, tetra.vert).
float march_smooth(vec3 tf, vec3 tb, float zf, float zb, uint prism, out vec3 hit_tex) {
    return march_smooth_with(prisms[prism], tf, tb, zf, zb, hit_tex);
}

#endif
