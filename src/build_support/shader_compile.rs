//! GLSL → SPIR-V compilation, shared by `build.rs` and the test that checks its error
//! messages. It is not part of the library: `build.rs` and `tests/shader_build.rs` include it
//! with `#[path]`, so the library itself never links shaderc.

use std::fmt;
use std::path::{Path, PathBuf};

/// The specialisation-constant table (`src/layout/spec_table.rs`), the one source of the IDs:
/// every compile serves `#include "spec_constants.glsl"` from it.
#[allow(dead_code)]
pub mod spec {
    include!("../layout/spec_table.rs");
}

/// Stage of a shader, picked from its file extension.
#[allow(dead_code)] // used by build.rs, not by every includer
pub fn stage_of(path: &Path) -> Option<shaderc::ShaderKind> {
    Some(match path.extension()?.to_str()? {
        "vert" => shaderc::ShaderKind::Vertex,
        "frag" => shaderc::ShaderKind::Fragment,
        "geom" => shaderc::ShaderKind::Geometry,
        "tesc" => shaderc::ShaderKind::TessControl,
        "tese" => shaderc::ShaderKind::TessEvaluation,
        "comp" => shaderc::ShaderKind::Compute,
        _ => return None,
    })
}

/// A failed compile. `message` is glslang's text, whose lines already read
/// `<display name>:<line>: error: …` because we hand glslang the display name.
#[derive(Debug)]
pub struct ShaderError {
    pub file: String,
    pub message: String,
}

impl fmt::Display for ShaderError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "GLSL compile of {} failed:\n{}",
            self.file,
            self.message.trim_end()
        )
    }
}

/// Output of one compile: the SPIR-V words and every file `#include` pulled in, so that
/// build.rs can emit one `rerun-if-changed` per include.
pub struct Compiled {
    pub spirv: Vec<u8>,
    pub includes: Vec<PathBuf>,
}

/// Compiles `source` (shown in messages as `display_name`). `#include "x.glsl"` is resolved
/// first next to the including file, then in `include_dir`.
pub fn compile(
    display_name: &str,
    source: &str,
    kind: shaderc::ShaderKind,
    include_dir: &Path,
    optimize: bool,
) -> Result<Compiled, ShaderError> {
    compile_with(display_name, source, kind, include_dir, optimize, &[])
}

/// As [`compile`], with preprocessor macros defined (`#define NAME`) before the source.
pub fn compile_with(
    display_name: &str,
    source: &str,
    kind: shaderc::ShaderKind,
    include_dir: &Path,
    optimize: bool,
    defines: &[&str],
) -> Result<Compiled, ShaderError> {
    let err = |message: String| ShaderError {
        file: display_name.to_string(),
        message,
    };
    let compiler =
        shaderc::Compiler::new().map_err(|e| err(format!("no shaderc compiler: {e}")))?;
    let mut options =
        shaderc::CompileOptions::new().map_err(|e| err(format!("no shaderc options: {e}")))?;
    options.set_target_env(
        shaderc::TargetEnv::Vulkan,
        shaderc::EnvVersion::Vulkan1_3 as u32,
    );
    options.set_source_language(shaderc::SourceLanguage::GLSL);
    options.set_generate_debug_info();
    options.set_optimization_level(if optimize {
        shaderc::OptimizationLevel::Performance
    } else {
        shaderc::OptimizationLevel::Zero
    });
    options.set_warnings_as_errors();
    for d in defines {
        options.add_macro_definition(d, None);
    }

    let includes = std::rc::Rc::new(std::cell::RefCell::new(Vec::new()));
    let include_dir = include_dir.to_path_buf();
    let seen = includes.clone();
    let generated = spec::spec_glsl();
    options.set_include_callback(move |requested, _kind, requester, _depth| {
        if requested == spec::SPEC_INCLUDE {
            return Ok(shaderc::ResolvedInclude {
                resolved_name: format!("{requested} (generated from src/layout/spec_table.rs)"),
                content: generated.clone(),
            });
        }
        let requester_dir = Path::new(requester)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default();
        for candidate in [requester_dir.join(requested), include_dir.join(requested)] {
            if let Ok(content) = std::fs::read_to_string(&candidate) {
                seen.borrow_mut().push(candidate.clone());
                return Ok(shaderc::ResolvedInclude {
                    resolved_name: candidate.to_string_lossy().into_owned(),
                    content,
                });
            }
        }
        Err(format!(
            "cannot find include \"{requested}\" next to {requester} or in {}",
            include_dir.display()
        ))
    });

    let artifact = compiler
        .compile_into_spirv(source, kind, display_name, "main", Some(&options))
        .map_err(|e| err(e.to_string()))?;
    drop(options);
    Ok(Compiled {
        spirv: artifact.as_binary_u8().to_vec(),
        includes: includes.take(),
    })
}
