//! Sizes and FNV-1a-64 sums of written files (docs/outputs.md, "Sums"): recorded when a
//! file is complete, checked before it is used, so that a truncated, emptied, deleted or
//! bit-flipped segment or Parquet file is found and named instead of read.
//!
//! FNV-1a (64 bit): h₀ = 0xcbf29ce484222325, h ← (h ⊕ byte)·0x100000001b3 mod 2⁶⁴ per byte.
//! It is not a cryptographic hash; it finds accidental damage (any change of one byte
//! changes the sum).

use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::IoError;

/// FNV-1a 64-bit offset basis.
const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
/// FNV-1a 64-bit prime.
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

/// FNV-1a-64 of `bytes`, continued from `h` (start with [`fnv1a64`] or `FNV_OFFSET`).
fn fnv1a64_continue(h: u64, bytes: &[u8]) -> u64 {
    bytes
        .iter()
        .fold(h, |h, &b| (h ^ u64::from(b)).wrapping_mul(FNV_PRIME))
}

/// FNV-1a-64 of `bytes`.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    fnv1a64_continue(FNV_OFFSET, bytes)
}

/// A file's size and sum, as recorded (the sum as 16 hex digits: JSON numbers lose bits
/// above 2⁵³ in most readers).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileSum {
    pub bytes: u64,
    pub fnv1a64: String,
}

/// File name → its sum.
pub type FileSums = BTreeMap<String, FileSum>;

/// Reads `path` through and sums it.
pub fn sum_file(path: &Path) -> Result<FileSum, IoError> {
    let mut f = std::fs::File::open(path).map_err(|e| IoError::io(path, e))?;
    let mut buf = vec![0u8; 1 << 20];
    let (mut h, mut bytes) = (FNV_OFFSET, 0u64);
    loop {
        let n = f.read(&mut buf).map_err(|e| IoError::io(path, e))?;
        if n == 0 {
            break;
        }
        h = fnv1a64_continue(h, &buf[..n]);
        bytes += n as u64;
    }
    Ok(FileSum {
        bytes,
        fnv1a64: format!("{h:016x}"),
    })
}

/// The sums of the files `names` of `dir` that exist.
pub fn sum_files(dir: &Path, names: &[&str]) -> Result<FileSums, IoError> {
    let mut sums = FileSums::new();
    for name in names {
        let p = dir.join(name);
        if p.exists() {
            sums.insert((*name).to_string(), sum_file(&p)?);
        }
    }
    Ok(sums)
}

/// Why a file does not match its recorded sum (`None`: it matches). A file that cannot be
/// looked at (no permission, say) is an error, not damage: the resume must not go back
/// past a segment that is only unreadable to this process.
pub fn damage(path: &Path, want: &FileSum) -> Result<Option<String>, IoError> {
    if !path.try_exists().map_err(|e| IoError::io(path, e))? {
        return Ok(Some("missing".into()));
    }
    let got = sum_file(path)?;
    Ok(if got.bytes != want.bytes {
        Some(format!(
            "{} bytes, {} when it was written",
            got.bytes, want.bytes
        ))
    } else if got.fnv1a64 != want.fnv1a64 {
        Some(format!(
            "contents changed since it was written (FNV-1a-64 {}, recorded {})",
            got.fnv1a64, want.fnv1a64
        ))
    } else {
        None
    })
}

/// The first file of `sums` under `dir` that does not match (its path and why), if any.
pub fn first_damaged(dir: &Path, sums: &FileSums) -> Result<Option<(String, String)>, IoError> {
    for (name, want) in sums {
        if let Some(why) = damage(&dir.join(name), want)? {
            return Ok(Some((name.clone(), why)));
        }
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference values of FNV-1a-64 (the test vectors of the FNV authors).
    #[test]
    fn fnv1a64_has_the_published_values() {
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn a_changed_byte_a_cut_and_a_missing_file_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.seg");
        let body: Vec<u8> = (0..3_000_000u32).map(|k| (k % 251) as u8).collect();
        std::fs::write(&p, &body).unwrap();
        let sums = sum_files(dir.path(), &["x.seg", "absent.seg"]).unwrap();
        assert_eq!(sums.len(), 1, "only files that exist are summed");
        let want = &sums["x.seg"];
        assert_eq!(want.bytes, 3_000_000);
        assert_eq!(want.fnv1a64, format!("{:016x}", fnv1a64(&body)));
        assert_eq!(first_damaged(dir.path(), &sums).unwrap(), None);
        let mut flipped = body.clone();
        flipped[1_500_000] ^= 0x10;
        std::fs::write(&p, &flipped).unwrap();
        let (name, why) = first_damaged(dir.path(), &sums).unwrap().unwrap();
        assert_eq!(name, "x.seg");
        assert!(why.contains("contents changed"), "{why}");
        std::fs::write(&p, &body[..10]).unwrap();
        let why = damage(&p, want).unwrap().unwrap();
        assert!(why.starts_with("10 bytes, 3000000"), "{why}");
        std::fs::remove_file(&p).unwrap();
        assert_eq!(damage(&p, want).unwrap().as_deref(), Some("missing"));
    }

    /// A path that cannot be looked at is an error naming it, not a missing file (a path
    /// through a regular file: a permission error does the same, but not for root).
    #[test]
    fn a_file_that_cannot_be_looked_at_is_an_error_not_damage() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("plain");
        std::fs::write(&file, b"x").unwrap();
        let want = FileSum {
            bytes: 1,
            fnv1a64: format!("{:016x}", fnv1a64(b"x")),
        };
        let inside = file.join("x.seg");
        let e = damage(&inside, &want).unwrap_err().to_string();
        assert!(e.contains(&*inside.to_string_lossy()), "{e}");
    }
}
