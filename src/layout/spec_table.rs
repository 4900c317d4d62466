// The specialisation constants of every shader stage, in one table: the GLSL compile
// (src/build_support/shader_compile.rs) serves `#include "spec_constants.glsl"` from
// `spec_glsl()`, which defines `SPEC_<NAME>` as the constant's ID (`layout(constant_id =
// SPEC_SAMPLES)`); the pipelines name the IDs through `id::*`; tests/layout.rs reads the
// SpecId decorations of every stage back from the SPIR-V and compares them with this table.
// One ID, one meaning, in every stage. Plain Rust without dependencies: build.rs and
// `layout::spec` both `include!` this file.

/// The scalar type of a specialisation constant, as the SPIR-V declares it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpecKind {
    Bool,
    Int,
    Float,
}

/// One row of the table.
#[derive(Clone, Copy, Debug)]
pub struct SpecConstant {
    pub id: u32,
    /// The GLSL constant's name; the macro build.rs defines is `SPEC_<name>`.
    pub name: &'static str,
    pub kind: SpecKind,
    pub meaning: &'static str,
}

/// The IDs by name, for the Rust side of a pipeline.
#[allow(dead_code)]
pub mod id {
    pub const SAMPLES: u32 = 0;
    pub const EARLY_OUT: u32 = 1;
    pub const MAX_STEP: u32 = 2;
    pub const MAX_SAMPLES: u32 = 3;
    pub const INTERSECT_EXACT: u32 = 4;
    pub const REPEAT_U: u32 = 5;
    pub const REPEAT_V: u32 = 6;
    pub const BUMP: u32 = 7;
    pub const SHININESS_INT: u32 = 8;
    pub const MAPPING_SMOOTH: u32 = 9;
    pub const INSTRUMENT: u32 = 10;
    pub const PROBE_X: u32 = 11;
    pub const PROBE_Y: u32 = 12;
    pub const TERMINATE: u32 = 13;
    pub const SMOOTH_HANDOVER: u32 = 14;
    pub const COLOR_TEXTURE: u32 = 15;
    pub const DECOMPOSE_PASS: u32 = 16;
    pub const SECANT_STEPS: u32 = 17;
}

pub const SPEC_CONSTANTS: &[SpecConstant] = &[
    SpecConstant {
        id: id::SAMPLES,
        name: "SAMPLES",
        kind: SpecKind::Int,
        meaning: "ray samples N per fragment (N < 2 acts as 2); 0: adaptive or exact",
    },
    SpecConstant {
        id: id::EARLY_OUT,
        name: "EARLY_OUT",
        kind: SpecKind::Bool,
        meaning: "fragments behind the pixel's nearest hit so far skip their march",
    },
    SpecConstant {
        id: id::MAX_STEP,
        name: "MAX_STEP",
        kind: SpecKind::Float,
        meaning: "adaptive sampling: the longest step between samples, texels",
    },
    SpecConstant {
        id: id::MAX_SAMPLES,
        name: "MAX_SAMPLES",
        kind: SpecKind::Int,
        meaning: "adaptive sampling: the most samples per fragment",
    },
    SpecConstant {
        id: id::INTERSECT_EXACT,
        name: "INTERSECT_EXACT",
        kind: SpecKind::Bool,
        meaning: "the closed-form intersection per texel cell instead of samples",
    },
    SpecConstant {
        id: id::REPEAT_U,
        name: "REPEAT_U",
        kind: SpecKind::Bool,
        meaning: "the height map repeats in u (else clamps), for texel and cell indices",
    },
    SpecConstant {
        id: id::REPEAT_V,
        name: "REPEAT_V",
        kind: SpecKind::Bool,
        meaning: "the height map repeats in v (else clamps)",
    },
    SpecConstant {
        id: id::BUMP,
        name: "BUMP",
        kind: SpecKind::Bool,
        meaning: "bump-mapped normals from the map's gradients (off for a constant map)",
    },
    SpecConstant {
        id: id::SHININESS_INT,
        name: "SHININESS_INT",
        kind: SpecKind::Int,
        meaning: "Phong exponent when it is a small integer (repeated multiplies), else 0",
    },
    SpecConstant {
        id: id::MAPPING_SMOOTH,
        name: "MAPPING_SMOOTH",
        kind: SpecKind::Bool,
        meaning: "samples map through their prism's smooth shell instead of the affine map",
    },
    SpecConstant {
        id: id::INSTRUMENT,
        name: "INSTRUMENT",
        kind: SpecKind::Int,
        meaning: "instrumentation: 0 none, 1 heat map, 2 pixel probe",
    },
    SpecConstant {
        id: id::PROBE_X,
        name: "PROBE_X",
        kind: SpecKind::Int,
        meaning: "the probed pixel's x (INSTRUMENT 2)",
    },
    SpecConstant {
        id: id::PROBE_Y,
        name: "PROBE_Y",
        kind: SpecKind::Int,
        meaning: "the probed pixel's y (INSTRUMENT 2)",
    },
    SpecConstant {
        id: id::TERMINATE,
        name: "TERMINATE",
        kind: SpecKind::Bool,
        meaning: "a fragment that writes nothing terminates (else demotes: --no-terminate)",
    },
    SpecConstant {
        id: id::SMOOTH_HANDOVER,
        name: "SMOOTH_HANDOVER",
        kind: SpecKind::Bool,
        meaning: "smooth mapping: hand samples over to the neighbouring prism's correction",
    },
    SpecConstant {
        id: id::COLOR_TEXTURE,
        name: "COLOR_TEXTURE",
        kind: SpecKind::Bool,
        meaning: "resolve: a colour texture is bound and modulates the albedo",
    },
    SpecConstant {
        id: id::DECOMPOSE_PASS,
        name: "DECOMPOSE_PASS",
        kind: SpecKind::Int,
        meaning: "GPU decomposition: 0 projects the vertices, 1 classifies the tetrahedra",
    },
    SpecConstant {
        id: id::SECANT_STEPS,
        name: "SECANT_STEPS",
        kind: SpecKind::Int,
        meaning: "regula falsi steps inside the bracket of the first sign change (samples)",
    },
];

/// The name under which the GLSL includes the generated definitions.
#[allow(dead_code)]
pub const SPEC_INCLUDE: &str = "spec_constants.glsl";

/// The text of `spec_constants.glsl`: one `#define SPEC_<NAME> <id>` per row, each with its
/// meaning, behind an include guard.
#[allow(dead_code)]
pub fn spec_glsl() -> String {
    let mut s = String::from(
        "// Generated from src/layout/spec_table.rs by the GLSL compile: the specialisation\n\
         // constants' IDs, one meaning per ID in every stage.\n\
         #ifndef SPEC_CONSTANTS_GLSL\n#define SPEC_CONSTANTS_GLSL\n",
    );
    for c in SPEC_CONSTANTS {
        s.push_str(&format!("#define SPEC_{} {}  // {}\n", c.name, c.id, c.meaning));
    }
    s.push_str("#endif\n");
    s
}
