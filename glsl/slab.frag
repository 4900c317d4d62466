#version 460
// The shell of a flat base as one cell (--mode slab, src/shell/slab.rs): every prism shares
// one affine world → texture map, so the shell's ray cast is the ray's one segment through
// the map's box [u0, u1] × [v0, v1] × [h_lo, h_hi], found in closed form (three slab tests
// in texture space), then marched with the same sampling rule as every tetrahedral segment.
// No walk, no tetrahedron. Drawn on the shell's boundary faces that face the eye, the
// segment starts at the face: where the ray enters the tight shell, at the top of the
// relief beneath it (the start pom takes, with the silhouettes pom lacks); a ray that
// leaves the shell and enters it again has a fragment at each entry, and the depth test
// keeps the nearest hit. With the near plane in the box, drawn on the box's back faces
// instead (one per pixel), the segment starts at the near plane.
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
} cell;

// A long segment is marched in pieces of at most MAX_SAMPLES samples, so that `auto` keeps
// its bound of MAX_STEP texels a step (one segment through the whole map is hundreds of
// texels long at a grazing view); 64 pieces cover 4,000 steps, more than a 2,048² map's
// diagonal at one texel a step.
const int MAX_PIECES = 64;

// The view depth of reverse-Z depth `depth` (depth_from_view_z inverted).
float view_z_from_depth(float depth) {
    float n = frame.depth_params.x;
    float f = frame.depth_params.y;
    return n * f / (depth * (f - n) + n);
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
    if (SAMPLES == 0 && !INTERSECT_EXACT) {
        vec2 duv = (z_out - z_in) * dtex.xy;
        float texels = length(duv * vec2(textureSize(height_map, 0)));
        int steps = int(ceil(texels / MAX_STEP));
        pieces = clamp((steps + MAX_SAMPLES - 2) / (MAX_SAMPLES - 1), 1, MAX_PIECES);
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
        float tk = march_range_bracket(a, b, 0.0, 1.0, r, bk);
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
    write_gbuffer(tex.xy, cell.grad_u_sign.xyz, cell.grad_v.xyz, cell.grad_u_sign.w);
}
