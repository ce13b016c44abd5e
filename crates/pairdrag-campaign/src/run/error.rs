//! The error of a run.

use std::path::PathBuf;

/// Why a run did not finish. `BadInput` maps to exit code 2, the rest to 1.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{0}")]
    BadInput(String),
    #[error("run {dir} failed: {message}")]
    Failed { dir: PathBuf, message: String },
}

impl RunError {
    pub fn exit_code(&self) -> i32 {
        match self {
            RunError::BadInput(_) => 2,
            RunError::Failed { .. } => 1,
        }
    }
}

/// A [`RunError::BadInput`].
pub(super) fn bad(msg: String) -> RunError {
    RunError::BadInput(msg)
}
