//! Embedded SPIR-V, compiled from `glsl/` by build.rs (one constant per shader file). The
//! Rust mirrors of the shaders' data live in `crate::layout`.

mod spv {
    include!(concat!(env!("OUT_DIR"), "/shaders.rs"));
}
pub use spv::*;

/// The FORWARD_SHADING build of the stage whose SPIR-V is `spirv` (one of [`FORWARD`]'s),
/// None for a stage that writes no hit through glsl/include/surface.glsl. Compared by
/// content: a `const` slice's address is not guaranteed to be one across uses. Called when a
/// pipeline is built, not per frame.
pub fn forward_twin(spirv: &[u8]) -> Option<&'static [u8]> {
    FORWARD
        .iter()
        .find(|(_, deferred, _)| *deferred == spirv)
        .map(|(_, _, forward)| *forward)
}
