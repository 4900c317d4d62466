// The exact intersection (--intersect exact): the segment tf → tb is walked through the height
// map's bilinear cells, skipping every node of the cell min–max pyramid whose range the
// segment's height range misses (maximum mipmaps, Tevs et al. 2008), and inside a cell the
// first root of h − D is solved in closed form: along the ray D is a quadratic in t, h linear.
// The CPU exact reference (src/reference/exact/mod.rs, affine_root_in_tet) does the same math
// in f64.
// Texels are fetched, not filtered: the sampler's 8-bit bilinear weights would be an error of
// their own. Cell conventions: src/scene/cell_pyramid.rs.
// Included by raycast.glsl after the height samplers.
#ifndef EXACT_GLSL
#define EXACT_GLSL

#include "spec_constants.glsl"  // SPEC_* IDs, generated from src/layout/spec_table.rs
layout(constant_id = SPEC_INTERSECT_EXACT) const bool INTERSECT_EXACT = false;
// The map's address modes, as the sampler's (clamp otherwise).
layout(constant_id = SPEC_REPEAT_U) const bool REPEAT_U = false;
layout(constant_id = SPEC_REPEAT_V) const bool REPEAT_V = false;

// (min, max) of the four texels of each cell; level k: over 2^k × 2^k cells.
layout(set = 1, binding = 3) uniform sampler2D cell_pyramid;

const float EXACT_NONE = 3.0e38;
// Slack of the skip test: h along the segment is rounded to a few ulps of values ≤ ~1 (the
// node ranges are exact texel values), so a node that misses by more cannot hold a root.
const float EXACT_SKIP_SLACK = 4e-6;

// i mod n for any i (GLSL's % is undefined for negative operands).
int wrap_index(int i, int n) {
    if (i < 0) {
        i += n * ((n - 1 - i) / n);
    }
    return i % n;
}

float cell_texel(ivec2 ij, ivec2 size) {
    ij.x = REPEAT_U ? wrap_index(ij.x, size.x) : clamp(ij.x, 0, size.x - 1);
    ij.y = REPEAT_V ? wrap_index(ij.y, size.y) : clamp(ij.y, 0, size.y - 1);
    return texelFetch(height_only, ij, 0).r;
}

// A clamped axis has cells 0..=W (the first and last reach to infinity); a repeating one any.
ivec2 clamp_cell(ivec2 k, ivec2 size) {
    return ivec2(REPEAT_U ? k.x : clamp(k.x, 0, size.x), REPEAT_V ? k.y : clamp(k.y, 0, size.y));
}

// Segment parameter where the ray (a + d t along one axis) leaves the node [lo, hi).
float exit_t(float a, float d, int lo, int hi, int n, bool repeat) {
    if (d > 0.0) {
        return !repeat && hi > n ? EXACT_NONE : (float(hi) - a) / d;
    }
    if (d < 0.0) {
        return !repeat && lo <= 0 ? EXACT_NONE : (float(lo) - a) / d;
    }
    return EXACT_NONE;
}

// (min, max) of the level-`level` node that holds cell k (wrapped on a repeating axis);
// `cells`: level 0's size.
vec2 node_range(ivec2 k, int level, ivec2 cells) {
    ivec2 node = k >> level;  // >> of a signed int extends the sign: floor
    ivec2 nodes = max(cells >> level, ivec2(1));
    node = ivec2(REPEAT_U ? wrap_index(node.x, nodes.x) : node.x,
                 REPEAT_V ? wrap_index(node.y, nodes.y) : node.y);
    instrument_pyramid_fetch();
    return texelFetch(cell_pyramid, node, level).rg;
}

// The cell where the ray a + dxy·t goes on after leaving the node [lo, hi) at t1, through
// its x face where tx ≤ ty, else its y face (exit_t's parameters).
ivec2 next_cell(ivec2 lo, ivec2 hi, float tx, float ty, vec2 a, vec2 dxy, float t1,
                ivec2 size) {
    ivec2 k;
    if (tx <= ty) {
        k.x = dxy.x > 0.0 ? hi.x : lo.x - 1;
        k.y = clamp(int(floor(a.y + dxy.y * t1)), lo.y, hi.y - 1);
    } else {
        k.y = dxy.y > 0.0 ? hi.y : lo.y - 1;
        k.x = clamp(int(floor(a.x + dxy.x * t1)), lo.x, hi.x - 1);
    }
    return clamp_cell(k, size);
}

// The four texels of cell k: (c00, c10, c01, c11).
vec4 cell_texels(ivec2 k, ivec2 size, ivec2 offset) {
    ivec2 ij = k - offset;
    return vec4(cell_texel(ij, size), cell_texel(ij + ivec2(1, 0), size),
                cell_texel(ij + ivec2(0, 1), size), cell_texel(ij + ivec2(1, 1), size));
}

// The bilinear patch of cell k at position p within it.
float cell_height(vec4 c, vec2 p) {
    return c.x + (c.y - c.x) * p.x + (c.z - c.x) * p.y + (c.x - c.y - c.z + c.w) * p.x * p.y;
}

// First t in [t0, t1] where g = side·(h − D) ≤ 0 inside cell k, or −1. With p the position
// within the cell at t0 and τ = t − t0, the bilinear patch along the ray is
// D(τ) = d0 + d1 τ + d2 τ², so g(τ) = qc + qb τ + qa τ².
float cell_root(ivec2 k, float t0, float t1, vec2 a, vec2 dxy, float h0, float dh, float side,
                ivec2 size, ivec2 offset) {
    vec4 c = cell_texels(k, size, offset);
    vec2 p = a + dxy * t0 - vec2(k);
    float ea = c.y - c.x;
    float eb = c.z - c.x;
    float ec = c.x - c.y - c.z + c.w;
    float d0 = cell_height(c, p);
    float d1 = ea * dxy.x + eb * dxy.y + ec * (p.x * dxy.y + p.y * dxy.x);
    float d2 = ec * dxy.x * dxy.y;
    float qc = side * (h0 + dh * t0 - d0);
    if (qc <= 0.0) {
        return t0;
    }
    float qb = side * (dh - d1);
    float qa = -side * d2;
    float best = EXACT_NONE;
    if (qa == 0.0) {
        if (qb < 0.0) {
            best = -qc / qb;
        }
    } else {
        float disc = qb * qb - 4.0 * qa * qc;
        if (disc >= 0.0) {
            // The two roots without cancellation: q / qa and qc / q.
            float q = -0.5 * (qb + (qb >= 0.0 ? 1.0 : -1.0) * sqrt(disc));
            float r1 = q / qa;
            float r2 = q != 0.0 ? qc / q : EXACT_NONE;
            best = min(r1 > 0.0 ? r1 : EXACT_NONE, r2 > 0.0 ? r2 : EXACT_NONE);
        }
    }
    return best <= t1 - t0 ? t0 + best : -1.0;
}

// Parameter t in [0, 1] of the first hit on tf → tb (texture space), or −1: the rule of
// march() (two-sided, entry tolerance) with the exact root instead of samples.
float march_exact(vec3 tf, vec3 tb) {
    float sigma = frame.displacement.x < 0.0 ? -1.0 : 1.0;
    ivec2 size = textureSize(height_only, 0);
    ivec2 offset = ivec2(REPEAT_U ? 0 : 1, REPEAT_V ? 0 : 1);
    int top = textureQueryLevels(cell_pyramid) - 1;
    // Node counts per level from level 0's size: llvmpipe's textureSize with a lod that
    // differs between the lanes of a SIMD group returned one lane's answer for all (holes
    // on repeating maps, where the count wraps the node index).
    ivec2 cells = textureSize(cell_pyramid, 0);
    // Cell space: cell k spans [k, k + 1) on both axes.
    vec2 a = tf.xy * vec2(size) - 0.5 + vec2(offset);
    vec2 dxy = (tb.xy - tf.xy) * vec2(size);
    float h0 = tf.z;
    float dh = tb.z - tf.z;
    ivec2 k = clamp_cell(ivec2(floor(a)), size);

    // The entry rule of march(): on or just below the surface is a hit at the entry; deeper
    // down the ray starts inside the solid and looks for the way out.
    float f0 = sigma * (h0 - cell_height(cell_texels(k, size, offset), a - vec2(k)));
    if (f0 <= 0.0 && f0 >= -frame.displacement.z) {
        return 0.0;
    }
    float side = f0 > 0.0 ? sigma : -sigma;

    // Start at the level whose nodes are about the segment's length: most segments cross a
    // few cells, and descending from the top would cost a step per level for nothing.
    float span = max(abs(dxy.x), abs(dxy.y));
    int level = min(top, span <= 1.0 ? 0 : findMSB(int(ceil(span)) - 1) + 1);
    float t = 0.0;
    // Each step moves to a new node or down a level: a bound that no real segment reaches.
    int steps = 4 * (size.x + size.y) + 16 * (top + 1) + 64;
    for (int i = 0; i < steps; ++i) {
        ivec2 lo = (k >> level) << level;  // >> of a signed int extends the sign: floor
        ivec2 hi = lo + (1 << level);
        float tx = exit_t(a.x, dxy.x, lo.x, hi.x, size.x, REPEAT_U);
        float ty = exit_t(a.y, dxy.y, lo.y, hi.y, size.y, REPEAT_V);
        float t1 = clamp(min(tx, ty), t, 1.0);
        vec2 range = node_range(k, level, cells);
        float ha = h0 + dh * t;
        float hb = h0 + dh * t1;
        bool may_hit = max(ha, hb) >= range.x - EXACT_SKIP_SLACK
                    && min(ha, hb) <= range.y + EXACT_SKIP_SLACK;
        if (may_hit && level > 0) {
            --level;
        } else {
            if (may_hit) {
                float r = cell_root(k, t, t1, a, dxy, h0, dh, side, size, offset);
                // The probe's "sample" here is a cell whose root was solved: (its entry t,
                // the root's t or −1).
                instrument_sample(t, r);
                if (r >= 0.0) {
                    return r;
                }
            }
            if (t1 >= 1.0) {
                return -1.0;
            }
            ivec2 prev = k;
            k = next_cell(lo, hi, tx, ty, a, dxy, t1, size);
            t = t1;
            // Up a level when the step left the parent node as well.
            if (level < top && (k >> (level + 1)) != (prev >> (level + 1))) {
                ++level;
            }
        }
    }
    return -1.0;
}

#endif
