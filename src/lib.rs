//! tetradisp: per-pixel displacement mapping of triangle meshes with projected tetrahedra
//! (Hirche, Ehlert, Guthe, Doggett, GI 2004) on hand-written Vulkan.
//!
//! Module map, in the order data flows (DESIGN.md §2, §3):
//! - [`scene`]: meshes, generators, OBJ, height maps, colour textures, cameras, scene files
//!   and presets.
//! - [`shell`]: prisms extruded along the vertex normals, their tetrahedra in a consistent
//!   vertex order, tight bounds, the affine and smooth mappings and their hand-over.
//! - [`pt`]: the projected-tetrahedra classification and emission, and the cluster cull.
//! - [`layout`]: every CPU ↔ GPU data layout in one place, and the specialisation
//!   constants' table (`layout::spec`).
//! - [`gpu`]: instance and device, memory, frames in flight, staging, targets, pipelines,
//!   timing, traces and validation plumbing: Vulkan objects and their owners.
//! - [`render`]: the renderer core (`render::core`) and the draw methods, one file each with
//!   one table (`render::method::METHODS`); the frame loop; the plain mesh.
//! - [`reference`]: the exact CPU ray caster and the smooth reference, and error metrics.
//! - [`bench`]: sweeps, the perf tables, statistics, reports and plots.
//! - [`diagnose`]: the pixel probe, the soak and the stress suite.
//! - [`heatmap`], [`image_io`], [`input`], [`trace`]: heat-map images, PNG/PFM files,
//!   bounded reads of user-given files, Chrome traces.
//! - [`cli`]: the `tetradisp` command: one module per command, the flags' spellings.
#![deny(unsafe_op_in_unsafe_fn)]

/// `println!` that survives a closed stdout: `tetradisp … | head -1` must still write the
/// files it was asked for, so a broken pipe only ends the printing (Rust ignores SIGPIPE, and
/// `println!` would panic on EPIPE).
#[macro_export]
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

/// `print!` that survives a closed stdout (see [`say!`]).
#[macro_export]
macro_rules! say_inline {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($t)*);
    }};
}

pub mod bench;
pub mod cli;
pub mod diagnose;
pub mod error;
pub mod gpu;
pub mod heatmap;
pub mod image_io;
pub mod input;
pub mod layout;
pub mod pt;
pub mod reference;
pub mod render;
pub mod scene;
pub mod shell;
pub mod trace;
pub mod viewer;

pub use error::{Error, Result};
