//! The one error of a campaign file.

/// A malformed campaign file (exit code 2). Messages name the file and the key.
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    #[error("{file}: cannot read the campaign file: {source}")]
    Read {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: {key}: {message}")]
    Invalid {
        file: String,
        key: String,
        message: String,
    },
}

impl CampaignError {
    /// The campaign key at fault (`grid.pe[2]`, `base.model.cutoff`, `replicas`, ...).
    pub fn key(&self) -> Option<&str> {
        match self {
            CampaignError::Read { .. } => None,
            CampaignError::Invalid { key, .. } => Some(key),
        }
    }

    /// Always 2 (bad input, docs/cli.md).
    pub fn exit_code(&self) -> i32 {
        2
    }
}

/// A [`CampaignError::Invalid`] for `key` of `file`.
pub(super) fn invalid(
    file: &str,
    key: impl Into<String>,
    message: impl Into<String>,
) -> CampaignError {
    CampaignError::Invalid {
        file: file.to_string(),
        key: key.into(),
        message: message.into(),
    }
}
