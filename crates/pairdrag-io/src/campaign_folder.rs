//! The shared files of a campaign folder. `manifest.json` lists every run of the campaign (all
//! shards) with its id, grid point, seed, folder and status: the runner writes it, the analysis
//! reads it to find the runs. `_locks/<index>.lock` is held (flock) by the process running run
//! `index`, or parking it, so several processes can share one folder.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// The manifest's file name in a campaign folder.
pub const MANIFEST: &str = "manifest.json";

/// Where a run stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunState {
    Pending,
    Running,
    /// Started, not running now, not finished: resumable.
    Interrupted,
    Done,
    Failed,
}

impl RunState {
    pub fn as_str(self) -> &'static str {
        match self {
            RunState::Pending => "pending",
            RunState::Running => "running",
            RunState::Interrupted => "interrupted",
            RunState::Done => "done",
            RunState::Failed => "failed",
        }
    }
}

/// One line of manifest.json.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ManifestEntry {
    pub index: usize,
    pub id: String,
    pub folder: PathBuf,
    pub grid_point: Vec<(String, String)>,
    pub replica: u32,
    pub seed: u64,
    pub strain_target: f64,
    pub status: RunState,
    pub strain: f64,
    pub error: Option<String>,
    /// Wall seconds per strain unit over the last few minutes of the process running it (or
    /// that last ran it), from progress.json; absent for runs not started or already ended.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seconds_per_strain: Option<f64>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Manifest {
    pub campaign: String,
    pub runs: Vec<ManifestEntry>,
}

/// `_locks/<index>.lock`: held (flock) by the process running that run.
pub const LOCKS: &str = "_locks";

/// The lock file of run `index`.
pub fn lock_path(campaign_dir: &Path, index: usize) -> PathBuf {
    campaign_dir.join(LOCKS).join(format!("{index}.lock"))
}

/// Opens (creating it and `_locks/`) the lock file of run `index`; the caller `try_lock`s it.
pub fn open_lock(campaign_dir: &Path, index: usize) -> std::io::Result<std::fs::File> {
    std::fs::create_dir_all(campaign_dir.join(LOCKS))?;
    std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(lock_path(campaign_dir, index))
}

/// Whether another process holds the run's lock right now.
pub fn locked_elsewhere(campaign_dir: &Path, index: usize) -> bool {
    let Ok(f) = std::fs::File::open(lock_path(campaign_dir, index)) else {
        return false;
    };
    matches!(f.try_lock(), Err(std::fs::TryLockError::WouldBlock))
}
