// The projected tetrahedra's vertex stage, in two builds: glsl/tetra.vert (the affine
// mapping) and glsl/tetra_smooth.vert (SMOOTH_VARYINGS: the smooth mapping's prism and
// hand-over records as flat outputs). Without them the affine frame skips 21 flat vec4 per
// vertex that llvmpipe sets up and copies per fragment whether or not they are read:
// crater 500², N = 4, draw 29–34 → 23–25 ms (three alternating runs of each build).
// Projected-tetrahedron triangles. gl_Position is the front point, so the rasteriser's own
// perspective-correct interpolation is exactly right for the front plane's attributes. The
// back plane's attributes a_b are passed as (a_b · w_f/w_b, w_f/w_b): interpolated with the
// front's weights λ_i/w_f,i and divided in the fragment shader, that is
// Σ λ_i a_b,i / w_b,i ÷ Σ λ_i / w_b,i — perspective-correct for the back plane, the same
// result as DESIGN §1's noperspective (a/w, 1/w) pair.
// Why not noperspective: lavapipe (Mesa 22.3) interpolates noperspective attributes wrongly
// on triangles its clipper cuts at the viewport edge; the closed-sphere test then shows
// pinholes in the image corners. Smooth attributes clip correctly everywhere.
#include "frame.glsl"
#include "prism.glsl"

layout(location = 0) in vec4 in_clip;
layout(location = 1) in vec4 in_front_tex_back_w;
layout(location = 2) in vec4 in_back_tex_sign;
layout(location = 3) in vec3 in_grad_u;
layout(location = 4) in vec3 in_grad_v;
layout(location = 5) in float in_flat;
layout(location = 6) in uint in_tetrahedron;
layout(location = 7) in vec3 in_grad_u_back;
layout(location = 8) in vec3 in_grad_v_back;

layout(location = 0) out vec4 v_front;  // (u, v, h) of the front point, 1
layout(location = 1) out vec4 v_back;   // (u, v, h, 1) of the back point · w_front / w_back
layout(location = 2) out vec3 v_grad_u;
layout(location = 3) out vec3 v_grad_v;
layout(location = 4) out float v_sign;
layout(location = 5) flat out float v_flat;  // the tetrahedron's constant D, or −1
layout(location = 6) flat out uint v_tetrahedron;  // its index in the shell (prism = index / 3)
// SMOOTH_VARYINGS (glsl/tetra_smooth.vert): the smooth mapping's prism record, read once per vertex instead of once per fragment: the
// fragments of a triangle share it, and on llvmpipe a table read per fragment is a gather per
// lane. That halved what the smooth mapping adds to the affine frame. The inverse Jacobian
// stays per fragment (tetra.frag): interpolated from the vertices it was 5–15 % faster still,
// but 20–50× less accurate on the coarse sphere and cylinder of tests/smooth_mapping.rs.
#ifdef SMOOTH_VARYINGS
layout(location = 7) flat out vec4 v_prism[9];
// The hand-over's three records of the prism (smooth.glsl, handover_edge), for the same reason.
layout(location = 16) flat out vec4 v_handover[12];
#endif
// The prism's height range for the clip of the segment (prism.glsl), per vertex likewise.
layout(location = 28) flat out vec2 v_range;
// The back point's frame · w_front / w_back, interpolated as v_back is (the fragment divides
// by v_back.w): with the front point's, the frame at the hit (tetra_frag.glsl).
layout(location = 29) out vec3 v_grad_u_back;
layout(location = 30) out vec3 v_grad_v_back;

void main() {
    gl_Position = in_clip;
    v_front = vec4(in_front_tex_back_w.xyz, 1.0);
    float back_scale = in_clip.w / in_front_tex_back_w.w;
    v_back = vec4(in_back_tex_sign.xyz, 1.0) * back_scale;
    v_grad_u_back = in_grad_u_back * back_scale;
    v_grad_v_back = in_grad_v_back * back_scale;
    v_grad_u = in_grad_u;
    v_grad_v = in_grad_v;
    v_sign = in_back_tex_sign.w;
    v_flat = in_flat;
    v_tetrahedron = in_tetrahedron;
    // flat −2 marks the ceiling's synthetic layer (src/render/method/ceiling.rs): no prism.
    v_range = in_flat <= -2.0 ? vec2(-3.0e38, 3.0e38)
                              : prism_height_range(in_tetrahedron / 3u, frame.displacement.z);
#ifdef SMOOTH_VARYINGS
    if (MAPPING_SMOOTH) {
        // Three tetrahedra per prism, in order (shell::split_prisms).
        PrismData P = load_prism(in_tetrahedron / 3u);
        v_prism = vec4[9](P.p2, P.e0, P.e1, P.n2, P.f0, P.f1, P.uv, P.uv_e1, P.uv_inv);
    } else {
        v_prism = vec4[9](vec4(0.0), vec4(0.0), vec4(0.0), vec4(0.0), vec4(0.0), vec4(0.0),
                          vec4(0.0), vec4(0.0), vec4(0.0));
    }
    if (MAPPING_SMOOTH && SMOOTH_HANDOVER) {
        uint first = in_tetrahedron / 3u * 3u;
        for (int k = 0; k < 3; ++k) {
            HandoverEdge e = load_handover_edge(first + uint(k));
            v_handover[4 * k] = e.g0;
            v_handover[4 * k + 1] = e.g1;
            v_handover[4 * k + 2] = e.g2;
            v_handover[4 * k + 3] = e.g3;
        }
    } else {
        for (int i = 0; i < 12; ++i) {
            v_handover[i] = vec4(0.0);
        }
    }
#endif
}
