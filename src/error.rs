//! The library's error type. `Input` and everything that comes from what the user gave
//! (scene files, maps, sizes, device choice) is a user error: the command line exits with
//! code 2 for those and 1 for failures while running.

use crate::gpu::GpuError;
use crate::scene::file::SceneError;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A bad argument or value: the message says which and why.
    #[error("{0}")]
    Input(String),
    /// A file that could not be read or written.
    #[error("{path}: {message}")]
    File { path: String, message: String },
    /// A failure while working (not the user's input).
    #[error("{0}")]
    Runtime(String),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub fn input(message: impl Into<String>) -> Self {
        Error::Input(message.into())
    }

    pub fn file(path: &std::path::Path, message: impl std::fmt::Display) -> Self {
        Error::File {
            path: path.display().to_string(),
            message: message.to_string(),
        }
    }

    /// True for errors in what the user asked for (exit code 2).
    pub fn is_user_error(&self) -> bool {
        match self {
            Error::Gpu(g) => g.is_missing_vulkan(),
            Error::Scene(_) | Error::Input(_) | Error::File { .. } => true,
            Error::Runtime(_) => false,
        }
    }

    /// The process exit code for this error.
    pub fn exit_code(&self) -> u8 {
        if self.is_user_error() {
            2
        } else {
            1
        }
    }
}
