//! The analysis error: bad input (exit 2) or a failed measurement (exit 1).

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum AnalyzeError {
    /// The folder or one of its files is missing or unreadable (exit code 2).
    #[error("{path}: {message}")]
    Input { path: PathBuf, message: String },
    /// A measurement failed (exit code 1).
    #[error("{}{message}", run.as_ref().map(|r| format!("run {}: ", r.display())).unwrap_or_default())]
    Analysis {
        run: Option<PathBuf>,
        message: String,
    },
}

impl AnalyzeError {
    pub fn input(path: &Path, message: String) -> Self {
        AnalyzeError::Input {
            path: path.to_path_buf(),
            message,
        }
    }

    pub fn analysis(e: impl std::fmt::Display) -> Self {
        AnalyzeError::Analysis {
            run: None,
            message: e.to_string(),
        }
    }

    /// Names the run an error happened in.
    pub fn in_run(self, folder: &Path) -> Self {
        match self {
            AnalyzeError::Analysis { run: None, message } => AnalyzeError::Analysis {
                run: Some(folder.to_path_buf()),
                message,
            },
            other => other,
        }
    }

    pub fn exit_code(&self) -> i32 {
        match self {
            AnalyzeError::Input { .. } => 2,
            AnalyzeError::Analysis { .. } => 1,
        }
    }
}

impl From<pairdrag_io::IoError> for AnalyzeError {
    /// A file error is bad input (exit 2), named by its file.
    fn from(e: pairdrag_io::IoError) -> Self {
        let path = e.path().to_path_buf();
        let text = e.to_string();
        let prefix = format!("{}: ", path.display());
        let message = text.strip_prefix(&prefix).unwrap_or(&text).to_string();
        AnalyzeError::Input { path, message }
    }
}
