#version 460
// Parallax occlusion mapping (Tatarchuk 2006) as a baseline: the pixel's ray is taken into
// tangent space at the shell's top, (du, dv, dh) per unit of view depth from the interpolated
// frame (∇u, ∇v, N̂/s), and marched in linear steps down to the shell's bottom; the step
// count goes from pom_max at grazing to pom_min at normal incidence, then a secant step or
// bisections refine the bracket. The tangent frame is the base surface's, constant along the
// ray: no silhouettes, and wrong where the surface curves under the ray — what the coverage
// and depth errors against the references measure.
#extension GL_EXT_terminate_invocation : require
#extension GL_EXT_demote_to_helper_invocation : require
#include "baseline.glsl"
#include "surface.glsl"
// The heat map's counts (INSTRUMENT 1): a fragment per invocation, a sample per height read
// (each a bilinear fetch of 4 texels, as the ray cast's), so pom's work sits in the same
// table as the ray cast's. Folded away at INSTRUMENT 0.
#include "instrument.glsl"

layout(location = 0) in vec3 v_tex_top;
layout(location = 1) in float v_h_bottom;
layout(location = 2) in vec3 v_normal;
layout(location = 3) in vec3 v_grad_u;
layout(location = 4) in vec3 v_grad_v;
layout(location = 5) in float v_sign;

// The hit lies below the top it enters at: farther, "less" under reverse-Z.
layout(depth_less) out float gl_FragDepth;

void main() {
    // The point at view depth z on this pixel's ray is eye + z·d.
    vec3 d = ray_direction_world(gl_FragCoord.xy);
    float z0 = 1.0 / gl_FragCoord.w;
    instrument_begin(0u, 0u, vec4(0.0), vec4(0.0));
    vec3 n = normalize(v_normal);
    vec3 dtex = vec3(dot(d, v_grad_u), dot(d, v_grad_v), dot(d, n) / frame.displacement.x);
    // Only rays going down through the shell (the top seen from above).
    if (!(dtex.z < 0.0)) {
        instrument_end(0u, -1.0, 0.0);
        END_FRAGMENT();
    }
    float dz = (v_h_bottom - v_tex_top.z) / dtex.z;
    vec3 t0 = v_tex_top;
    vec3 t1 = v_tex_top + dtex * dz;
    float cos_view = abs(dot(normalize(d), n));
    int steps = max(2, int(mix(float(push.pom_max), float(push.pom_min), cos_view)));
    // f = h − D: positive above the surface.
    float f_prev = t0.z - height_at(t0.xy);
    instrument_sample(0.0, f_prev);
    float t_hit = -1.0;
    float t_prev = 0.0;
    // The bracketing step's ends and differences; refined after the loop, not in its hit
    // branch, which llvmpipe runs (masked, the bisection's texture samples included) at
    // every step whether a lane takes it or not.
    bool bracketed = false;
    float t_next = 0.0;
    float f_next = 0.0;
    if (f_prev <= 0.0) {
        t_hit = 0.0;
    } else {
        for (int i = 1; i <= steps; ++i) {
            float t = float(i) / float(steps);
            vec3 p = mix(t0, t1, t);
            float f = p.z - height_at(p.xy);
            instrument_sample(t, f);
            if (f <= 0.0) {
                bracketed = true;
                t_next = t;
                f_next = f;
                break;
            }
            t_prev = t;
            f_prev = f;
        }
    }
    if (bracketed) {
        if (push.pom_refine == 0) {
            t_hit = t_prev + (t_next - t_prev) * f_prev / (f_prev - f_next);
        } else {
            float lo = t_prev, hi = t_next;
            for (int k = 0; k < push.pom_refine; ++k) {
                float mid = 0.5 * (lo + hi);
                vec3 q = mix(t0, t1, mid);
                float fq = q.z - height_at(q.xy);
                instrument_sample(mid, fq);
                if (fq <= 0.0) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            t_hit = 0.5 * (lo + hi);
        }
    }
    // D ≥ h_bottom everywhere (tight bounds), so the last step always brackets a hit; a miss
    // is only a degenerate frame.
    if (t_hit < 0.0) {
        instrument_end(0u, -1.0, 0.0);
        END_FRAGMENT();
    }
    vec3 tex = mix(t0, t1, t_hit);
    gl_FragDepth = depth_from_view_z(z0 + t_hit * dz);
    instrument_end(PROBE_HIT, t_hit, gl_FragDepth);
    write_surface(tex.xy, v_grad_u, v_grad_v, v_sign);
}
