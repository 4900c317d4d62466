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

// (b0, b1, h) of world point x under the smooth map, from the affine estimate `tex` by
// SMOOTH_ITERATIONS chord steps with the inverse Jacobian `jinv` (one per segment: the
// Jacobian changes little across one tetrahedron, so the steps converge almost as fast as
// Newton's). Safeguarded: a non-finite value or a b far outside the prism keeps the affine
// estimate (the CPU's src/shell/mapping.rs is full Newton with a line search).
vec3 smooth_bh(PrismData P, vec3 x, vec3 tex, mat3 jinv) {
    vec3 start = affine_bh(P, tex);
    vec3 bh = start;
    for (int i = 0; i < SMOOTH_ITERATIONS; ++i) {
        bh -= smooth_residual(P, x, bh) * jinv;
    }
    return sane_bh(bh) ? bh : start;
}

vec2 smooth_uv(PrismData P, vec2 b) {
    return P.uv.xy + b.x * P.uv.zw + b.y * P.uv_e1.xy;
}

// march() under the smooth map: the same samples, rule and secant step in t, with each
// sample's (uv, h) moved from the affine map's to the smooth map's. Newton runs at three points
// of the segment (its ends and middle); in between, the smooth map's offset from the affine
// one, δ(t) = bh_smooth(t) − bh_affine(t), is interpolated quadratically. δ is smooth along
// the segment (the normalisation and the prism's bilinear term are both quadratic in b), so
// on one tetrahedron's segment the interpolation errs far below the distortion it removes
// (measured against the exact smooth reference: README), at a per-sample cost of a few
// multiply-adds. Samples are the affine march's mix(tf, tb, t) plus δ in texture space, and
// δ is exactly 0 over a flat prism (a select, not a branch: llvmpipe runs both sides of a
// branch), so there this is march() bit for bit. On a hit, `hit_tex` is the smooth
// (u, v, h) of the hit point.
// `jinv` is the inverse Jacobian of X at the segment's middle.
float march_smooth_with(PrismData P, mat3 jinv, vec3 tf, vec3 tb, float zf, float zb,
                        out vec3 hit_tex) {
    vec3 eye = frame.eye.xyz;
    vec3 d = ray_direction_world(gl_FragCoord.xy);
    vec3 af = affine_bh(P, tf);
    vec3 ab = affine_bh(P, tb);
    vec3 am = 0.5 * (af + ab);
    bool curved = P.n2.w == 0.0;
    vec3 d0 = curved ? smooth_bh(P, eye + zf * d, tf, jinv) - af : vec3(0.0);
    vec3 dm = curved ? smooth_bh(P, eye + (0.5 * (zf + zb)) * d, 0.5 * (tf + tb), jinv) - am : vec3(0.0);
    vec3 d1 = curved ? smooth_bh(P, eye + zb * d, tb, jinv) - ab : vec3(0.0);
    // δ(t) = d0 + q1 t + q2 t² through δ(0) = d0, δ(½) = dm, δ(1) = d1, carried into texture
    // space (uv is affine in b): e(t) = e0 + t (e1 + t e2).
    vec3 q2 = 2.0 * (d0 + d1) - 4.0 * dm;
    vec3 q1 = d1 - d0 - q2;
    mat2 uv_of_b = mat2(P.uv.zw, P.uv_e1.xy);
    vec3 e0 = vec3(uv_of_b * d0.xy, d0.z);
    vec3 e1 = vec3(uv_of_b * q1.xy, q1.z);
    vec3 e2 = vec3(uv_of_b * q2.xy, q2.z);
    int n = sample_count(tf, tb);
    float sigma = frame.displacement.x < 0.0 ? -1.0 : 1.0;
    vec3 p0 = tf + e0;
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
        vec3 p = mix(tf, tb, t) + (e0 + t * (e1 + t * e2));
        float dd = side * (p.z - height_at(p.xy));
        instrument_sample(t, dd);
        if (dd <= 0.0) {
            float th = t_prev + (t - t_prev) * d_prev / (d_prev - dd);
            hit_tex = mix(tf, tb, th) + (e0 + th * (e1 + th * e2));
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
    PrismData P = prisms[prism];
    vec3 am = 0.5 * (affine_bh(P, tf) + affine_bh(P, tb));
    return march_smooth_with(P, smooth_jacobian_inverse(P, am), tf, tb, zf, zb, hit_tex);
}

#endif
