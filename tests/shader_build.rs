//! The GLSL compile helper that build.rs uses: errors name the file and line.

#[path = "../src/build_support/shader_compile.rs"]
mod shader_compile;

use std::path::Path;

fn include_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("glsl/include")
}

#[test]
fn syntax_error_names_file_and_line() {
    let source =
        "#version 460\nlayout(location = 0) out vec4 c;\nvoid main() {\n    c = vec4(1.0) +;\n}\n";
    let err = shader_compile::compile(
        "glsl/broken.frag",
        source,
        shaderc::ShaderKind::Fragment,
        &include_dir(),
        false,
    )
    .err()
    .expect("a syntax error must fail");
    let text = err.to_string();
    assert!(
        text.contains("glsl/broken.frag:4:"),
        "message lacks file:line: {text}"
    );
}

#[test]
fn error_inside_an_include_names_the_include() {
    let dir = std::env::temp_dir().join(format!("tetradisp-inc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("bad.glsl"),
        "float f() {\n  return undefined_name;\n}\n",
    )
    .unwrap();
    let source = "#version 460\n#include \"bad.glsl\"\nvoid main() {}\n";
    let err = shader_compile::compile(
        "glsl/uses_bad.frag",
        source,
        shaderc::ShaderKind::Fragment,
        &dir,
        false,
    )
    .err()
    .expect("an error in an include must fail");
    let text = err.to_string();
    assert!(
        text.contains("bad.glsl:2:"),
        "message lacks include file:line: {text}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The shader stages' extensions, as `shader_compile::stage_of` maps them.
const STAGE_EXTENSIONS: &[&str] = &["vert", "frag", "tesc", "tese", "comp", "geom"];

/// Every stage under glsl/ (each file with a stage extension, found by listing the folder, not
/// from a list of names) compiles with the includes, unoptimised (debug builds) and optimised
/// (release builds, what build.rs does there), to SPIR-V; each stage that includes a file
/// records it (build.rs's rerun-if-changed lines come from that). The files compiled are
/// exactly the stages the library embeds (`tetradisp::gpu::shaders::ALL`), and every other
/// file of the folder has no stage kind. Negative control: a stage whose include is missing
/// fails to compile.
#[test]
fn project_shaders_compile_with_includes() {
    let glsl = Path::new(env!("CARGO_MANIFEST_DIR")).join("glsl");
    let mut stages: Vec<std::path::PathBuf> = std::fs::read_dir(&glsl)
        .unwrap_or_else(|e| panic!("{}: {e}", glsl.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| STAGE_EXTENSIONS.contains(&e))
        })
        .collect();
    stages.sort();
    let mut names = Vec::new();
    for path in &stages {
        let file = path.file_name().unwrap().to_string_lossy().into_owned();
        let display = format!("glsl/{file}");
        let kind = shader_compile::stage_of(path)
            .unwrap_or_else(|| panic!("{display}: a stage extension without a stage kind"));
        let source = std::fs::read_to_string(path).unwrap();
        for optimize in [false, true] {
            let out = shader_compile::compile(&display, &source, kind, &include_dir(), optimize)
                .unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(
                &out.spirv[..4],
                &0x0723_0203u32.to_le_bytes(),
                "{display} (optimised: {optimize}): SPIR-V magic"
            );
            assert!(
                out.spirv.len().is_multiple_of(4) && out.spirv.len() > 20,
                "{display}: {} bytes of SPIR-V",
                out.spirv.len()
            );
            // Each `#include "name"` of a file under glsl/include (a generated include, such as
            // the specialisation constants' table, is no file and has nothing to rerun on).
            for line in source.lines() {
                let Some(rest) = line.trim().strip_prefix("#include") else {
                    continue;
                };
                let Some(included) = rest.split('"').nth(1) else {
                    panic!("{display}: unquoted include {line:?}");
                };
                if !include_dir().join(included).is_file() {
                    continue;
                }
                assert!(
                    out.includes.iter().any(|p| p.ends_with(included)),
                    "{display} includes {included}, not recorded: {:?}",
                    out.includes
                );
            }
        }
        names.push(file);
    }
    eprintln!("compiled {} stages: {}", names.len(), names.join(", "));
    // All six kinds the project uses are there (a listing that finds less is broken).
    for ext in ["vert", "frag", "tesc", "tese", "comp"] {
        assert!(
            names.iter().any(|n| n.ends_with(&format!(".{ext}"))),
            "no .{ext} stage under {}",
            glsl.display()
        );
    }
    let mut embedded: Vec<String> = tetradisp::gpu::shaders::ALL
        .iter()
        .map(|(n, _)| n.to_string())
        .collect();
    embedded.sort();
    assert_eq!(
        names, embedded,
        "the stages under glsl/ and the ones the library embeds differ"
    );
    assert!(
        names.iter().any(|n| n == "mesh.frag"),
        "the stage the former check compiled is among them"
    );

    // Every other file of the folder has no stage kind (none was left out), and a stage
    // whose include is missing fails (the negative control: the loop above can fail).
    for other in std::fs::read_dir(&glsl).unwrap().map(|e| e.unwrap().path()) {
        if !stages.contains(&other) && other.is_file() {
            assert!(
                shader_compile::stage_of(&other).is_none(),
                "{} has a stage but was not compiled",
                other.display()
            );
        }
    }
    let missing = shader_compile::compile(
        "glsl/missing_include.frag",
        "#version 460\n#include \"no_such_file.glsl\"\nvoid main() {}\n",
        shaderc::ShaderKind::Fragment,
        &include_dir(),
        true,
    );
    assert!(missing.is_err(), "a stage with a missing include compiled");
}
