// Per-tetrahedron table of the near-plane path and the traversal (set 2). Mirrored by
// `layout::TetData` (src/layout/mod.rs).
#ifndef TET_GLSL
#define TET_GLSL

struct TetData {
    vec4 planes[4];     // outward face planes: dot(n, x) = w
    vec4 tex_rows[3];   // world -> (u, v, h), rows of a 3x4 affine map
    vec4 bary_rows[3];  // world -> barycentrics of vertices 0..2
    vec4 grad_u[4];     // per vertex: grad u (xyz), sign (w)
    vec4 grad_v[4];     // per vertex: grad v (xyz)
    uvec4 meta;         // x: the tetrahedron's prism (smooth mapping), y: its id, z: its
                        // constant height (f32 bits, -1 where the map is not flat over it)
};

layout(set = 2, binding = 0, std430) readonly buffer TetTable {
    TetData tets[];
};

// The affine map whose rows are r0..r2 (3×4: world → (u, v, h), or → barycentrics) at world
// point x: the rows' dot products with (x, 1).
vec3 apply_rows(vec4 r0, vec4 r1, vec4 r2, vec3 x) {
    return vec3(dot(r0, vec4(x, 1.0)), dot(r1, vec4(x, 1.0)), dot(r2, vec4(x, 1.0)));
}

// The tetrahedron's texture point (u, v, h) at world point x.
vec3 tet_tex(TetData td, vec3 x) {
    return apply_rows(td.tex_rows[0], td.tex_rows[1], td.tex_rows[2], x);
}

// The view ray eye + z·d against a face plane dot(n, x) = w: den = n·d, num = w − n·eye, so
// that the ray meets the plane at z = num / den; den < 0: it enters across the face (the
// normals point outward), den > 0: it leaves.
void ray_plane(vec4 plane, vec3 eye, vec3 d, out float den, out float num) {
    den = dot(plane.xyz, d);
    num = plane.w - dot(plane.xyz, eye);
}

// The shading frame at world point x in the tetrahedron: ∇u and ∇v interpolated from its
// vertices' by the barycentrics of x, and the sign (vertex 0's).
void tet_frame(TetData td, vec3 x, out vec3 grad_u, out vec3 grad_v, out float sgn) {
    vec3 b = apply_rows(td.bary_rows[0], td.bary_rows[1], td.bary_rows[2], x);
    vec4 w = vec4(b, 1.0 - b.x - b.y - b.z);
    grad_u = w.x * td.grad_u[0].xyz + w.y * td.grad_u[1].xyz + w.z * td.grad_u[2].xyz + w.w * td.grad_u[3].xyz;
    grad_v = w.x * td.grad_v[0].xyz + w.y * td.grad_v[1].xyz + w.z * td.grad_v[2].xyz + w.w * td.grad_v[3].xyz;
    sgn = td.grad_u[0].w;
}

#endif
