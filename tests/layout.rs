//! Host ↔ GPU layouts: the Rust tables in `tetradisp::layout` against the decorations glslang
//! wrote into the SPIR-V (struct Offsets, vertex input Locations and types, descriptor
//! DescriptorSet/Binding and kind). No tolerance: layouts are equal or wrong.

use ash::vk;
use bytemuck::{Pod, Zeroable};
use tetradisp::gpu::shaders::*;
use tetradisp::gpu::spirv::Module;
use tetradisp::layout::*;

fn module(spirv: &[u8]) -> Module {
    Module::parse(spirv).expect("valid SPIR-V")
}

fn check_struct(spirv: &[u8], name: &str, members: &[(&str, usize)]) -> Result<usize, String> {
    let found = module(spirv)
        .struct_offsets(name)
        .ok_or(format!("no struct {name}"))?;
    if found.is_empty() {
        return Err(format!("{name} has no member offsets"));
    }
    for (member, offset) in &found {
        let rust = members
            .iter()
            .find(|(m, _)| m == member)
            .ok_or(format!("{name}.{member} has no Rust mirror"))?;
        if *offset as usize != rust.1 {
            return Err(format!("{name}.{member}: SPIR-V {offset}, Rust {}", rust.1));
        }
    }
    Ok(found.len())
}

#[test]
fn uniform_and_storage_structs_match_the_rust_mirrors() {
    for (shader, spirv) in [
        ("mesh.vert", MESH_VERT),
        ("tetra.frag", TETRA_FRAG),
        ("tetra_smooth.frag", TETRA_SMOOTH_FRAG),
        ("tetra_near.vert", TETRA_NEAR_VERT),
        ("tetra_near.frag", TETRA_NEAR_FRAG),
        ("resolve.frag", RESOLVE_FRAG),
        ("wire.vert", WIRE_VERT),
    ] {
        let n = check_struct(spirv, "FrameUniforms", FRAME_UNIFORMS_MEMBERS)
            .unwrap_or_else(|e| panic!("{shader}: {e}"));
        assert!(n >= 3, "{shader}: only {n} FrameUniforms members seen");
    }
    for (name, members) in [
        ("ShellVertex", DECOMPOSE_VERTEX_MEMBERS),
        ("Tet", DECOMPOSE_TET_MEMBERS),
        ("Push", DECOMPOSE_PUSH_MEMBERS),
    ] {
        let n = check_struct(DECOMPOSE_COMP, name, members)
            .unwrap_or_else(|e| panic!("decompose.comp: {e}"));
        assert_eq!(
            n,
            members.len(),
            "decompose.comp: every {name} member is declared"
        );
    }
}

/// Every input the vertex shader reads is fed by an attribute of the same location, with as
/// many components of the same scalar kind, lying inside the Rust vertex struct; and every
/// Rust attribute feeds an input.
fn check_vertex<V: VertexLayout>(spirv: &[u8]) -> Result<(), String> {
    let inputs = module(spirv).inputs();
    if inputs.is_empty() {
        return Err("no vertex inputs".into());
    }
    for i in &inputs {
        let a = V::ATTRIBUTES
            .iter()
            .find(|a| a.location == i.location)
            .ok_or(format!("input location {} has no attribute", i.location))?;
        let shape = format_shape(a.format).ok_or(format!("format {:?}", a.format))?;
        if shape != (i.components, i.kind) {
            return Err(format!(
                "location {}: attribute {shape:?}, shader {:?}",
                i.location,
                (i.components, i.kind)
            ));
        }
        let end = a.offset + format_bytes(a.format).unwrap_or(0);
        if end as usize > std::mem::size_of::<V>() {
            return Err(format!("location {} reads past the vertex", i.location));
        }
    }
    for a in V::ATTRIBUTES {
        if !inputs.iter().any(|i| i.location == a.location) {
            return Err(format!(
                "attribute at location {} feeds no input",
                a.location
            ));
        }
    }
    Ok(())
}

#[test]
fn vertex_streams_match_the_shader_inputs() {
    check_vertex::<MeshVertex>(MESH_VERT).unwrap();
    check_vertex::<PtVertex>(TETRA_VERT).unwrap();
    check_vertex::<PtVertex>(TETRA_SMOOTH_VERT).unwrap();
    check_vertex::<NearVertex>(TETRA_NEAR_VERT).unwrap();
    check_vertex::<WireVertex>(WIRE_VERT).unwrap();
    check_vertex::<BaseVertex>(TESS_VERT).unwrap();
    check_vertex::<BaseVertex>(POM_VERT).unwrap();
    check_vertex::<PrismVertex>(PRISM_VERT).unwrap();
}

/// The baselines' push constants: every stage that declares the block (the optimiser keeps
/// the member offsets of a block it uses) agrees with the Rust mirror.
#[test]
fn baseline_push_constants_match_the_rust_mirror() {
    for (shader, spirv) in [("tess.tesc", TESS_TESC), ("pom.frag", POM_FRAG)] {
        let n = check_struct(spirv, "BaselinePush", BASELINE_PUSH_MEMBERS)
            .unwrap_or_else(|e| panic!("{shader}: {e}"));
        assert_eq!(n, BASELINE_PUSH_MEMBERS.len(), "{shader}: every member");
    }
}

/// The slab's push constants (its one cell) agree with the Rust mirror, member by member,
/// and the block fits the 128 bytes every device offers.
#[test]
fn slab_push_constants_match_the_rust_mirror() {
    let n = check_struct(SLAB_FRAG, "SlabPush", SLAB_PUSH_MEMBERS).unwrap();
    assert_eq!(n, SLAB_PUSH_MEMBERS.len(), "every member");
    assert!(std::mem::size_of::<SlabPush>() <= 128);
}

/// Every descriptor a shader declares is in the Rust set layout the pipeline is built with,
/// with the same descriptor type and a stage mask that includes the shader's stage.
fn check_resources(
    spirv: &[u8],
    stage: vk::ShaderStageFlags,
    sets: &[&[SetBinding]],
) -> Result<(), String> {
    // A shader may declare fewer resources than its pipeline layout has (the optimiser drops
    // unreferenced ones, e.g. tetra.vert reads no uniforms); what it declares must match.
    let resources = module(spirv).resources();
    for r in &resources {
        let set = sets
            .get(r.set as usize)
            .ok_or(format!("set {} is not in the pipeline layout", r.set))?;
        let b = set
            .iter()
            .find(|b| b.binding == r.binding)
            .ok_or(format!("set {} binding {} not declared", r.set, r.binding))?;
        if b.ty != r.ty || !b.stages.contains(stage) {
            return Err(format!(
                "set {} binding {}: Rust {:?} {:?}, shader {:?}",
                r.set, r.binding, b.ty, b.stages, r.ty
            ));
        }
    }
    Ok(())
}

#[test]
fn descriptor_bindings_match_the_set_layouts() {
    let v = vk::ShaderStageFlags::VERTEX;
    let f = vk::ShaderStageFlags::FRAGMENT;
    type Case<'a> = (
        &'a str,
        &'a [u8],
        vk::ShaderStageFlags,
        &'a [&'a [SetBinding]],
    );
    let tc = vk::ShaderStageFlags::TESSELLATION_CONTROL;
    let te = vk::ShaderStageFlags::TESSELLATION_EVALUATION;
    let raycast_sets: &[&[SetBinding]] = &[FRAME_SET, TEXTURE_SET, RAYCAST_SET];
    let cases: [Case; 21] = [
        ("tess.vert", TESS_VERT, v, raycast_sets),
        ("tess.tesc", TESS_TESC, tc, raycast_sets),
        ("tess.tese", TESS_TESE, te, raycast_sets),
        ("tess.frag", TESS_FRAG, f, raycast_sets),
        ("pom.vert", POM_VERT, v, raycast_sets),
        ("pom.frag", POM_FRAG, f, raycast_sets),
        ("prism.vert", PRISM_VERT, v, raycast_sets),
        ("prism.frag", PRISM_FRAG, f, raycast_sets),
        (
            "traverse.frag",
            TRAVERSE_FRAG,
            f,
            &[FRAME_SET, TEXTURE_SET, RAYCAST_SET],
        ),
        ("slab.frag", SLAB_FRAG, f, raycast_sets),
        (
            "decompose.comp",
            DECOMPOSE_COMP,
            vk::ShaderStageFlags::COMPUTE,
            &[DECOMPOSE_SET],
        ),
        ("mesh.vert", MESH_VERT, v, &[FRAME_SET]),
        ("mesh.frag", MESH_FRAG, f, &[FRAME_SET]),
        ("tetra.vert", TETRA_VERT, v, raycast_sets),
        (
            "tetra.frag",
            TETRA_FRAG,
            f,
            &[FRAME_SET, TEXTURE_SET, RAYCAST_SET],
        ),
        ("tetra_smooth.vert", TETRA_SMOOTH_VERT, v, raycast_sets),
        (
            "tetra_smooth.frag",
            TETRA_SMOOTH_FRAG,
            f,
            &[FRAME_SET, TEXTURE_SET, RAYCAST_SET],
        ),
        (
            "tetra_near.vert",
            TETRA_NEAR_VERT,
            v,
            &[FRAME_SET, TEXTURE_SET, RAYCAST_SET],
        ),
        (
            "tetra_near.frag",
            TETRA_NEAR_FRAG,
            f,
            &[FRAME_SET, TEXTURE_SET, RAYCAST_SET],
        ),
        (
            "resolve.frag",
            RESOLVE_FRAG,
            f,
            &[FRAME_SET, TEXTURE_SET, GBUFFER_SET],
        ),
        ("wire.vert", WIRE_VERT, v, &[FRAME_SET]),
    ];
    for (shader, spirv, stage, sets) in cases {
        check_resources(spirv, stage, sets).unwrap_or_else(|e| panic!("{shader}: {e}"));
    }
    // The reader sees all three kinds the project uses.
    let kinds: Vec<vk::DescriptorType> = module(TETRA_NEAR_FRAG)
        .resources()
        .iter()
        .map(|r| r.ty)
        .collect();
    for k in [
        vk::DescriptorType::UNIFORM_BUFFER,
        vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
        vk::DescriptorType::STORAGE_BUFFER,
    ] {
        assert!(
            kinds.contains(&k),
            "{k:?} not seen in tetra_near.frag: {kinds:?}"
        );
    }
}

/// A PtVertex table with grad_u declared as a vec4.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct WrongPtVertex(PtVertex);

impl VertexLayout for WrongPtVertex {
    const ATTRIBUTES: &'static [Attribute] = &[
        Attribute {
            location: 0,
            format: vk::Format::R32G32B32A32_SFLOAT,
            offset: 0,
        },
        Attribute {
            location: 1,
            format: vk::Format::R32G32B32A32_SFLOAT,
            offset: 16,
        },
        Attribute {
            location: 2,
            format: vk::Format::R32G32B32A32_SFLOAT,
            offset: 32,
        },
        Attribute {
            location: 3,
            format: vk::Format::R32G32B32A32_SFLOAT,
            offset: 48,
        },
        Attribute {
            location: 4,
            format: vk::Format::R32G32B32_SFLOAT,
            offset: 60,
        },
    ];
}

/// Negative controls: each check fails on a deliberately wrong Rust side.
#[test]
fn layout_checks_see_a_mismatch() {
    let shifted: Vec<(&str, usize)> = FRAME_UNIFORMS_MEMBERS
        .iter()
        .map(|&(m, o)| (m, if m == "eye" { o + 4 } else { o }))
        .collect();
    assert!(check_struct(MESH_VERT, "FrameUniforms", &shifted).is_err());
    assert!(check_vertex::<WrongPtVertex>(TETRA_VERT).is_err());
    assert!(check_vertex::<NearVertex>(TETRA_VERT).is_err());
    assert!(check_resources(
        TETRA_NEAR_FRAG,
        vk::ShaderStageFlags::FRAGMENT,
        &[FRAME_SET, TEXTURE_SET, GBUFFER_SET]
    )
    .is_err());
}

/// Every specialisation constant `spirv` declares against the one table
/// (`layout::spec::SPEC_CONSTANTS`): its SpecId has a row, and the row's type is the one the
/// SPIR-V declares. Returns the IDs it declares.
fn check_spec_constants(name: &str, spirv: &[u8]) -> Result<Vec<u32>, String> {
    let declared = module(spirv).spec_constants();
    for &(id, kind) in &declared {
        let row = spec::by_id(id).ok_or_else(|| format!("{name}: SpecId {id} has no row"))?;
        if row.kind != kind {
            return Err(format!(
                "{name}: SpecId {id} is {kind:?} in the SPIR-V, {:?} ({}) in the table",
                row.kind, row.name
            ));
        }
    }
    Ok(declared.iter().map(|(id, _)| *id).collect())
}

/// One ID, one meaning, in every stage: each stage's SpecId decorations agree with the table,
/// and every row of the table is declared by some stage (no stale row).
#[test]
fn specialisation_constants_match_the_table_in_every_stage() {
    let mut used = std::collections::BTreeSet::new();
    for (name, spirv) in ALL {
        used.extend(check_spec_constants(name, spirv).unwrap());
    }
    // The forward-shading builds declare the shading's constants besides the ray cast's.
    for (name, _, forward) in FORWARD {
        let ids = check_spec_constants(name, forward).unwrap();
        assert!(
            ids.contains(&spec::id::SHININESS_INT),
            "{name} (FORWARD_SHADING)"
        );
    }
    for row in spec::SPEC_CONSTANTS {
        assert!(
            used.contains(&row.id),
            "no stage declares {} (SpecId {})",
            row.name,
            row.id
        );
    }
    // The two that once shared ID 0 with SAMPLES: each stage now names its own.
    assert!(check_spec_constants("resolve.frag", RESOLVE_FRAG)
        .unwrap()
        .contains(&spec::id::COLOR_TEXTURE));
    assert!(check_spec_constants("decompose.comp", DECOMPOSE_COMP)
        .unwrap()
        .contains(&spec::id::DECOMPOSE_PASS));
}

/// Negative control: the same SPIR-V with one SpecId literal rewritten fails the check, both
/// to an ID of another type (SAMPLES, an int, given BUMP's ID, a bool) and to an ID the
/// table lacks.
#[test]
fn specialisation_check_sees_a_wrong_id() {
    let words: Vec<u32> = TETRA_FRAG
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    // OpDecorate (71) <target> SpecId (1) <literal>: four words.
    let at = (5..words.len())
        .find(|&i| {
            words[i] == (4 << 16 | 71) && words[i + 2] == 1 && words[i + 3] == spec::id::SAMPLES
        })
        .expect("tetra.frag declares SAMPLES");
    let patched = |to: u32| -> Vec<u8> {
        let mut w = words.clone();
        w[at + 3] = to;
        w.iter().flat_map(|x| x.to_le_bytes()).collect()
    };
    assert!(check_spec_constants("tetra.frag", TETRA_FRAG).is_ok());
    let wrong_kind = check_spec_constants("tetra.frag", &patched(spec::id::BUMP));
    assert!(
        wrong_kind.as_ref().is_err_and(|e| e.contains("Bool")),
        "{wrong_kind:?}"
    );
    assert!(check_spec_constants("tetra.frag", &patched(999)).is_err());
}

/// The texel offset `const uint <name> = <texel>u;` that `glsl/include/<file>` declares.
fn glsl_texel_constant(file: &str, name: &str) -> usize {
    let path = format!("{}/glsl/include/{file}", env!("CARGO_MANIFEST_DIR"));
    let glsl = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let prefix = format!("const uint {name} = ");
    let line = glsl
        .lines()
        .find(|l| l.trim_start().starts_with(&prefix))
        .unwrap_or_else(|| panic!("{file} declares no {name}"));
    let value = line.trim_start()[prefix.len()..].trim_end_matches(';');
    value
        .trim_end_matches('u')
        .parse()
        .unwrap_or_else(|e| panic!("{name} = {value}: {e}"))
}

/// Each Rust member's byte offset over 16 (one R32G32B32A32 texel) is the texel offset
/// `<PREFIX>_<MEMBER>` of the GLSL file, and `<PREFIX>_TEXELS` the record's size.
fn check_texel_table(
    file: &str,
    prefix: &str,
    members: &[(&str, usize)],
    texels: usize,
    size: usize,
) -> Result<(), String> {
    for (member, offset) in members {
        if offset % 16 != 0 {
            return Err(format!("{prefix}.{member} starts inside a texel"));
        }
        let name = format!("{prefix}_{}", member.to_uppercase());
        let glsl = glsl_texel_constant(file, &name);
        if glsl != offset / 16 {
            return Err(format!(
                "{name}: {file} reads texel {glsl}, Rust has it at {}",
                offset / 16
            ));
        }
    }
    let glsl = glsl_texel_constant(file, &format!("{prefix}_TEXELS"));
    if glsl != texels || size != texels * 16 {
        return Err(format!(
            "{prefix}_TEXELS: {file} {glsl}, Rust {texels} ({size} bytes)"
        ));
    }
    Ok(())
}

/// A texel table's GLSL file, its constants' prefix, the Rust struct's members, its texel
/// count and byte size.
type TexelTable = (
    &'static str,
    &'static str,
    &'static [(&'static str, usize)],
    usize,
    usize,
);

/// The tetrahedron, prism and hand-over tables are texel buffers (no struct offsets in the
/// SPIR-V): their texel offsets are `const uint` lines of glsl/include, and each must be the
/// Rust member's byte offset over 16.
#[test]
fn texel_table_offsets_match_the_rust_mirrors() {
    use std::mem::size_of;
    let tables: [TexelTable; 3] = [
        (
            "tet.glsl",
            "TET",
            TET_DATA_MEMBERS,
            TET_TEXELS,
            size_of::<TetData>(),
        ),
        (
            "prism.glsl",
            "PRISM",
            PRISM_DATA_MEMBERS,
            PRISM_TEXELS,
            size_of::<PrismData>(),
        ),
        (
            "prism.glsl",
            "HANDOVER",
            HANDOVER_EDGE_MEMBERS,
            HANDOVER_TEXELS,
            size_of::<HandoverEdge>(),
        ),
    ];
    for (file, prefix, members, texels, size) in tables {
        check_texel_table(file, prefix, members, texels, size).unwrap_or_else(|e| panic!("{e}"));
    }
    // Negative control: a member moved by one texel, or a record one texel short, is seen.
    let moved: Vec<(&str, usize)> = PRISM_DATA_MEMBERS
        .iter()
        .map(|&(m, o)| (m, if m == "f0" { o + 16 } else { o }))
        .collect();
    assert!(check_texel_table(
        "prism.glsl",
        "PRISM",
        &moved,
        PRISM_TEXELS,
        size_of::<PrismData>()
    )
    .is_err());
    assert!(check_texel_table(
        "prism.glsl",
        "HANDOVER",
        HANDOVER_EDGE_MEMBERS,
        HANDOVER_TEXELS - 1,
        size_of::<HandoverEdge>()
    )
    .is_err());
}

/// The traversal reads a tetrahedron's clip range from the table's meta texel, not from the
/// prism table: each entry carries its prism's range bit for bit (`Shell::clip_range`, the
/// same one the prism table holds), ∓UNBOUNDED_HEIGHT without a clip, and its sign and id.
/// Whether the shader reads those words is shown on the GPU by tests/skipping.rs (ranges
/// narrowed through this table change the traversal's depth).
#[test]
fn tetrahedron_table_carries_its_prisms_clip_range_and_id() {
    use tetradisp::render::method::tet_table::tet_data;
    let shell = preset_shell("crater", 4);
    let mut bounded = 0;
    for (ti, t) in shell.tetrahedra.iter().enumerate() {
        let (prism, id) = (shell.prism_of[ti], shell.tet_id[ti]);
        for clip in [Some(0.0), Some(-0.05), None] {
            let range = shell.clip_range(prism as usize, clip);
            let d = tet_data(&shell, t, prism, id, shell.flat[ti], range);
            let range = (f32::from_bits(d.meta[2]), f32::from_bits(d.meta[3]));
            match clip {
                Some(inflate) => {
                    let (dmin, dmax) = shell.height_ranges[prism as usize];
                    assert_eq!(range, (dmin - inflate, dmax + inflate), "tetrahedron {ti}");
                    bounded += 1;
                }
                None => assert_eq!(range, (-UNBOUNDED_HEIGHT, UNBOUNDED_HEIGHT)),
            }
            assert_eq!(d.meta[0], prism);
            assert_eq!(d.meta[1], shell.flat[ti].to_bits());
            assert_eq!(d.sign_id, [shell.frame_of(t[0]).sign.to_bits(), id, 0, 0]);
        }
    }
    assert!(bounded > 0);
}

/// The table's shading frame is one affine map world → ∇u (and ∇v) per tetrahedron, composed
/// on the CPU from the vertices' gradients and the barycentrics: at vertex k it gives vertex
/// k's own. On the head preset, whose frames differ from vertex to vertex (the control: some
/// tetrahedron's rows are not constant). Bound: each of the four stored f32 coefficients is
/// rounded by at most half an ulp of itself, so a component errs by ≤ ε/2 · Σ|term| (the
/// f64 composition adds ~1e-16 relative); 2ε leaves a factor 4.
#[test]
fn tetrahedron_table_frame_rows_give_each_vertex_its_own_gradients() {
    use tetradisp::render::method::tet_table::tet_data;
    let shell = preset_shell("head", 8);
    let mut varying = 0;
    for (ti, t) in shell.tetrahedra.iter().enumerate() {
        let d = tet_data(&shell, t, 0, 0, shell.flat[ti], None);
        for (k, &v) in t.iter().enumerate() {
            let x = shell.vertices[v as usize].position.as_dvec3().extend(1.0);
            let f = shell.frame_of(v);
            for (rows, want, what) in [
                (d.grad_u_rows, f.grad_u, "u"),
                (d.grad_v_rows, f.grad_v, "v"),
            ] {
                for c in 0..3 {
                    let r = glam::Vec4::from(rows[c]).as_dvec4();
                    let got = r.dot(x);
                    let scale = (r * x).abs().element_sum();
                    assert!(
                        (got - want[c] as f64).abs() <= 2.0 * f32::EPSILON as f64 * scale,
                        "tetrahedron {ti} vertex {k}: grad {what}[{c}] {got} against {}",
                        want[c]
                    );
                }
            }
        }
        varying += d.grad_u_rows.iter().any(|r| r[..3] != [0.0; 3]) as usize;
    }
    assert!(
        varying > 0,
        "no tetrahedron of the head has a varying frame"
    );
}

fn preset_shell(name: &str, subdivisions: u32) -> tetradisp::shell::Shell {
    let scene = tetradisp::scene::presets::lookup(name)
        .unwrap()
        .with_subdivisions(subdivisions)
        .build(&format!("{name}@{subdivisions}"), std::path::Path::new("."))
        .unwrap();
    tetradisp::shell::Shell::for_scene(&scene, None).unwrap()
}
