#version 460
// The shell of a flat base as one cell (--mode slab, src/shell/slab.rs): every prism shares
// one affine world → texture map, so the shell's ray cast is the ray's one segment through
// the map's box [u0, u1] × [v0, v1] × [h_lo, h_hi], found in closed form (three slab tests
// in texture space), then marched with the same sampling rule as every tetrahedral segment.
// No walk, no tetrahedron. Under `auto` and the exact rule drawn on the box's back faces
// (one fragment per pixel), the segment starts where the ray enters the box, or at the near
// plane: the air above the relief is passed by the air skip below (`auto`) or the exact
// walk's pyramid, not sampled. Under the paper's fixed N, whose N samples span the whole
// segment, drawn from outside on the shell's boundary faces that face the eye: the segment
// starts at the face, where the ray enters the tight shell, at the top of the relief
// beneath it (the start pom takes, with the silhouettes pom lacks); a ray that leaves the
// shell and enters it again has a fragment at each entry, and the depth test keeps the
// nearest hit (src/render/method/slab.rs).
#extension GL_EXT_terminate_invocation : require
#extension GL_EXT_demote_to_helper_invocation : require
// The hit lies behind a front face and before a back face: no depth promise.
#define RAYCAST_DEPTH_ANY
#include "raycast.glsl"
#include "tet.glsl"  // apply_rows

layout(location = 0) flat in uint v_tet;

// The cell, constant over the draw (`layout::SlabPush`): push constants, uniform data rather
// than a per-fragment texel fetch (a little cheaper on llvmpipe: 417.1 against 421.4 JIT
// instructions per invocation with the cell in a texel table, docs/performance.md).
layout(push_constant, std430) uniform SlabPush {
    vec4 tex_rows[3];    // world → (u, v, h), rows of a 3×4 affine map
    vec4 uv_rect;        // (u0, v0, u1, v1)
    vec4 grad_u_sign;    // xyz: ∇u, w: the frame's sign
    vec4 grad_v;         // xyz: ∇v
    vec2 h_range;        // the heights a hit can have, before the entry tolerance widens them
    float node_slack;    // the air skip's slack (air_skip below), height units
    uint air_skip;       // 0: march from the entry (--no-height-clip)
} cell;

// A long segment is marched in pieces of at most MAX_SAMPLES samples, so that `auto` keeps
// its bound of MAX_STEP texels a step (one segment through the whole map is hundreds of
// texels long at a grazing view); 64 pieces cover 4,000 steps, more than a 2,048² map's
// diagonal at one texel a step.
const int MAX_PIECES = 64;

// The air skip's nodes are about NODE_SAMPLES steps of the march across (2 and 4 were
// slower on half-donut, docs/performance.md).
const float NODE_SAMPLES = 8.0;

// The t in [0, 1] of the segment ta → tb from which on the ray can meet the relief, > 1
// where it cannot: the ray is walked through the nodes of one level of the cell pyramid
// (about NODE_SAMPLES steps of `step_cells` texels across) while its height misses the
// node's (min, max), widened by the entry tolerance, the margin of widened_height_range and
// the slack (cell.node_slack, argued at render::method::slab::NODE_SLACK). Up to there
// f = σ(h − D) keeps the entry's sign, beyond the tolerance, so the march from there takes
// the samples the whole march would have from its last one before. Only the stretch before
// the first node the ray can meet: node tests inside the march cost llvmpipe more than the
// samples they save.
float air_skip(vec3 ta, vec3 tb, float step_cells) {
    ivec2 size = textureSize(height_only, 0);
    ivec2 cells = textureSize(cell_pyramid, 0);
    // A map too wide for the pyramid has a 1×1 stand-in that never skips (CoreResources).
    if (cells.x < size.x || cells.y < size.y) {
        return 0.0;
    }
    float tol = frame.displacement.z;
    ivec2 offset = ivec2(REPEAT_U ? 0 : 1, REPEAT_V ? 0 : 1);
    vec2 a = ta.xy * vec2(size) - 0.5 + vec2(offset);
    vec2 dxy = (tb.xy - ta.xy) * vec2(size);
    int top = textureQueryLevels(cell_pyramid) - 1;
    int level = min(top, findMSB(max(1, int(NODE_SAMPLES * step_cells))));
    int nodes_max = int((abs(dxy.x) + abs(dxy.y)) / float(1 << level)) + 3;
    ivec2 k = clamp_cell(ivec2(floor(a)), size);
    float t = 0.0;
    for (int j = 0; j < nodes_max; ++j) {
        ivec2 lo = (k >> level) << level;  // >> of a signed int extends the sign: floor
        ivec2 hi = lo + (1 << level);
        float tx = exit_t(a.x, dxy.x, lo.x, hi.x, size.x, REPEAT_U);
        float ty = exit_t(a.y, dxy.y, lo.y, hi.y, size.y, REPEAT_V);
        float t1 = clamp(min(tx, ty), t, 1.0);
        vec2 mm = node_range(k, level, cells);
        vec2 range = widened_height_range(mm.x - cell.node_slack, mm.y + cell.node_slack, tol);
        float c0, c1;
        if (clip_to_range(ta.z, tb.z, range, c0, c1) && max(c0, t) <= min(c1, t1)) {
            return max(c0, t);
        }
        if (t1 >= 1.0) {
            return 2.0;
        }
        k = next_cell(lo, hi, tx, ty, a, dxy, t1, size);
        t = t1;
    }
    // The bound reached (rounding): everything before t was skipped rightly.
    return t;
}

void main() {
    vec3 eye = frame.eye.xyz;
    vec3 d = ray_direction_world(gl_FragCoord.xy);   // a point at view depth z is eye + z d
    instrument_begin(v_tet, 0u, vec4(0.0), vec4(0.0));
    vec4 r0 = cell.tex_rows[0], r1 = cell.tex_rows[1], r2 = cell.tex_rows[2];
    vec2 range = widened_height_range(cell.h_range.x, cell.h_range.y, frame.displacement.z);
    vec4 rect = cell.uv_rect;
    // Along the ray the map is affine: texture point te + z·dtex at view depth z.
    vec3 te = apply_rows(r0, r1, r2, eye);
    vec3 dtex = vec3(dot(r0.xyz, d), dot(r1.xyz, d), dot(r2.xyz, d));
    vec3 lo = vec3(rect.xy, range.x);
    vec3 hi = vec3(rect.zw, range.y);
    float z_in = frame.depth_params.x;
    float z_out = 3.0e38;
    bool parallel_outside = false;
    for (int a = 0; a < 3; ++a) {
        if (dtex[a] != 0.0) {
            float za = (lo[a] - te[a]) / dtex[a];
            float zb = (hi[a] - te[a]) / dtex[a];
            z_in = max(z_in, min(za, zb));
            z_out = min(z_out, max(za, zb));
        } else if (te[a] < lo[a] || te[a] > hi[a]) {
            parallel_outside = true;
        }
    }
    if (gl_FrontFacing) {
        z_in = max(z_in, view_z_from_depth(gl_FragCoord.z));
    }
    if (parallel_outside || !(z_out > z_in)) {
        instrument_end(0u, -1.0, 0.0);
        END_FRAGMENT();
    }
    int pieces = 1;
    float t_air = 0.0;
    if (!INTERSECT_EXACT) {
        vec2 duv = (z_out - z_in) * dtex.xy;
        float texels = length(duv * vec2(textureSize(height_map, 0)));
        if (SAMPLES == 0) {
            int steps = int(ceil(texels / MAX_STEP));
            pieces = clamp((steps + MAX_SAMPLES - 2) / (MAX_SAMPLES - 1), 1, MAX_PIECES);
        }
        // Under `auto` only: the paper's fixed N takes at most N samples a fragment, and the
        // walk cost about what it saved there (half-donut at N = 8, 320²: 7.78 → 4.17
        // samples a covered pixel, draw 3.58 → 4.08 and 3.43 → 3.54 ms, docs/performance.md).
        if (SAMPLES == 0 && cell.air_skip != 0u) {
            t_air = air_skip(fma(vec3(z_in), dtex, te), fma(vec3(z_out), dtex, te), MAX_STEP);
            if (t_air > 1.0) {
                instrument_end(0u, -1.0, 0.0);
                END_FRAGMENT();
            }
        }
    }
    // The hit's piece (view depths zf → zb, texture points pf → pb) and its t there; the
    // bracket is refined after the loop, once (llvmpipe would run the secant steps, masked,
    // in every piece where some lane of the group hit).
    float t = -1.0;
    float zf = 0.0, zb = 0.0;
    vec3 pf = vec3(0.0), pb = vec3(0.0);
    bool refine = false;
    Bracket br;
    for (int k = 0; k < pieces; ++k) {
        // Each piece's ends by one expression, so that neighbours share theirs bit for bit.
        float z0 = mix(z_in, z_out, float(k) / float(pieces));
        float z1 = k + 1 == pieces ? z_out : mix(z_in, z_out, float(k + 1) / float(pieces));
        vec3 a = fma(vec3(z0), dtex, te);
        vec3 b = fma(vec3(z1), dtex, te);
        bool r;
        Bracket bk;
        // The pieces before the air's end take no sample; the one it ends in, those from its
        // grid sample at or before that end on.
        float t_lo = clamp(t_air * float(pieces) - float(k), 0.0, 1.0);
        if (t_lo >= 1.0) {
            continue;
        }
        float tk = march_range_bracket(a, b, t_lo, 1.0, r, bk);
        if (tk >= 0.0) {
            t = tk;
            zf = z0;
            zb = z1;
            pf = a;
            pb = b;
            refine = r;
            br = bk;
            break;
        }
    }
    if (t < 0.0) {
        instrument_end(0u, -1.0, 0.0);
        END_FRAGMENT();
    }
    if (refine) {
        t = refine_bracket(pf, pb, br);
    }
    vec3 tex = mix(pf, pb, t);
    float z = mix(zf, zb, t);
    float depth = depth_from_view_z(z);
    instrument_end(PROBE_HIT, t, depth);
    gl_FragDepth = depth;
    // The cell's frame is constant: the base's one frame. No early-out record either
    // (write_hit's): a pixel's later fragments, from a re-entry, are few.
    write_surface(tex.xy, cell.grad_u_sign.xyz, cell.grad_v.xyz, cell.grad_u_sign.w);
}
