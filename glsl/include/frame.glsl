// Per-frame uniforms, shared by every renderer (set 0, binding 0).
// Mirrored in Rust by `layout::FrameUniforms` (src/layout/mod.rs); a test compares the
// offsets that glslang assigned (read back from the SPIR-V) with the Rust ones.
#ifndef FRAME_GLSL
#define FRAME_GLSL

layout(set = 0, binding = 0, std140) uniform FrameUniforms {
    mat4 view;          // world -> view
    mat4 proj;          // view -> clip, reverse-Z (near -> 1, far -> 0), y down
    mat4 view_proj;
    vec4 eye;           // xyz: camera position in world space
    vec4 light_dir;     // xyz: unit direction towards the light (world)
    vec4 light_color;   // rgb: light colour, a: ambient term
    vec4 material;      // x: diffuse, y: specular, z: shininess
    vec4 albedo;        // rgb: base colour where no colour texture is bound
    vec4 depth_params;  // x: near, y: far, z: viewport width, w: viewport height
    vec4 displacement;  // x: scale s, y: ray samples N, z: entry tolerance (height units),
                        // w: 1 when a colour texture is bound
    vec4 texture_uv;    // colour texture's own uv set: uv * xy + zw
    vec4 ray_origin;    // xyz: view ray direction (world) at framebuffer position (0, 0)
    vec4 ray_dx;        // xyz: its change per framebuffer unit in x
    vec4 ray_dy;        // xyz: and in y
} frame;

// Reverse-Z depth of a point at view depth z (distance along the view axis), the same
// mapping the projection matrix applies: d = near (far - z) / (z (far - near)).
float depth_from_view_z(float z) {
    float n = frame.depth_params.x;
    float f = frame.depth_params.y;
    return n * (f - z) / (z * (f - n));
}

// The view depth of reverse-Z depth `depth` (depth_from_view_z inverted).
float view_z_from_depth(float depth) {
    float n = frame.depth_params.x;
    float f = frame.depth_params.y;
    return n * f / (depth * (f - n) + n);
}

// Octahedral encoding of a unit vector into [-1, 1]² (the G-buffer's normal).
vec2 oct_encode(vec3 n) {
    n /= abs(n.x) + abs(n.y) + abs(n.z);
    vec2 e = n.xy;
    if (n.z < 0.0) {
        e = (1.0 - abs(n.yx)) * vec2(n.x >= 0.0 ? 1.0 : -1.0, n.y >= 0.0 ? 1.0 : -1.0);
    }
    return e;
}

vec3 oct_decode(vec2 e) {
    vec3 n = vec3(e, 1.0 - abs(e.x) - abs(e.y));
    if (n.z < 0.0) {
        n.xy = (1.0 - abs(n.yx)) * vec2(n.x >= 0.0 ? 1.0 : -1.0, n.y >= 0.0 ? 1.0 : -1.0);
    }
    return normalize(n);
}

// Direction of the view ray through framebuffer position `frag_coord`, scaled so that the
// point at view depth z is eye + z · d: a view-space point at depth z is
// z · (ndc.x / P00, ndc.y / P11, −1), and the view matrix is rigid, so its inverse rotation is
// the transpose.
// The CPU writes that affine map as three vectors (render::FrameView::uniforms), so a pixel's
// ray costs two multiply-adds per component.
vec3 ray_direction_world(vec2 frag_coord) {
    return frame.ray_origin.xyz + frag_coord.x * frame.ray_dx.xyz + frag_coord.y * frame.ray_dy.xyz;
}

#endif
