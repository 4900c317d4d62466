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
    // Whether the folder takes new files is only known by making one: a read-only mount or
    // /proc would otherwise fail after the work, on the temporary's name.
    let probe = parent.join(format!(".tetradisp-probe.{}", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(bad(format!(
            "folder {} does not take new files: {e}",
            parent.display()
        ))),
    }
}

/// Every temporary of every uncommitted [`Outputs`] in the process: what the signal watcher
/// removes. A commit holds the lock while it renames, so a signal lands before or after it.
static TEMPORARIES: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// While a command runs under `--trace`, its commits are held here and renamed with the
/// trace's own file, so a trace that cannot be written leaves none of the command's files.
static DEFERRED: std::sync::Mutex<Option<Vec<(PathBuf, PathBuf)>>> = std::sync::Mutex::new(None);

fn deferred() -> std::sync::MutexGuard<'static, Option<Vec<(PathBuf, PathBuf)>>> {
    DEFERRED
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// From now on, commits are held until [`commit_deferred`] (or dropped by
/// [`discard_deferred`]).
pub fn defer_commits() {
    *deferred() = Some(Vec::new());
}

/// Renames every held output into place together with `also` (the trace's own outputs).
pub fn commit_deferred(also: Outputs) -> Result<Vec<PathBuf>> {
    let held = deferred().take().unwrap_or_default();
    let mut all = Outputs { pending: held };
    all.pending.extend(also.take());
    all.commit()
}

/// Removes every held output (the trace failed).
pub fn discard_deferred() {
    if let Some(held) = deferred().take() {
        drop(Outputs { pending: held });
    }
}

fn temporaries() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    TEMPORARIES
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// SIGINT and SIGTERM end the process without leaving temporaries: they are blocked in every
/// thread (so call this first in `main`, before any thread exists; threads inherit the
/// mask), and one thread waits for them with `sigwait`, removes the temporaries and exits
/// with 128 + the signal. Outside a signal handler, the removal may lock and allocate.
#[cfg(unix)]
pub fn clean_up_on_signals() {
    // SAFETY: sigset_t is plain data, initialised by sigemptyset before use; the mask is
    // set for this (the only) thread.
    let set = unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
        set
    };
    let watcher = move || loop {
        let mut signal = 0;
        // SAFETY: `set` is initialised; `signal` is a valid out-pointer.
        if unsafe { libc::sigwait(&set, &mut signal) } != 0 {
            continue;
        }
        let pending = temporaries();
        for t in pending.iter() {
            let _ = std::fs::remove_file(t);
        }
        eprintln!(
            "interrupted (signal {signal}): removed {} unfinished output files",
            pending.len()
        );
        // SAFETY: _exit ends the process at once: no destructor or atexit handler runs
        // while other threads may hold the driver's locks.
        unsafe { libc::_exit(128 + signal) };
    };
    let _ = std::thread::Builder::new()
        .name("signal watcher".into())
        .spawn(watcher);
}

/// Checks and creates an output folder (`flag` names it in errors): it is a folder already,
/// or it can be made now, before any work. Creating it up front is the check: whether a
/// path can become a folder depends on permissions and mounts no inspection predicts.
pub fn folder(path: &Path, flag: &str) -> Result<()> {
    if path.exists() && !path.is_dir() {
        return Err(Error::input(format!(
            "{flag} {}: exists and is not a folder",
            path.display()
        )));
    }
    std::fs::create_dir_all(path)
        .map_err(|e| Error::input(format!("{flag} {}: cannot create it: {e}", path.display())))
}

/// Files written under temporary names, renamed into place by [`Outputs::commit`]; dropped
/// without a commit, or on SIGINT or SIGTERM ([`clean_up_on_signals`]), they are removed.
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
        temporaries().push(tmp.clone());
        self.pending.push((tmp.clone(), path.to_path_buf()));
        tmp
    }

    /// Gives up `path`'s output (its writer failed and says so elsewhere): its temporary is
    /// removed and the commit skips it.
    pub fn discard(&mut self, path: &Path) {
        let mut all = temporaries();
        self.pending.retain(|(tmp, p)| {
            let keep = p != path;
            if !keep {
                let _ = std::fs::remove_file(tmp);
                all.retain(|t| t != tmp);
            }
            keep
        });
    }

    /// Renames every temporary into place; returns the paths written, in order. With
    /// `TETRADISP_PAUSE_BEFORE_COMMIT=ms` it first says so on stderr and waits: the moment
    /// the signal tests interrupt.
    pub fn commit(mut self) -> Result<Vec<PathBuf>> {
        if let Some(held) = deferred().as_mut() {
            let pending = self.take();
            let paths = pending.iter().map(|(_, p)| p.clone()).collect();
            held.extend(pending);
            return Ok(paths);
        }
        if let Some(ms) = std::env::var("TETRADISP_PAUSE_BEFORE_COMMIT")
            .ok()
            .and_then(|v| v.parse::<u64>().ok())
        {
            eprintln!(
                "outputs: {} written, pausing before the commit",
                self.pending.len()
            );
            std::thread::sleep(std::time::Duration::from_millis(ms));
        }
        let mut all = temporaries();
        let pending = std::mem::take(&mut self.pending);
        all.retain(|t| !pending.iter().any(|(tmp, _)| tmp == t));
        let mut written = Vec::new();
        for (k, (tmp, path)) in pending.iter().enumerate() {
            if let Err(e) = std::fs::rename(tmp, path) {
                for (rest, _) in &pending[k..] {
                    let _ = std::fs::remove_file(rest);
                }
                return Err(Error::file(path, format!("writing: {e}")));
            }
            written.push(path.clone());
        }
        Ok(written)
    }
}

impl Outputs {
    /// The pending (temporary, final) pairs, leaving this one empty (nothing to remove on
    /// drop).
    fn take(mut self) -> Vec<(PathBuf, PathBuf)> {
        std::mem::take(&mut self.pending)
    }
}

impl Drop for Outputs {
    fn drop(&mut self) {
        let mut all = temporaries();
        for (tmp, _) in &self.pending {
            let _ = std::fs::remove_file(tmp);
            all.retain(|t| t != tmp);
        }
    }
}

/// The line that tells the user where a command's files went.
pub fn wrote(paths: &[PathBuf]) -> String {
    let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    format!("wrote {}", names.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Under `--trace` a command's commit is held: nothing is at its final path until the
    /// trace's commit renames both, and a failed trace removes the held temporaries too.
    /// (The only unit test that commits, so the process-wide deferral cannot catch another.)
    #[test]
    fn deferred_commits_land_together_or_not_at_all() {
        let dir = std::env::temp_dir().join(format!("tetradisp-defer-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let write = |name: &str| {
            let mut files = Outputs::default();
            std::fs::write(files.temp(&dir.join(name)), name).unwrap();
            files
        };
        for trace_fails in [true, false] {
            defer_commits();
            let committed = write("a.png").commit().unwrap();
            assert_eq!(committed, vec![dir.join("a.png")]);
            assert!(!dir.join("a.png").exists(), "held, not renamed");
            if trace_fails {
                discard_deferred();
                assert!(
                    std::fs::read_dir(&dir).unwrap().next().is_none(),
                    "left behind"
                );
            } else {
                let written = commit_deferred(write("t.json")).unwrap();
                assert_eq!(written, vec![dir.join("a.png"), dir.join("t.json")]);
                assert!(dir.join("a.png").exists() && dir.join("t.json").exists());
            }
        }
        assert!(temporaries().is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
