//! tetradisp: per-pixel displacement mapping of triangle meshes with projected tetrahedra
//! (Hirche, Ehlert, Guthe, Doggett, GI 2004) on hand-written Vulkan.

pub mod bench;
pub mod gpu;
pub mod image_io;
pub mod pt;
pub mod reference;
pub mod render;
pub mod scene;
pub mod shell;
