//! tetradisp: per-pixel displacement mapping of triangle meshes with projected tetrahedra
//! (Hirche, Ehlert, Guthe, Doggett, GI 2004) on hand-written Vulkan.
#![deny(unsafe_op_in_unsafe_fn)]

pub mod bench;
pub mod cli;
pub mod error;
pub mod gpu;
pub mod heatmap;
pub mod image_io;
pub mod layout;
pub mod pt;
pub mod reference;
pub mod render;
pub mod scene;
pub mod shell;
pub mod trace;

pub use error::{Error, Result};
