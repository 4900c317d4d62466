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

#[test]
fn project_shaders_compile_with_includes() {
    let glsl = Path::new(env!("CARGO_MANIFEST_DIR")).join("glsl");
    let path = glsl.join("mesh.frag");
    let source = std::fs::read_to_string(&path).unwrap();
    let out = shader_compile::compile(
        "glsl/mesh.frag",
        &source,
        shaderc::ShaderKind::Fragment,
        &include_dir(),
        true,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        &out.spirv[..4],
        &0x0723_0203u32.to_le_bytes(),
        "SPIR-V magic"
    );
    assert!(
        out.includes.iter().any(|p| p.ends_with("frame.glsl")),
        "includes recorded: {:?}",
        out.includes
    );
}
