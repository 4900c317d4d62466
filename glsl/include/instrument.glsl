// Instruments: one specialisation of the ray cast that counts (INSTRUMENT 1: heat map, per
// pixel fragment invocations, samples, cell-pyramid fetches and hits) or records (INSTRUMENT 2:
// the probe, every fragment on pixel (PROBE_X, PROBE_Y) with each sample's h − D) what its
// fragments did.
// INSTRUMENT 0, the default, folds all of it away at pipeline creation.
// Mirrored in Rust by `render::core::instrument` (layouts and flags).
#ifndef INSTRUMENT_GLSL
#define INSTRUMENT_GLSL

#include "spec_constants.glsl"  // SPEC_* IDs, generated from src/layout/spec_table.rs
layout(constant_id = SPEC_INSTRUMENT) const int INSTRUMENT = 0;
layout(constant_id = SPEC_PROBE_X) const int PROBE_X = -1;
layout(constant_id = SPEC_PROBE_Y) const int PROBE_Y = -1;

// Probe buffer: word 0 counts the fragments that reached the probe (also past the last
// record kept), records of PROBE_RECORD_WORDS words start at word PROBE_HEADER_WORDS.
const uint PROBE_HEADER_WORDS = 4u;
const uint PROBE_RECORD_WORDS = 144u;
const uint PROBE_MAX_RECORDS = 256u;
const uint PROBE_MAX_SAMPLES = 64u;
// Record flags.
const uint PROBE_EARLY_OUT = 1u;   // skipped: behind the pixel's nearest hit so far
const uint PROBE_HIT = 2u;
const uint PROBE_FLAT = 4u;        // the analytic plane path (flat map over the tetrahedron)
const uint PROBE_SMOOTH = 8u;
const uint PROBE_NEAR = 16u;       // the near-plane path
const uint PROBE_EXACT = 32u;      // samples are the cells whose root was solved
const uint PROBE_OUTSIDE = 64u;    // near path: the ray misses the tetrahedron

layout(set = 2, binding = 3, std430) buffer InstrumentBuffer {
    uint instrument[];
};

int g_probe_slot = -1;
uint g_samples = 0u;
uint g_pyramid_fetches = 0u;

uint instrument_pixel() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    return uint(p.y) * uint(frame.depth_params.z) + uint(p.x);
}

uint probe_word(uint k) {
    return PROBE_HEADER_WORDS + uint(g_probe_slot) * PROBE_RECORD_WORDS + k;
}

// A fragment begins: tetrahedron id, the path's flags, front and back (u, v, h, view z).
void instrument_begin(uint tet, uint flags, vec4 front, vec4 back) {
    if (INSTRUMENT == 1) {
        atomicAdd(instrument[instrument_pixel()], 1u);
    } else if (INSTRUMENT == 2 && ivec2(gl_FragCoord.xy) == ivec2(PROBE_X, PROBE_Y)) {
        // A helper invocation here changes nothing: its atomics and stores have no effect
        // (and llvmpipe lacks gl_HelperInvocation under Vulkan 1.3's demote semantics).
        uint slot = atomicAdd(instrument[0], 1u);
        if (slot < PROBE_MAX_RECORDS) {
            g_probe_slot = int(slot);
            instrument[probe_word(0u)] = tet;
            instrument[probe_word(1u)] = flags;
            for (uint k = 0u; k < 4u; ++k) {
                instrument[probe_word(4u + k)] = floatBitsToUint(front[k]);
                instrument[probe_word(8u + k)] = floatBitsToUint(back[k]);
            }
            instrument[probe_word(13u)] = floatBitsToUint(gl_FragCoord.z);
        }
    }
}

// One sample of the march: its t on the segment and f = side · (h − D) (≤ 0: crossed).
void instrument_sample(float t, float f) {
    if (INSTRUMENT == 2 && g_probe_slot >= 0 && g_samples < PROBE_MAX_SAMPLES) {
        instrument[probe_word(16u + 2u * g_samples)] = floatBitsToUint(t);
        instrument[probe_word(17u + 2u * g_samples)] = floatBitsToUint(f);
    }
    g_samples += 1u;
}

// One fetch of a cell-pyramid node (the exact walk's, the slab's air skip): a texel read
// that is no height sample.
void instrument_pyramid_fetch() {
    g_pyramid_fetches += 1u;
}

// The fragment ends: flags added, the hit's t (−1: miss) and the depth written (0 if none).
void instrument_end(uint flags, float t, float depth) {
    if (INSTRUMENT == 1) {
        uint n = uint(frame.depth_params.z) * uint(frame.depth_params.w);
        atomicAdd(instrument[n + instrument_pixel()], g_samples);
        atomicAdd(instrument[2u * n + instrument_pixel()], g_pyramid_fetches);
        // The fragments that wrote a hit: more than one a pixel is shading overdraw, which
        // the deferred resolve avoids and shading in the ray cast pays.
        if (t >= 0.0) {
            atomicAdd(instrument[3u * n + instrument_pixel()], 1u);
        }
    } else if (INSTRUMENT == 2 && g_probe_slot >= 0) {
        instrument[probe_word(1u)] |= flags;
        instrument[probe_word(2u)] = g_samples;
        instrument[probe_word(3u)] = floatBitsToUint(t);
        instrument[probe_word(12u)] = floatBitsToUint(depth);
    }
}

#endif
