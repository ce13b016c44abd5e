//! Campaign files (docs/config.md) and their expansion into runs (docs/outputs.md).
//!
//! A campaign file is TOML with exactly these top-level keys (anything else is rejected):
//!
//! ```toml
//! name = "quick"          # folder name under --out: [A-Za-z0-9._-]+
//! replicas = 2            # >= 1
//! seed = 7                # campaign seed, from which every run's seed derives
//!
//! [grid]                  # optional (no grid = one state point); every list non-empty
//! phi = [0.54]            # alias of "system.phi"
//! pe = [100, 1000]        # alias of "flow.pe"
//! n = [200]               # alias of "system.n"
//! # shear_stress = [500.0]  # alias of "flow.shear_stress" (stress control, instead of pe)
//! "model.spring_k" = [1e5, 1e6]   # any scalar run-config field, as a quoted dotted path
//!
//! [base]                  # optional: a run config (docs/config.md); missing keys = defaults
//! run.strain = 3.0
//! ```
//!
//! Grid keys are the aliases `phi`, `pe`, `n` or dotted paths of scalar run-config fields;
//! `seed`/`system.seed` is not allowed in the grid (nor in `[base]`): the seed of every run is
//! derived from the campaign `seed` and the run id, see below.
//!
//! # Validation (all before anything runs)
//!
//! [`Campaign::from_toml`] / [`Campaign::load`] reject, naming the file and the key: TOML syntax
//! errors, unknown or mistyped top-level keys, a bad `name`, `replicas = 0`, an unknown or
//! mistyped `[base]` key (`base.system.phii`), a grid key that is not a scalar run-config field
//! (`grid.foo`, `grid."model.nonexistent"`, `grid.model`), an empty grid list, a non-scalar or
//! mistyped grid value (`grid.n[0]`), duplicate grid values (`100` and `100.0`), and then every
//! expanded run config must pass [`RunConfig::validate`] (plus the box-size check that
//! `Simulation::new` makes): a failure on a grid field names the grid entry (`grid.phi[1] = 0.7:
//! system.phi: ...`), a failure on any other field names `base.<key>` and the grid point.
//! Relative `system.init` paths (in `[base]` or in the grid) resolve against the campaign
//! file's folder, as [`crate::run::load_config`] does for a run config; init files are read at
//! load time, so `n=` in the folder is the file's particle count.
//!
//! # Expansion order (fixed: run k is the same run on every machine)
//!
//! Grid axes are ordered `system.phi`, `flow.pe`, `flow.shear_stress`, `system.n` (those
//! present), then every other
//! grid key sorted by its canonical dotted path (byte order). The runs are the Cartesian product
//! in that order with the **last axis varying fastest** (an odometer), and for every grid point
//! the replicas `rep = 0..replicas` innermost. [`RunSpec::index`] is the position in this list;
//! `--shard K/N` alone selects the runs with `index % N == K` ([`Shard`]); with `--only` it
//! splits the selected runs by position ([`crate::select::RunSelection::runs_of_shard`]).
//!
//! # Run folders and ids
//!
//! The folder of a run (relative to `OUT/<name>/`) is Hive-style `key=value` segments:
//! `phi=<φ>/pe=<Pe>/n=<N>/` (always, taken from the resolved config even when not in the grid),
//! then `<last path segment>=<value>/` for every other grid key in expansion order (e.g.
//! `spring_k=100000/`; the full dotted path if two keys share a last segment), then `rep=<r>`.
//! Values are formatted canonically from the resolved config: floats with Rust's shortest
//! round-trip `{}` formatting (`1000.0` → `1000`, `0.54` → `0.54`, `1e5` → `100000`), integers as
//! integers, booleans `true`/`false`, strings as written (only `[A-Za-z0-9._+-]` allowed). The
//! run id is the folder as a `/`-joined string, e.g. `phi=0.54/pe=1000/n=200/rep=0`; it depends
//! only on the grid point and the replica.
//!
//! # Seeds
//!
//! `system.seed` of a run = `pairdrag_core::rng::hash_words(&[campaign.seed, fnv1a64(id)])`
//! where [`fnv1a64`] is the 64-bit FNV-1a hash of the id's UTF-8 bytes (offset basis
//! 0xcbf29ce484222325, prime 0x100000001b3). Adding a value to a grid list therefore never
//! changes the seeds (or ids) of the runs that already existed; every replica gets its own
//! seed because `rep=<r>` is part of the id.

mod axes;
mod base;
mod error;
mod expand;
mod file;
mod seed;
mod shard;
mod table;

pub use axes::GridAxis;
pub use error::CampaignError;
pub use expand::RunSpec;
pub use file::CampaignFile;
pub use pairdrag_io::format_f64;
pub use seed::{fnv1a64, run_seed};
pub use shard::{Shard, ShardError};

use error::invalid;
use pairdrag_core::config::RunConfig;
use std::path::Path;

/// Upper bound on the number of runs of one campaign (guards against a mistyped grid that
/// would take hours just to validate).
pub const MAX_RUNS: usize = 100_000;

/// A validated campaign and its expansion.
#[derive(Clone, Debug)]
pub struct Campaign {
    /// The file as written.
    pub file: CampaignFile,
    /// Where it came from (used in messages).
    pub source: String,
    /// The base run config (defaults filled, `system.init` resolved; seed not set).
    pub base: RunConfig,
    /// The grid axes in expansion order.
    pub axes: Vec<GridAxis>,
    runs: Vec<RunSpec>,
}

impl Campaign {
    /// Reads and validates a campaign file; relative `system.init` paths resolve against the
    /// file's folder.
    pub fn load(path: &Path) -> Result<Campaign, CampaignError> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| CampaignError::Read {
            file: source.clone(),
            source: e,
        })?;
        let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        Self::build(&text, source, &dir)
    }

    /// Parses and validates campaign text. `source_name` names the file in messages, and its
    /// parent folder (as a path) is where relative `system.init` paths resolve, as in
    /// [`Campaign::load`].
    pub fn from_toml(text: &str, source_name: &str) -> Result<Campaign, CampaignError> {
        let dir = Path::new(source_name)
            .parent()
            .unwrap_or(Path::new("."))
            .to_path_buf();
        Self::build(text, source_name.to_string(), &dir)
    }

    /// The campaign's name (its folder under `--out`).
    pub fn name(&self) -> &str {
        &self.file.name
    }

    /// All runs in expansion order (see the module docs).
    pub fn expand(&self) -> Vec<RunSpec> {
        self.runs.clone()
    }

    /// All runs in expansion order, borrowed.
    pub fn runs(&self) -> &[RunSpec] {
        &self.runs
    }

    /// Number of runs (grid points × replicas).
    pub fn len(&self) -> usize {
        self.runs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.runs.is_empty()
    }

    /// See [`CampaignFile::canonical_text`].
    pub fn canonical_text(&self) -> String {
        self.file.canonical_text()
    }

    /// The campaign of `text`: the top level, `[base]`, the grid axes, the size, then every
    /// run of the expansion, each checked in that order.
    fn build(text: &str, source: String, dir: &Path) -> Result<Campaign, CampaignError> {
        let file = CampaignFile::from_toml(text, &source)?;
        let base_cfg = base::base_config(&file.base, &source)?;
        let axes = axes::grid_axes(&file, &source)?;
        let points = grid_points(&axes, file.replicas, &source)?;
        // init relative to the campaign folder
        let mut base = base_cfg;
        crate::run::resolve_paths(&mut base, dir);
        let runs = expand::expand_runs(&file, &axes, points, dir, &source)?;
        Ok(Campaign {
            file,
            source,
            base,
            axes,
            runs,
        })
    }
}

/// The number of grid points, refused when points × replicas exceeds [`MAX_RUNS`].
fn grid_points(axes: &[GridAxis], replicas: u32, source: &str) -> Result<usize, CampaignError> {
    let points = axes
        .iter()
        .try_fold(1usize, |acc, a| acc.checked_mul(a.values.len()));
    let total = points.and_then(|p| p.checked_mul(replicas as usize));
    match (points, total) {
        (Some(p), Some(t)) if t <= MAX_RUNS => Ok(p),
        _ => Err(invalid(
            source,
            "grid",
            format!("the grid times replicas exceeds {MAX_RUNS} runs; split the campaign"),
        )),
    }
}

#[cfg(test)]
mod tests;
