//! `--shard K/N`: which runs of a campaign one invocation takes.

use std::fmt;
use std::str::FromStr;

/// A subset of the runs: those with `index % n == k` (`--shard K/N`, 0 ≤ K < N); of a
/// `--only` selection, those at position p with `p % n == k`
/// ([`crate::select::RunSelection::runs_of_shard`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

impl Shard {
    /// The whole campaign (`0/1`).
    pub const ALL: Shard = Shard { k: 0, n: 1 };

    pub fn contains(&self, index: usize) -> bool {
        index % self.n == self.k
    }
}

impl Default for Shard {
    fn default() -> Self {
        Shard::ALL
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// A malformed `K/N` shard.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("shard {input:?}: {message}")]
pub struct ShardError {
    pub input: String,
    pub message: String,
}

impl FromStr for Shard {
    type Err = ShardError;

    fn from_str(s: &str) -> Result<Shard, ShardError> {
        let bad = |message: &str| ShardError {
            input: s.to_string(),
            message: message.to_string(),
        };
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| bad("expected K/N, e.g. 0/4 (0-based shard K of N)"))?;
        let k: usize = k
            .trim()
            .parse()
            .map_err(|_| bad("K must be a non-negative integer"))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| bad("N must be a positive integer"))?;
        if n == 0 {
            return Err(bad("N must be at least 1"));
        }
        if k >= n {
            return Err(bad("K must be below N (shards are numbered 0..N-1)"));
        }
        Ok(Shard { k, n })
    }
}
