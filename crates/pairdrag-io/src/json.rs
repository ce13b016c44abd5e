//! Atomic JSON records (`run.json`, `summary.json`, manifests) and the `DONE` marker.
//!
//! Every file is written to `<name>.tmp` in the same folder, fsynced, and renamed over the final
//! name, so a reader sees either the old complete file or the new complete file.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::error::IoError;
use crate::schema::{DONE_FILE, TMP_SUFFIX};

/// `<path>.tmp`: the temporary name a file carries until it is complete.
pub fn tmp_path(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(TMP_SUFFIX);
    PathBuf::from(name)
}

/// Makes a completed rename durable by fsyncing the folder that holds `path`.
pub(crate) fn sync_parent_dir(path: &Path) -> Result<(), IoError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    #[cfg(unix)]
    {
        let handle = File::open(dir).map_err(|e| IoError::io(dir, e))?;
        handle.sync_all().map_err(|e| IoError::io(dir, e))?;
    }
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

/// Moves a finished temporary file onto its final name and makes the rename durable.
pub(crate) fn publish(tmp: &Path, path: &Path) -> Result<(), IoError> {
    std::fs::rename(tmp, path).map_err(|e| IoError::io(path, e))?;
    sync_parent_dir(path)
}

/// Writes `bytes` to `path` atomically: `<path>.tmp`, fsync, rename.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let tmp = tmp_path(path);
    let mut file = File::create(&tmp).map_err(|e| IoError::io(&tmp, e))?;
    file.write_all(bytes).map_err(|e| IoError::io(&tmp, e))?;
    file.sync_all().map_err(|e| IoError::io(&tmp, e))?;
    drop(file);
    publish(&tmp, path)
}

/// Writes `value` as pretty-printed JSON (with a final newline) to `path` atomically.
pub fn write_json_atomic(path: &Path, value: &impl Serialize) -> Result<(), IoError> {
    let mut bytes = serde_json::to_vec_pretty(value).map_err(|source| IoError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    bytes.push(b'\n');
    write_bytes_atomic(path, &bytes)
}

/// Reads a JSON file into `T`.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, IoError> {
    let text = std::fs::read(path).map_err(|e| IoError::io(path, e))?;
    serde_json::from_slice(&text).map_err(|source| IoError::Json {
        path: path.to_path_buf(),
        source,
    })
}

/// Writes the `DONE` marker of a run folder atomically; its content is one line,
/// `ok`. Returns the marker's path.
pub fn write_done(dir: &Path) -> Result<PathBuf, IoError> {
    let path = dir.join(DONE_FILE);
    // constant content: a resumed run's folder is byte-identical to an uninterrupted one's
    write_bytes_atomic(&path, b"ok\n")?;
    Ok(path)
}

/// True when the run folder holds a `DONE` marker.
pub fn is_done(dir: &Path) -> bool {
    dir.join(DONE_FILE).is_file()
}

/// Canonical formatting of a float in folder names: Rust's shortest round-trip `{}`
/// (`1000.0` → `1000`, `0.54` → `0.54`).
pub fn format_f64(x: f64) -> String {
    format!("{x}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Record {
        name: String,
        viscosity: f64,
        steps: u64,
        tags: Vec<String>,
    }

    #[test]
    fn json_round_trips_and_leaves_no_tmp() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("summary.json");
        let rec = Record {
            name: "phi=0.54".into(),
            viscosity: 1.25e-3,
            steps: 12345,
            tags: vec!["a".into(), "b".into()],
        };
        write_json_atomic(&path, &rec).unwrap();
        assert!(path.is_file());
        assert!(!tmp_path(&path).exists());
        let back: Record = read_json(&path).unwrap();
        assert_eq!(back, rec);
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("\n  \"name\""), "pretty-printed: {text}");
        assert!(text.ends_with('\n'));

        // Overwriting replaces the whole file.
        let rec2 = Record { steps: 1, ..rec };
        write_json_atomic(&path, &rec2).unwrap();
        assert_eq!(read_json::<Record>(&path).unwrap(), rec2);
    }

    #[test]
    fn read_json_errors_name_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("broken.json");
        std::fs::write(&path, "{ not json").unwrap();
        let e = read_json::<Record>(&path).unwrap_err();
        assert!(e.to_string().contains("broken.json"), "{e}");
        let missing = dir.path().join("missing.json");
        let e = read_json::<Record>(&missing).unwrap_err();
        assert!(e.to_string().contains("missing.json"), "{e}");
    }

    #[test]
    fn done_marker_is_written_atomically() {
        let dir = tempfile::tempdir().unwrap();
        assert!(!is_done(dir.path()));
        let path = write_done(dir.path()).unwrap();
        assert_eq!(path, dir.path().join("DONE"));
        assert!(is_done(dir.path()));
        assert!(!tmp_path(&path).exists());
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("ok"), "{text}");
        assert_eq!(text.lines().count(), 1);
    }
}
