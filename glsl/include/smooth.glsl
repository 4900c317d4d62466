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

// march() under the smooth map: the same samples, rule and secant step in t, with each
// sample's (uv, h) moved from the affine map's to the smooth map's. Newton runs at four
// points of the segment, t = 0, ⅓, ⅔, 1; in between, the smooth map's offset from the affine
// one, δ(t) = bh_smooth(t) − bh_affine(t), is interpolated by the cubic through them. δ is
// smooth along the segment (the normalisation and the prism's bilinear term are both
// quadratic in b), so the cubic errs far below the distortion it removes, at a per-sample
// cost of a few multiply-adds. Measured against the tessellated smooth reference (bench,
// 320², N = 16, p99 off depth edges / s): a quadratic through t = 0, ½, 1 left 7.7e-3 on the
// thick torus shell, the cubic 2.7e-3, Newton at every sample 2.5e-3.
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
    float d_prev = sigma * (p0.z - height_at(p0.xy));
    instrument_sample(0.0, d_prev);
    hit_tex = p0;
    if (d_prev <= 0.0 && d_prev >= -frame.displacement.z) {
        return 0.0;
    }
    float side = d_prev > 0.0 ? sigma : -sigma;
    d_prev = abs(d_prev);
    float t_prev = 0.0;
    for (int i = 1; i < n; ++i) {
        float t = float(i) / float(n - 1);
        vec3 p = mix(a, b, t) + t * (c1 + t * (c2 + t * c3));
        float dd = side * (p.z - height_at(p.xy));
        instrument_sample(t, dd);
        if (dd <= 0.0) {
            float th = t_prev + (t - t_prev) * d_prev / (d_prev - dd);
            hit_tex = mix(a, b, th) + th * (c1 + th * (c2 + th * c3));
            return th;
        }
        t_prev = t;
        d_prev = dd;
    }
    return -1.0;
}

// march_smooth_with() for the segment's prism, read from the table (the projected tetrahedra
// pass it from their vertex stage instead, tetra.vert).
float march_smooth(vec3 tf, vec3 tb, float zf, float zb, uint prism, out vec3 hit_tex) {
    return march_smooth_with(prisms[prism], tf, tb, zf, zb, hit_tex);
}

#endif
