// Per-tetrahedron table of the near-plane path (set 2). Mirrored by `gpu::shaders::TetData`.
#ifndef TET_GLSL
#define TET_GLSL

struct TetData {
    vec4 planes[4];     // outward face planes: dot(n, x) = w
    vec4 tex_rows[3];   // world -> (u, v, h), rows of a 3x4 affine map
    vec4 bary_rows[3];  // world -> barycentrics of vertices 0..2
    vec4 grad_u[4];     // per vertex: grad u (xyz), sign (w)
    vec4 grad_v[4];     // per vertex: grad v (xyz)
    uvec4 meta;         // x: the tetrahedron's prism (smooth mapping)
};

layout(set = 2, binding = 0, std430) readonly buffer TetTable {
    TetData tets[];
};

#endif
