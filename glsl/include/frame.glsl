// Per-frame uniforms, shared by every renderer (set 0, binding 0).
// Mirrored in Rust by `gpu::shaders::FrameUniforms`; a test compares the offsets that glslang
// assigned (read back from the SPIR-V) with the Rust ones.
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
} frame;

// Reverse-Z depth of a point at view depth z (distance along the view axis), the same
// mapping the projection matrix applies: d = near (far - z) / (z (far - near)).
float depth_from_view_z(float z) {
    float n = frame.depth_params.x;
    float f = frame.depth_params.y;
    return n * (f - z) / (z * (f - n));
}

#endif
