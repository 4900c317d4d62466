//! Embedded SPIR-V, compiled from `glsl/` by build.rs (one constant per shader file). The
//! Rust mirrors of the shaders' data live in `crate::layout`.

mod spv {
    include!(concat!(env!("OUT_DIR"), "/shaders.rs"));
}
pub use spv::*;
