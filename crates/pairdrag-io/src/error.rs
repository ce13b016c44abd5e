//! The crate's error type: every variant names the file or folder involved.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum IoError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {source}", path.display())]
    Parquet {
        path: PathBuf,
        source: parquet::errors::ParquetError,
    },
    #[error("{}: {source}", path.display())]
    Arrow {
        path: PathBuf,
        source: arrow_schema::ArrowError,
    },
    #[error("{}: {source}", path.display())]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    /// A bad option, a malformed sample or a file whose columns do not match the schema.
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
    /// An earlier write to this file failed; it is left at its temporary name.
    #[error("{}: an earlier write failed, the file is incomplete and keeps its temporary name", path.display())]
    Poisoned { path: PathBuf },
}

impl IoError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> IoError {
        IoError::Io {
            path: path.into(),
            source,
        }
    }
    pub(crate) fn parquet(
        path: impl Into<PathBuf>,
        source: parquet::errors::ParquetError,
    ) -> IoError {
        IoError::Parquet {
            path: path.into(),
            source,
        }
    }
    pub(crate) fn arrow(path: impl Into<PathBuf>, source: arrow_schema::ArrowError) -> IoError {
        IoError::Arrow {
            path: path.into(),
            source,
        }
    }
    pub(crate) fn invalid(path: impl Into<PathBuf>, message: impl Into<String>) -> IoError {
        IoError::Invalid {
            path: path.into(),
            message: message.into(),
        }
    }

    /// The file or folder the error is about.
    pub fn path(&self) -> &std::path::Path {
        match self {
            IoError::Io { path, .. }
            | IoError::Parquet { path, .. }
            | IoError::Arrow { path, .. }
            | IoError::Json { path, .. }
            | IoError::Invalid { path, .. }
            | IoError::Poisoned { path } => path,
        }
    }
}
