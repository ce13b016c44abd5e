//! The legs of a run folder: `legs/<from>-<to>.json.gz`, the digests of segments `from..to`
//! that `pairdrag park` took out of an unfinished run. Only the layout lives here (the runner
//! needs it to resume a parked run); what a leg holds is the report crate's.

use std::path::{Path, PathBuf};

use crate::IoError;

/// Folder of a run's leg digests.
pub const LEGS_DIR: &str = "legs";

/// The file name of the leg holding segments `from..to`.
pub fn leg_name(from: u32, to: u32) -> String {
    format!("{from:05}-{to:05}.json.gz")
}

/// The (from, to, path) of the run's leg files, in segment order, checked to follow each
/// other from segment 0. From the file names alone, so that resuming a run does not depend
/// on the digests inside (a digest version bump strands the legs' analysis, not the run).
pub fn leg_files(folder: &Path) -> Result<Vec<(u32, u32, PathBuf)>, IoError> {
    let dir = folder.join(LEGS_DIR);
    if !dir.exists() {
        return Ok(Vec::new());
    }
    let mut legs: Vec<(u32, u32, PathBuf)> = Vec::new();
    for e in std::fs::read_dir(&dir).map_err(|e| IoError::io(&dir, e))? {
        let path = e.map_err(|e| IoError::io(&dir, e))?.path();
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
        let range = name.as_deref().and_then(|n| {
            let (a, b) = n.strip_suffix(".json.gz")?.split_once('-')?;
            Some((a.parse().ok()?, b.parse().ok()?))
        });
        match range {
            Some((from, to)) => legs.push((from, to, path)),
            None => {
                return Err(IoError::invalid(
                    &path,
                    "not a leg (legs/<from>-<to>.json.gz)",
                ))
            }
        }
    }
    legs.sort_by_key(|l| l.0);
    let mut end = 0;
    for (from, to, path) in &legs {
        if *from != end || to <= from {
            return Err(IoError::invalid(
                path,
                format!("leg covers segments {from}..{to} but the legs before it end at {end}"),
            ));
        }
        end = *to;
    }
    Ok(legs)
}

/// Segments `0..digested_segments` of the run are in its legs (0 without legs).
pub fn digested_segments(folder: &Path) -> Result<u32, IoError> {
    Ok(leg_files(folder)?.last().map_or(0, |l| l.1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leg_files_follow_each_other_from_segment_zero() {
        let tmp = tempfile::tempdir().unwrap();
        let legs = tmp.path().join(LEGS_DIR);
        std::fs::create_dir_all(&legs).unwrap();
        assert_eq!(digested_segments(tmp.path()).unwrap(), 0);
        std::fs::write(legs.join(leg_name(0, 7)), b"").unwrap();
        std::fs::write(legs.join(leg_name(7, 12)), b"").unwrap();
        assert_eq!(digested_segments(tmp.path()).unwrap(), 12);
        // a gap (12..15 missing) is refused, naming the file
        std::fs::write(legs.join(leg_name(15, 20)), b"").unwrap();
        let e = digested_segments(tmp.path()).unwrap_err().to_string();
        assert!(
            e.contains("00015-00020.json.gz") && e.contains("end at 12"),
            "{e}"
        );
        std::fs::remove_file(legs.join(leg_name(15, 20))).unwrap();
        std::fs::write(legs.join("notes.txt"), b"").unwrap();
        let e = digested_segments(tmp.path()).unwrap_err().to_string();
        assert!(e.contains("not a leg"), "{e}");
    }
}
