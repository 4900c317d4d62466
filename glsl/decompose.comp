#version 460
// The projected-tetrahedra decomposition on the GPU (--mode tetra-gpu): the same predicate,
// degenerate cases and front/back attributes as src/pt/classify.rs, operation for operation
// (`precise` forbids contractions into FMAs, f64 where the CPU uses f64), so the triangles
// are the CPU's bit for bit; only their order differs (slots are taken with atomics).
// DECOMPOSE_PASS 0 projects the shell's vertices, DECOMPOSE_PASS 1 classifies and emits one
// tetrahedron per invocation. Mirrored in Rust by `render::method::tetra_gpu`.
layout(local_size_x = 64) in;
#include "spec_constants.glsl"  // SPEC_* IDs, generated from src/layout/spec_table.rs
layout(constant_id = SPEC_DECOMPOSE_PASS) const int DECOMPOSE_PASS = 0;

struct ShellVertex {
    vec4 position;     // xyz, 1
    vec4 tex;          // (u, v, h), 0
    vec4 grad_u_sign;  // ∇u, sign
    vec4 grad_v;       // ∇v, 0
};
struct Tet {
    uvec4 vertices;
    uvec4 meta;        // x: flat (f32 bits), y: tetrahedron id, z: near-table index
};
struct NearVertex {
    vec3 position;
    uint tet;
};

layout(set = 0, binding = 0, std430) readonly buffer ShellVertices { ShellVertex verts[]; };
layout(set = 0, binding = 1, std430) readonly buffer Tets { Tet tets[]; };
layout(set = 0, binding = 2, std430) buffer Clip { vec4 clip[]; };
layout(set = 0, binding = 3, std430) writeonly buffer OutVertices { float out_v[]; };
layout(set = 0, binding = 4, std430) writeonly buffer OutIndices { uint out_i[]; };
layout(set = 0, binding = 5, std430) writeonly buffer OutNear { NearVertex out_near[]; };
// 0..4: VkDrawIndexedIndirectCommand, 5..8: VkDrawIndirectCommand (near path),
// 9: vertices written, 10..13: class 1, class 2, near, culled.
layout(set = 0, binding = 6, std430) buffer Counters { uint counters[]; };

layout(push_constant) uniform Push {
    mat4 view_proj;
    float near;
    float far;
    uint count;   // vertices (DECOMPOSE_PASS 0) or tetrahedra (DECOMPOSE_PASS 1)
    uint pad;
} pc;

const uvec3 FACES[4] = uvec3[4](uvec3(1, 2, 3), uvec3(0, 3, 2), uvec3(0, 1, 3), uvec3(0, 2, 1));
const uint PT_WORDS = 26u;

double orient(vec2 a, vec2 b, vec2 c) {
    precise double bx = double(b.x) - double(a.x);
    precise double by = double(b.y) - double(a.y);
    precise double cx = double(c.x) - double(a.x);
    precise double cy = double(c.y) - double(a.y);
    precise double r = bx * cy - by * cx;
    return r;
}

// Signed projected area (×2) of a face, evaluated on its vertices sorted by shell index and
// sign-corrected by the permutation's parity (pt::classify::face_area).
double face_area(uvec3 ids, vec2 p0, vec2 p1, vec2 p2) {
    uint o[3] = uint[3](0u, 1u, 2u);
    uint id[3] = uint[3](ids.x, ids.y, ids.z);
    bool odd = false;
    const uvec2 pairs[3] = uvec2[3](uvec2(0, 1), uvec2(1, 2), uvec2(0, 1));
    for (int s = 0; s < 3; ++s) {
        uint i = pairs[s].x, j = pairs[s].y;
        if (id[o[i]] > id[o[j]]) {
            uint t = o[i];
            o[i] = o[j];
            o[j] = t;
            odd = !odd;
        }
    }
    vec2 p[3] = vec2[3](p0, p1, p2);
    precise double a = orient(p[o[0]], p[o[1]], p[o[2]]);
    return odd ? -a : a;
}

struct Point {
    vec4 clip;
    vec3 tex;
    vec3 grad_u;
    vec3 grad_v;
    float sign;
};

Point vertex_point(uint k) {
    ShellVertex v = verts[k];
    return Point(clip[k], v.tex.xyz, v.grad_u_sign.xyz, v.grad_v.xyz, v.grad_u_sign.w);
}

// combine() of two or three points with weights (the first point's sign unless a later
// weight is strictly larger, as the CPU's running maximum).
Point combine3(Point a, Point b, Point c, vec3 w, int n) {
    Point p = Point(vec4(0.0), vec3(0.0), vec3(0.0), vec3(0.0), a.sign);
    float best = -1.0;
    for (int i = 0; i < n; ++i) {
        Point q = i == 0 ? a : (i == 1 ? b : c);
        float wi = w[i];
        precise vec4 pc_ = p.clip + q.clip * wi;
        precise vec3 pt = p.tex + q.tex * wi;
        precise vec3 pu = p.grad_u + q.grad_u * wi;
        precise vec3 pv = p.grad_v + q.grad_v * wi;
        p.clip = pc_;
        p.tex = pt;
        p.grad_u = pu;
        p.grad_v = pv;
        if (wi > best) {
            best = wi;
            p.sign = q.sign;
        }
    }
    return p;
}

void write_vertex(uint slot, Point front, Point back, float flat_d, uint id) {
    uint o = slot * PT_WORDS;
    out_v[o + 0u] = front.clip.x;
    out_v[o + 1u] = front.clip.y;
    out_v[o + 2u] = front.clip.z;
    out_v[o + 3u] = front.clip.w;
    out_v[o + 4u] = front.tex.x;
    out_v[o + 5u] = front.tex.y;
    out_v[o + 6u] = front.tex.z;
    out_v[o + 7u] = back.clip.w;
    out_v[o + 8u] = back.tex.x;
    out_v[o + 9u] = back.tex.y;
    out_v[o + 10u] = back.tex.z;
    out_v[o + 11u] = front.sign;
    out_v[o + 12u] = front.grad_u.x;
    out_v[o + 13u] = front.grad_u.y;
    out_v[o + 14u] = front.grad_u.z;
    out_v[o + 15u] = front.grad_v.x;
    out_v[o + 16u] = front.grad_v.y;
    out_v[o + 17u] = front.grad_v.z;
    out_v[o + 18u] = flat_d;
    out_v[o + 19u] = uintBitsToFloat(id);
    out_v[o + 20u] = back.grad_u.x;
    out_v[o + 21u] = back.grad_u.y;
    out_v[o + 22u] = back.grad_u.z;
    out_v[o + 23u] = back.grad_v.x;
    out_v[o + 24u] = back.grad_v.y;
    out_v[o + 25u] = back.grad_v.z;
}

float to_3d(double s, float wa, float wb) {
    precise double den = (1.0lf - s) * double(wb) + s * double(wa);
    if (den > 0.0lf) {
        precise double t = s * double(wa) / den;
        return float(clamp(t, 0.0lf, 1.0lf));
    }
    return float(s);
}

void project() {
    uint k = gl_GlobalInvocationID.x;
    if (k >= pc.count) {
        return;
    }
    vec3 p = verts[k].position.xyz;
    // glam's Mat4 × Vec4: ((c0·x + c1·y) + c2·z) + c3·w, w = 1.
    precise vec4 c = pc.view_proj[0] * p.x;
    c = c + pc.view_proj[1] * p.y;
    c = c + pc.view_proj[2] * p.z;
    c = c + pc.view_proj[3];
    clip[k] = c;
}

void classify_and_emit() {
    uint ti = gl_GlobalInvocationID.x;
    if (ti >= pc.count) {
        return;
    }
    Tet t = tets[ti];
    uint tv[4] = uint[4](t.vertices.x, t.vertices.y, t.vertices.z, t.vertices.w);
    vec4 c[4] = vec4[4](clip[tv[0]], clip[tv[1]], clip[tv[2]], clip[tv[3]]);
    bool ax = true, bx = true, ay = true, by = true, an = true, af = true, any_near = false;
    for (int i = 0; i < 4; ++i) {
        ax = ax && c[i].x > c[i].w;
        bx = bx && c[i].x < -c[i].w;
        ay = ay && c[i].y > c[i].w;
        by = by && c[i].y < -c[i].w;
        an = an && c[i].w < pc.near;
        af = af && c[i].w > pc.far;
        any_near = any_near || !(c[i].w >= pc.near);
    }
    if (ax || bx || ay || by || an || af) {
        atomicAdd(counters[13], 1u);
        return;
    }
    if (any_near) {
        atomicAdd(counters[12], 1u);
        uint base = atomicAdd(counters[5], 12u);
        for (int f = 0; f < 4; ++f) {
            for (int k = 0; k < 3; ++k) {
                uint v = tv[FACES[f][k]];
                out_near[base + uint(3 * f + k)] = NearVertex(verts[v].position.xyz, t.meta.z);
            }
        }
        return;
    }
    vec2 p[4];
    for (int i = 0; i < 4; ++i) {
        p[i] = vec2(c[i].x / c[i].w, c[i].y / c[i].w);
    }
    bool front[4];
    int fronts = 0;
    for (int m = 0; m < 4; ++m) {
        uvec3 f = FACES[m];
        front[m] = face_area(uvec3(tv[f.x], tv[f.y], tv[f.z]), p[f.x], p[f.y], p[f.z]) < 0.0lf;
        fronts += front[m] ? 1 : 0;
    }
    if (fronts == 0 || fronts == 4) {
        atomicAdd(counters[13], 1u);
        return;
    }
    Point pts[4] = Point[4](vertex_point(tv[0]), vertex_point(tv[1]), vertex_point(tv[2]), vertex_point(tv[3]));
    float flat_d = uintBitsToFloat(t.meta.x);
    uint id = t.meta.y;
    if (fronts == 1 || fronts == 3) {
        atomicAdd(counters[10], 1u);
        bool odd = fronts == 1;
        int m = 0;
        for (int q = 3; q >= 0; --q) {
            if (front[q] == odd) {
                m = q;
            }
        }
        uint i = uint(m);
        uvec3 f = FACES[m];
        uint j = f.x, k = f.y, l = f.z;
        precise double total = orient(p[j], p[k], p[l]);
        precise double lam0 = orient(p[i], p[k], p[l]);
        precise double lam1 = orient(p[j], p[i], p[l]);
        precise double lam2 = orient(p[j], p[k], p[i]);
        if (abs(total) > 0.0lf) {
            lam0 = max(lam0 / total, 0.0lf);
            lam1 = max(lam1 / total, 0.0lf);
            lam2 = max(lam2 / total, 0.0lf);
        } else {
            lam0 = 1.0lf;
            lam1 = 0.0lf;
            lam2 = 0.0lf;
        }
        precise double b0 = lam0 / double(pts[j].clip.w);
        precise double b1 = lam1 / double(pts[k].clip.w);
        precise double b2 = lam2 / double(pts[l].clip.w);
        precise double sum = (b0 + b1) + b2;
        if (sum > 0.0lf) {
            b0 = b0 / sum;
            b1 = b1 / sum;
            b2 = b2 / sum;
        } else {
            b0 = 1.0lf;
            b1 = 0.0lf;
            b2 = 0.0lf;
        }
        Point on_face = combine3(pts[j], pts[k], pts[l], vec3(float(b0), float(b1), float(b2)), 3);
        uint base = atomicAdd(counters[9], 4u);
        uint ib = atomicAdd(counters[0], 9u);
        write_vertex(base + 0u, pts[j], pts[j], flat_d, id);
        write_vertex(base + 1u, pts[k], pts[k], flat_d, id);
        write_vertex(base + 2u, pts[l], pts[l], flat_d, id);
        if (fronts == 1) {
            write_vertex(base + 3u, on_face, pts[i], flat_d, id);
        } else {
            write_vertex(base + 3u, pts[i], on_face, flat_d, id);
        }
        uint idx[9] = uint[9](0u, 1u, 3u, 1u, 2u, 3u, 2u, 0u, 3u);
        for (int q = 0; q < 9; ++q) {
            out_i[ib + uint(q)] = base + idx[q];
        }
    } else {
        atomicAdd(counters[11], 1u);
        uint bk[2], fr[2];
        int nb = 0, nf = 0;
        for (int m = 0; m < 4; ++m) {
            if (front[m]) {
                bk[nb++] = uint(m);
            } else {
                fr[nf++] = uint(m);
            }
        }
        uint a = fr[0], b = fr[1], cc = bk[0], d = bk[1];
        vec2 eab = p[b] - p[a];
        vec2 ecd = p[d] - p[cc];
        vec2 eac = p[cc] - p[a];
        precise double den = double(eab.x) * double(ecd.y) - double(eab.y) * double(ecd.x);
        precise double s = 0.5lf, r = 0.5lf;
        if (den != 0.0lf) {
            precise double n1 = double(eac.x) * double(ecd.y) - double(eac.y) * double(ecd.x);
            precise double n2 = double(eac.x) * double(eab.y) - double(eac.y) * double(eab.x);
            s = clamp(n1 / den, 0.0lf, 1.0lf);
            r = clamp(n2 / den, 0.0lf, 1.0lf);
        }
        float ta = to_3d(s, pts[a].clip.w, pts[b].clip.w);
        float tc = to_3d(r, pts[cc].clip.w, pts[d].clip.w);
        Point fp = combine3(pts[a], pts[b], pts[a], vec3(1.0 - ta, ta, 0.0), 2);
        Point kp = combine3(pts[cc], pts[d], pts[cc], vec3(1.0 - tc, tc, 0.0), 2);
        uint base = atomicAdd(counters[9], 5u);
        uint ib = atomicAdd(counters[0], 12u);
        write_vertex(base + 0u, pts[a], pts[a], flat_d, id);
        write_vertex(base + 1u, pts[cc], pts[cc], flat_d, id);
        write_vertex(base + 2u, pts[b], pts[b], flat_d, id);
        write_vertex(base + 3u, pts[d], pts[d], flat_d, id);
        write_vertex(base + 4u, fp, kp, flat_d, id);
        uint idx[12] = uint[12](0u, 1u, 4u, 1u, 2u, 4u, 2u, 3u, 4u, 3u, 0u, 4u);
        for (int q = 0; q < 12; ++q) {
            out_i[ib + uint(q)] = base + idx[q];
        }
    }
}

void main() {
    if (DECOMPOSE_PASS == 0) {
        project();
    } else {
        classify_and_emit();
    }
}
