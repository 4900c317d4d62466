//! Output files of a command: checked before any work starts (the folder exists, the name
//! has the format's extension, it is not a folder), written under a temporary name next to
//! the target and renamed into place only when the command succeeded, so a failure leaves
//! no partial outputs behind.

use std::path::{Path, PathBuf};

use crate::{Error, Result};

/// What a file must be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Png,
    Pfm,
    Json,
    Csv,
    /// A RenderDoc capture.
    Rdc,
}

impl Kind {
    fn extensions(self) -> &'static [&'static str] {
        match self {
            Kind::Png => &["png"],
            Kind::Pfm => &["pfm"],
            Kind::Json => &["json"],
            Kind::Csv => &["csv"],
            Kind::Rdc => &["rdc"],
        }
    }
}

/// Two outputs of one command on the same file: the later would overwrite the earlier (a
/// trace over the report). `outputs` are (flag, path); paths are compared as the OS would
/// open them (relative to the working folder, `.` and `..` folded, symlinked folders
/// resolved where the folder exists).
pub fn check_distinct(outputs: &[(&str, &Path)]) -> Result<()> {
    let key = |p: &Path| {
        let abs = if p.is_absolute() {
            p.to_path_buf()
        } else {
            std::env::current_dir().unwrap_or_default().join(p)
        };
        let (dir, name) = (abs.parent().map(Path::to_path_buf), abs.file_name());
        match (dir.and_then(|d| d.canonicalize().ok()), name) {
            (Some(d), Some(n)) => d.join(n),
            _ => abs,
        }
    };
    for (k, (flag_a, a)) in outputs.iter().enumerate() {
        for (flag_b, b) in &outputs[k + 1..] {
            if key(a) == key(b) {
                return Err(Error::input(format!(
                    "{flag_a} and {flag_b} both write {}: give each output its own file",
                    a.display()
                )));
            }
        }
    }
    Ok(())
}

/// Checks `path` for a `kind` output: an existing folder, no folder of that name, the
/// right extension.
pub fn check(path: &Path, kind: Kind, flag: &str) -> Result<()> {
    let bad = |why: String| Error::input(format!("{flag} {}: {why}", path.display()));
    if path.is_dir() {
        return Err(bad("is a folder; give a file name".into()));
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let want = kind.extensions();
    // `.png` alone is a hidden file without an extension (Path::extension gives None).
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    if let Some(hidden) = name.strip_prefix('.') {
        if want.iter().any(|w| hidden.eq_ignore_ascii_case(w)) {
            return Err(bad(format!(
                "the file has an extension but no name: give one, like out.{}",
                want[0]
            )));
        }
    }
    if !ext.as_deref().is_some_and(|e| want.contains(&e)) {
        return Err(bad(format!("the file name must end in .{}", want[0])));
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !parent.is_dir() {
        return Err(bad(format!("folder {} does not exist", parent.display())));
    }
    Ok(())
}

/// Files written under temporary names, renamed into place by [`Outputs::commit`]; dropped
/// without a commit, they are removed.
#[derive(Default)]
pub struct Outputs {
    pending: Vec<(PathBuf, PathBuf)>,
}

impl Outputs {
    /// The temporary path to write `path`'s content to (same folder, so the rename is atomic).
    pub fn temp(&mut self, path: &Path) -> PathBuf {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        // The temporary keeps the real extension last: the image crate picks formats by it.
        let tmp = path.with_file_name(format!(".{name}.{}.tmp.{name}", std::process::id()));
        self.pending.push((tmp.clone(), path.to_path_buf()));
        tmp
    }

    /// Renames every temporary into place; returns the paths written, in order.
    pub fn commit(mut self) -> Result<Vec<PathBuf>> {
        let mut written = Vec::new();
        for (tmp, path) in std::mem::take(&mut self.pending) {
            std::fs::rename(&tmp, &path)
                .map_err(|e| Error::file(&path, format!("writing: {e}")))?;
            written.push(path);
        }
        Ok(written)
    }
}

impl Drop for Outputs {
    fn drop(&mut self) {
        for (tmp, _) in &self.pending {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

/// The line that tells the user where a command's files went.
pub fn wrote(paths: &[PathBuf]) -> String {
    let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    format!("wrote {}", names.join(", "))
}
