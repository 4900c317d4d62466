// The per-pixel ray cast of the paper's §4: N samples from the front to the back point,
// first sign change of h − D, secant refinement, bump normal from the stored gradients.
#ifndef RAYCAST_GLSL
#define RAYCAST_GLSL
#include "frame.glsl"

#include "spec_constants.glsl"  // SPEC_* IDs, generated from src/layout/spec_table.rs
// Samples per segment: N > 0 fixed (the paper's rule); 0 adaptive: one sample per MAX_STEP
// texels of the segment's length in the height map's uv, between 2 and MAX_SAMPLES, so no
// step is longer than MAX_STEP texels and short segments (the usual case) take few.
layout(constant_id = SPEC_SAMPLES) const int SAMPLES = 4;
layout(constant_id = SPEC_MAX_STEP) const float MAX_STEP = 1.0;
layout(constant_id = SPEC_MAX_SAMPLES) const int MAX_SAMPLES = 64;
// Regula falsi steps inside the bracket of the first sign change (refine_bracket).
layout(constant_id = SPEC_SECANT_STEPS) const int SECANT_STEPS = 0;

// The gradients (dD/du, dD/dv), RG32F, one level (the paper's combined texture less its
// height, which height_only holds). Sampled bilinear.
layout(set = 1, binding = 0) uniform sampler2D height_map;
layout(set = 1, binding = 1) uniform sampler2D color_map;
layout(set = 1, binding = 2) uniform sampler2D height_only;

// END_FRAGMENT(): how a fragment that writes nothing ends (terminate, or --no-terminate).
#include "end_fragment.glsl"
#include "instrument.glsl"
#include "exact.glsl"

float height_at(vec2 uv) {
    return textureLod(height_only, uv, 0.0).r;
}

// Parameter t in [0, 1] of the hit on the segment tf → tb (texture space), or −1 on a miss.
// Samples sit at t = i / (n − 1) (N = 4: 0, 1/3, 2/3, 1 as in the paper).
// With σ = sign(s), f = σ·(h − D) is positive outside the solid (the +N side of the displaced
// surface, for either sign of the scale). The surface is two-sided: the hit is the first sign
// change of f in either direction — seen from outside the first point on or below it, from
// below or inside the first point on or above it — or the entry itself when |f| is within
// the tolerance there (shared faces leave no pinholes). A fragment behind a nearer hit loses
// the depth test.
int sample_count(vec3 tf, vec3 tb) {
    if (SAMPLES > 0) {
        return SAMPLES < 2 ? 2 : SAMPLES;
    }
    float texels = length((tb.xy - tf.xy) * vec2(textureSize(height_map, 0)));
    return clamp(int(ceil(texels / MAX_STEP)) + 1, 2, MAX_SAMPLES);
}

// The zero of the secant through (t_out, d_out) and (t_in, d_in), d_out > 0 ≥ d_in.
float secant_zero(float t_out, float d_out, float t_in, float d_in) {
    return t_out + (t_in - t_out) * d_out / (d_out - d_in);
}

// One Illinois step of refine_bracket (and of the smooth march's refinement): the sample
// (tm, dm) at the secant's zero replaces the bracket's end of its sign, and the kept end's
// difference is halved when that end was kept the step before too (`last`: +1 the outer end
// was replaced, −1 the inner, 0 none yet).
void illinois_step(float tm, float dm, inout float t_out, inout float d_out, inout float t_in,
                   inout float d_in, inout float last) {
    if (dm <= 0.0) {
        t_in = tm;
        d_in = dm;
        d_out *= last < 0.0 ? 0.5 : 1.0;
        last = -1.0;
    } else {
        t_out = tm;
        d_out = dm;
        d_in *= last > 0.0 ? 0.5 : 1.0;
        last = 1.0;
    }
}

#include "smooth.glsl"
#include "surface.glsl"

// The sample point at t on the segment tf → tb, one expression for every sample (the first,
// the loop's, the secant steps'): the driver's compiler may contract or reassociate one
// mix() differently in two places (seen: 1-ulp depth differences between a clipped and an
// unclipped march at one-texel steps), and march_range's bit-for-bit claim needs a clipped
// march's samples to be the whole march's own. fma rounds once wherever it stands.
vec3 segment_at(vec3 tf, vec3 tb, float t) {
    return fma(vec3(t), tb - tf, tf);
}

// A bracket of the first sign change that the march found and has not yet refined.
struct Bracket {
    float side;
    float t_out;
    float d_out;
    float t_in;
    float d_in;
};

// The crossing inside a bracket [t_out, t_in] of the march (d_out > 0 ≥ d_in, both
// side·(h − D)): SECANT_STEPS steps of regula falsi, each a sample at the secant's zero that
// replaces the bracket's end of the same sign, then the secant's zero of the last bracket
// (SECANT_STEPS 0: the paper's one secant step). The Illinois rule halves the kept end's
// difference when the same end is kept twice, so that a convex stretch of f cannot pin one
// end and leave the bracket long (plain regula falsi converges only linearly there). The
// bracket only shrinks, so the hit stays between the two samples that found it:
// refinement moves a depth, never a hit or a miss. A bilinear D is smooth between texel
// lines, where this converges superlinearly; so the steps buy depth accuracy at one sample
// each per hit, where a shorter step would pay at every sample of every fragment.
float refine_bracket(vec3 tf, vec3 tb, float side, float t_out, float d_out, float t_in,
                     float d_in) {
    // Which end the last step replaced: +1 the outer, −1 the inner, 0 none yet.
    float last = 0.0;
    for (int k = 0; k < SECANT_STEPS; ++k) {
        float tm = secant_zero(t_out, d_out, t_in, d_in);
        vec3 p = segment_at(tf, tb, tm);
        float dm = side * (p.z - height_at(p.xy));
        instrument_sample(tm, dm);
        illinois_step(tm, dm, t_out, d_out, t_in, d_in, last);
    }
    return secant_zero(t_out, d_out, t_in, d_in);
}

// march() over the samples of [t_lo, t_hi] only, where the caller knows that no crossing
// and no entry hit lies outside it (clip_to_range): the same sample grid t = i · 1/(n − 1)
// from the sample at or before t_lo to the one at or after t_hi, so the result is the full
// march's bit for bit. The side comes from the first sample taken: f keeps its sign before
// t_lo. t_lo's rounding (~1e-7) is far inside the clip's margin (≥ 1e-5 of height, so ≥ 1e-5
// in t for the |Δh| ≤ 1 of a shell segment): the grid sample at or before the true t_lo is
// the one floor() picks.
//
// march_range_bracket() stops short of the refinement: it returns −1 (no crossing), a final t
// (`refine` false: the entry hit, the exact intersection), or, with `refine` true, the
// bracket `br` whose crossing refine_bracket() finds. A caller that marches several
// segments per fragment (the traversal) refines once after its loop: in the loop llvmpipe
// would run the secant steps, masked, at every segment where some lane of the group hit.
float march_range_bracket(vec3 tf, vec3 tb, float t_lo, float t_hi, out bool refine,
                          out Bracket br) {
    refine = false;
    br = Bracket(0.0, 0.0, 0.0, 0.0, 0.0);
    if (INTERSECT_EXACT) {
        return march_exact(tf, tb);
    }
    int n = sample_count(tf, tb);
    float sigma = frame.displacement.x < 0.0 ? -1.0 : 1.0;
    int first = min(n - 1, int(floor(t_lo * float(n - 1))));
    int last = min(n - 1, int(ceil(t_hi * float(n - 1))));
    // Grid point i is i · dt everywhere (a division in one place and a hoisted reciprocal in
    // another would differ in the last bit).
    float dt = 1.0 / float(n - 1);
    float t_prev = float(first) * dt;
    vec3 p0 = segment_at(tf, tb, t_prev);
    float d_prev = sigma * (p0.z - height_at(p0.xy));
    instrument_sample(t_prev, d_prev);
    if (first == 0 && d_prev <= 0.0 && d_prev >= -frame.displacement.z) {
        return 0.0;
    }
    // The side the entry lies on; from here on d > 0 means "still on that side".
    float side = d_prev > 0.0 ? sigma : -sigma;
    d_prev = abs(d_prev);
    // The bracket [t_prev, t_next] of the first sign change; refined after the loop, not in
    // its exit branch, which llvmpipe runs (masked) at every step whether a lane takes it or
    // not (docs/lavapipe.md).
    bool bracketed = false;
    float t_next = 0.0;
    float d_next = 0.0;
    for (int i = first + 1; i <= last; ++i) {
        float t = float(i) * dt;
        vec3 p = segment_at(tf, tb, t);
        float d = side * (p.z - height_at(p.xy));
        instrument_sample(t, d);
        if (d <= 0.0) {
            bracketed = true;
            t_next = t;
            d_next = d;
            break;
        }
        t_prev = t;
        d_prev = d;
    }
    if (!bracketed) {
        return -1.0;
    }
    refine = true;
    br = Bracket(side, t_prev, d_prev, t_next, d_next);
    return t_next;
}

float refine_bracket(vec3 tf, vec3 tb, Bracket br) {
    return refine_bracket(tf, tb, br.side, br.t_out, br.d_out, br.t_in, br.d_in);
}

float march_range(vec3 tf, vec3 tb, float t_lo, float t_hi) {
    bool refine;
    Bracket br;
    float t = march_range_bracket(tf, tb, t_lo, t_hi, refine, br);
    if (refine) {
        t = refine_bracket(tf, tb, br);
    }
    return t;
}

float march(vec3 tf, vec3 tb) {
    return march_range(tf, tb, 0.0, 1.0);
}

// march() where D is the constant c over the segment: f = σ(h − c) is linear in t, so the
// sign change is found exactly with no texture sample, with the same entry rule and sides.
float march_plane(vec3 tf, vec3 tb, float c) {
    float sigma = frame.displacement.x < 0.0 ? -1.0 : 1.0;
    float d0 = sigma * (tf.z - c);
    if (d0 <= 0.0 && d0 >= -frame.displacement.z) {
        return 0.0;
    }
    float d1 = sigma * (tb.z - c);
    // A crossing lies on the segment where the two ends are on either side of the plane
    // (d1 exactly 0 counts as reached: "on or below").
    if ((d0 > 0.0) == (d1 > 0.0) && d1 != 0.0) {
        return -1.0;
    }
    return clamp(d0 / (d0 - d1), 0.0, 1.0);
}

// The segment's march under the frame's mapping: march_smooth() through prism `prism` (zf, zb:
// the segment's ends' view depths) under MAPPING_SMOOTH, else march(). `tex`: the hit's
// (u, v, h).
float march_mapped(vec3 tf, vec3 tb, float zf, float zb, uint prism, out vec3 tex) {
    float t;
    if (MAPPING_SMOOTH) {
        t = march_smooth(tf, tb, zf, zb, prism, tex);
    } else {
        t = march(tf, tb);
        tex = mix(tf, tb, t);
    }
    return t;
}

// The part [t0, t1] of the segment tf → tb (t in [0, 1]) where h lies within `range`, false
// where none does. h is affine in t, so outside that part f = σ·(h − D) keeps one sign and
// the first sign change (or an entry hit) can only lie inside it.
bool clip_to_range(float h0, float h1, vec2 range, out float t0, out float t1) {
    float dh = h1 - h0;
    if (abs(dh) < 1e-30) {
        t0 = 0.0;
        t1 = 1.0;
        return h0 >= range.x && h0 <= range.y;
    }
    float a = (range.x - h0) / dh;
    float b = (range.y - h0) / dh;
    t0 = max(0.0, min(a, b));
    t1 = min(1.0, max(a, b));
    return t0 <= t1;
}

// A tetrahedron's segment: where the map is flat over it (flat_d ≥ 0) the surface is the
// plane h = flat_d, march_plane(); else march_mapped(), taking only the samples of the part
// of the segment within the prism's height range `range` (prism_height_range, unbounded
// under the smooth mapping): a ray through the air above the relief takes none, and one
// that enters it skips the samples before. The result is the whole march's (march_range),
// stopped short of the refinement where `refine` is set (march_range_bracket).
float march_tet_bracket(vec3 tf, vec3 tb, float flat_d, vec2 range, float zf, float zb,
                        uint prism, out vec3 tex, out bool refine, out Bracket br) {
    float t;
    refine = false;
    br = Bracket(0.0, 0.0, 0.0, 0.0, 0.0);
    if (flat_d >= 0.0) {
        t = march_plane(tf, tb, flat_d);
        tex = mix(tf, tb, t);
    } else {
        float t0, t1;
        if (!clip_to_range(tf.z, tb.z, range, t0, t1)) {
            tex = tf;
            return -1.0;
        }
        if (MAPPING_SMOOTH) {
            t = march_mapped(tf, tb, zf, zb, prism, tex);
        } else {
            t = march_range_bracket(tf, tb, t0, t1, refine, br);
            tex = mix(tf, tb, t);
        }
    }
    return t;
}

// march_tet_bracket() refined: the hit's t (−1: none) and texture point.
float march_tet(vec3 tf, vec3 tb, float flat_d, vec2 range, float zf, float zb, uint prism,
                out vec3 tex) {
    bool refine;
    Bracket br;
    float t = march_tet_bracket(tf, tb, flat_d, range, zf, zb, prism, tex, refine, br);
    if (refine) {
        t = refine_bracket(tf, tb, br);
        tex = mix(tf, tb, t);
    }
    return t;
}

// Per pixel the nearest hit so far, as the bits of its reverse-Z depth (non-negative floats
// order like their bits): a fragment whose front point lies behind it cannot win the depth
// test, so it skips its march. Speed only: a stale value (a hit not yet visible to this
// invocation) means less skipping, never a wrong pixel, since the value is always the depth
// of a hit that was really written.
// Off where the device lacks fragmentStoresAndAtomics (or to measure its effect).
layout(constant_id = SPEC_EARLY_OUT) const bool EARLY_OUT = true;
layout(set = 2, binding = 1, r32ui) uniform coherent uimage2D nearest_hit;

bool behind_nearest_hit(float front_depth) {
    return EARLY_OUT
        && front_depth < uintBitsToFloat(imageLoad(nearest_hit, ivec2(gl_FragCoord.xy)).x);
}

// The hit is never nearer than the front face. With reverse-Z (near = 1) "farther" is
// "less", so this is DESIGN's depth_greater in this project's depth convention. A shader
// drawn on back faces as well (slab.frag: its hit is nearer than a back face) defines
// RAYCAST_DEPTH_ANY and promises nothing.
#ifdef RAYCAST_DEPTH_ANY
layout(depth_any) out float gl_FragDepth;
#else
layout(depth_less) out float gl_FragDepth;
#endif

void write_hit(vec3 tex, float z, vec3 grad_u, vec3 grad_v, float sgn) {
    float depth = depth_from_view_z(z);
    gl_FragDepth = depth;
    if (EARLY_OUT) {
        imageAtomicMax(nearest_hit, ivec2(gl_FragCoord.xy), floatBitsToUint(depth));
    }
    write_surface(tex.xy, grad_u, grad_v, sgn);
}

#endif
