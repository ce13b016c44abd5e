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

use pairdrag_core::config::{ConfigError, RunConfig};
use pairdrag_core::rng::hash_words;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeSet, HashMap};
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use toml::{Table, Value};

/// Upper bound on the number of runs of one campaign (guards against a mistyped grid that
/// would take hours just to validate).
pub const MAX_RUNS: usize = 100_000;

/// Top-level keys of a campaign file.
const TOP_KEYS: [&str; 5] = ["name", "replicas", "seed", "grid", "base"];

/// Short grid aliases → canonical dotted paths.
const ALIASES: [(&str, &str); 4] = [
    ("phi", "system.phi"),
    ("pe", "flow.pe"),
    ("shear_stress", "flow.shear_stress"),
    ("n", "system.n"),
];

/// The axes that lead the expansion order and the folder path, in this order (a campaign
/// has `flow.pe` or, under stress control, `flow.shear_stress` in the second place).
const LEADING: [&str; 4] = ["system.phi", "flow.pe", "flow.shear_stress", "system.n"];
/// Their folder names.
const LEADING_FOLDERS: [&str; 4] = ["phi", "pe", "shear_stress", "n"];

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

/// The campaign file as written (after TOML parsing and the top-level checks).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignFile {
    /// Folder name of the campaign: non-empty, `[A-Za-z0-9._-]+`, not `.` or `..`.
    pub name: String,
    /// Replicas per grid point (≥ 1).
    pub replicas: u32,
    /// Campaign seed (a non-negative TOML integer).
    pub seed: u64,
    /// Grid keys (as written) → lists of values. Missing = empty (one state point).
    #[serde(default)]
    pub grid: Table,
    /// The base run config table. Missing = all defaults.
    #[serde(default)]
    pub base: Table,
}

impl CampaignFile {
    /// Parses the TOML text and checks the top level only (keys, types, name, replicas);
    /// `source_name` is used in messages. Does not look into `[grid]`/`[base]` and reads no
    /// other file, so it is also the way to read back a campaign copy for
    /// [`CampaignFile::canonical_text`].
    pub fn from_toml(text: &str, source_name: &str) -> Result<CampaignFile, CampaignError> {
        let err = |key: &str, message: String| CampaignError::Invalid {
            file: source_name.to_string(),
            key: key.to_string(),
            message,
        };
        let table: Table = text.parse().map_err(|e: toml::de::Error| {
            let at = e
                .span()
                .map(|s| {
                    let (line, col) = line_col(text, s.start);
                    format!("line {line}, column {col}: ")
                })
                .unwrap_or_default();
            err("toml", format!("{at}{}", e.message().trim()))
        })?;
        for k in table.keys() {
            if !TOP_KEYS.contains(&k.as_str()) {
                return Err(err(
                    k,
                    format!(
                        "unknown key; a campaign file has only {} (run-config keys go in [base])",
                        TOP_KEYS.join(", ")
                    ),
                ));
            }
        }
        let name = match table.get("name") {
            Some(Value::String(s)) => s.clone(),
            Some(v) => return Err(err("name", format!("{v} must be a string"))),
            None => return Err(err("name", "missing (the campaign's folder name)".into())),
        };
        if !is_safe_name(&name) {
            return Err(err(
                "name",
                format!(
                    "{name:?} must be a non-empty folder name of letters, digits, '.', '_' and '-'"
                ),
            ));
        }
        let replicas = match table.get("replicas") {
            Some(Value::Integer(i)) if *i >= 1 && *i <= u32::MAX as i64 => *i as u32,
            Some(Value::Integer(i)) => {
                return Err(err(
                    "replicas",
                    format!("{i} is outside the allowed range [1, {}]", u32::MAX),
                ))
            }
            Some(v) => return Err(err("replicas", format!("{v} must be an integer >= 1"))),
            None => {
                return Err(err(
                    "replicas",
                    "missing (replicas per grid point, >= 1)".into(),
                ))
            }
        };
        let seed = match table.get("seed") {
            Some(Value::Integer(i)) if *i >= 0 => *i as u64,
            Some(v) => {
                return Err(err(
                    "seed",
                    format!("{v} must be a non-negative integer (the campaign seed)"),
                ))
            }
            None => {
                return Err(err(
                    "seed",
                    "missing (the campaign seed, an integer >= 0)".into(),
                ))
            }
        };
        let table_of = |key: &str| match table.get(key) {
            None => Ok(Table::new()),
            Some(Value::Table(t)) => Ok(t.clone()),
            Some(v) => Err(err(key, format!("{v} must be a table ([{key}])"))),
        };
        let grid = table_of("grid")?;
        let base = table_of("base")?;
        Ok(CampaignFile {
            name,
            replicas,
            seed,
            grid,
            base,
        })
    }

    /// A normalised serialisation: JSON with every object's keys sorted, grid aliases replaced
    /// by their canonical dotted paths (`phi` → `system.phi`), no whitespace. Two files that
    /// differ only in whitespace, comments, key order, or table/dotted-key spelling give the same
    /// text; different values (including `100` vs `100.0`) give different texts.
    pub fn canonical_text(&self) -> String {
        let mut grid = Table::new();
        for (k, v) in &self.grid {
            grid.insert(canonical_key(k).unwrap_or(k).to_string(), v.clone());
        }
        let mut doc = Table::new();
        doc.insert("name".into(), Value::String(self.name.clone()));
        doc.insert("replicas".into(), Value::Integer(self.replicas as i64));
        // a u64 seed above i64::MAX cannot come from TOML, but keep it exact anyway
        doc.insert("seed".into(), Value::String(self.seed.to_string()));
        doc.insert("grid".into(), Value::Table(grid));
        doc.insert("base".into(), Value::Table(self.base.clone()));
        let mut out = String::new();
        write_json(&Value::Table(doc), &mut out);
        out
    }
}

/// One grid axis, in expansion order.
#[derive(Clone, Debug, PartialEq)]
pub struct GridAxis {
    /// Canonical dotted path (`flow.pe`).
    pub key: String,
    /// The key as written in the file (`pe`).
    pub written: String,
    /// The values as written.
    pub values: Vec<Value>,
    /// The canonically formatted values (folder / grid-point labels), parallel to `values`.
    pub labels: Vec<String>,
    /// The folder segment name (`pe`, `spring_k`, or the dotted path on a clash).
    pub folder_key: String,
}

/// One run of the expansion.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunSpec {
    /// Position in [`Campaign::expand`] (the same on every machine).
    pub index: usize,
    /// The folder as a '/'-joined string, e.g. `phi=0.54/pe=1000/n=200/rep=0`.
    pub id: String,
    /// Relative run folder (under `OUT/<campaign>/`).
    pub folder: PathBuf,
    /// (canonical key, formatted value) for each grid axis, in expansion order.
    pub grid_point: Vec<(String, String)>,
    /// Replica number, 0-based.
    pub replica: u32,
    /// The run's seed (= `config.system.seed`).
    pub seed: u64,
    /// Number of spheres: `system.n`, or the number of centres in `system.init`.
    pub particles: usize,
    /// The resolved, validated run config (seed set, `system.init` resolved).
    pub config: RunConfig,
}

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

    fn build(text: &str, source: String, dir: &Path) -> Result<Campaign, CampaignError> {
        let file = CampaignFile::from_toml(text, &source)?;
        let err = |key: String, message: String| CampaignError::Invalid {
            file: source.clone(),
            key,
            message,
        };

        // ---- base
        if let Some(Value::Table(sys)) = file.base.get("system") {
            if sys.contains_key("seed") {
                return Err(err(
                    "base.system.seed".into(),
                    "run seeds derive from the campaign's top-level `seed` and the run id; \
                     set `seed` at the top of the file instead"
                        .into(),
                ));
            }
        }
        let base_cfg: RunConfig = file.base.clone().try_into().map_err(|e: toml::de::Error| {
            let (key, message) = locate_run_error(&file.base, "base")
                .unwrap_or_else(|| ("base".into(), e.message().trim().to_string()));
            err(key, message)
        })?;
        let defaults = Table::try_from(RunConfig::default()).expect("RunConfig serialises to TOML");

        // ---- grid axes
        let mut axes: Vec<GridAxis> = Vec::new();
        for (written, list) in &file.grid {
            let gkey = grid_key_name(written);
            let key =
                match canonical_key(written) {
                    Some(k) => k.to_string(),
                    None if matches!(defaults.get(written.as_str()), Some(Value::Table(_))) => {
                        return Err(err(
                            gkey,
                            format!(
                                "[{written}] is a table of the run config, not a scalar field; \
                                 name a field such as \"{written}.<field>\""
                            ),
                        ))
                    }
                    None => return Err(err(
                        gkey,
                        "not a run-config field; grid keys are phi, pe, n or quoted dotted paths \
                         such as \"model.spring_k\""
                            .into(),
                    )),
                };
            if key == "system.seed" {
                return Err(err(
                    gkey,
                    "seeds cannot be a grid axis: every run's seed derives from the campaign \
                     `seed` and the run id; use `replicas` for independent repetitions"
                        .into(),
                ));
            }
            let segs: Vec<&str> = key.split('.').collect();
            match classify(&defaults, &segs) {
                Target::NotAField => {
                    return Err(err(gkey, format!("{key} is not a run-config field")))
                }
                Target::Table => {
                    return Err(err(
                        gkey,
                        format!(
                            "{key} is a table of the run config, not a scalar field; name a field \
                             such as \"{key}.<field>\""
                        ),
                    ))
                }
                Target::NotScalar => {
                    return Err(err(
                        gkey,
                        format!("{key} is not a scalar field and cannot be a grid axis"),
                    ))
                }
                Target::Scalar | Target::Absent => {}
            }
            let values = match list {
                Value::Array(a) if a.is_empty() => {
                    return Err(err(gkey, "empty list; give at least one value".into()))
                }
                Value::Array(a) => a.clone(),
                v => {
                    return Err(err(
                        gkey,
                        format!("{v} must be a list of values, e.g. [{v}]"),
                    ))
                }
            };
            let mut labels = Vec::with_capacity(values.len());
            for (i, v) in values.iter().enumerate() {
                let vkey = format!("{gkey}[{i}]");
                if !matches!(
                    v,
                    Value::String(_) | Value::Integer(_) | Value::Float(_) | Value::Boolean(_)
                ) {
                    return Err(err(
                        vkey,
                        format!("{v} is not a scalar (a string, number or boolean)"),
                    ));
                }
                let mut t = file.base.clone();
                if insert_path(&mut t, &segs, v.clone()).is_err() {
                    return Err(err(gkey, format!("{key} is not a run-config field")));
                }
                let cfg: RunConfig = match t.try_into() {
                    Ok(c) => c,
                    Err(e) => {
                        let m = e.message().trim().to_string();
                        if m.contains("unknown field") {
                            return Err(err(
                                gkey,
                                format!("{key} is not a run-config field ({m})"),
                            ));
                        }
                        let m = m.strip_prefix(&format!("{key}: ")).unwrap_or(&m);
                        return Err(err(vkey, format!("= {v}: {key}: {m}")));
                    }
                };
                let label = if key == "system.init" {
                    format_value(v)
                } else {
                    let ser = Table::try_from(&cfg).expect("RunConfig serialises to TOML");
                    lookup(&ser, &segs)
                        .map(format_value)
                        .unwrap_or_else(|| format_value(v))
                };
                if !is_safe_label(&label) {
                    return Err(err(
                        vkey,
                        format!(
                            "= {v}: cannot be used in a folder name `{}={label}`; strings may \
                             only hold letters, digits, '.', '_', '+' and '-'",
                            segs.last().unwrap_or(&"")
                        ),
                    ));
                }
                if let Some(j) = labels.iter().position(|l| *l == label) {
                    return Err(err(
                        vkey,
                        format!("= {v} duplicates {gkey}[{j}] (both are {label})"),
                    ));
                }
                labels.push(label);
            }
            if let Some(other) = axes.iter().find(|a| a.key == key) {
                return Err(err(
                    gkey,
                    format!(
                        "names the same field ({key}) as {}",
                        grid_key_name(&other.written)
                    ),
                ));
            }
            axes.push(GridAxis {
                key,
                written: written.clone(),
                values,
                labels,
                folder_key: String::new(),
            });
        }
        axes.sort_by_key(|a| axis_rank(&a.key));
        assign_folder_keys(&mut axes);

        // ---- size
        let points = axes
            .iter()
            .try_fold(1usize, |acc, a| acc.checked_mul(a.values.len()));
        let total = points.and_then(|p| p.checked_mul(file.replicas as usize));
        let points = match (points, total) {
            (Some(p), Some(t)) if t <= MAX_RUNS => p,
            _ => {
                return Err(err(
                    "grid".into(),
                    format!("the grid times replicas exceeds {MAX_RUNS} runs; split the campaign"),
                ))
            }
        };

        // ---- resolved base (init relative to the campaign folder)
        let mut base = base_cfg;
        resolve_init(&mut base, dir);

        // ---- expansion with validation of every run config
        let mut runs = Vec::with_capacity(points * file.replicas as usize);
        // (file, box, species) → (n, φ) of an init file, read once
        type InitKey = (String, [u64; 3], [u64; 2]);
        let mut init_cache: HashMap<InitKey, (usize, f64)> = HashMap::new();
        let mut idx = vec![0usize; axes.len()];
        for _ in 0..points {
            let point_desc = if axes.is_empty() {
                "in the base config, no grid".to_string()
            } else {
                let parts: Vec<String> = axes
                    .iter()
                    .zip(&idx)
                    .map(|(a, &i)| format!("{}={}", a.key, a.labels[i]))
                    .collect();
                format!("at grid point {}", parts.join(", "))
            };
            let mut t = file.base.clone();
            for (a, &i) in axes.iter().zip(&idx) {
                let segs: Vec<&str> = a.key.split('.').collect();
                insert_path(&mut t, &segs, a.values[i].clone())
                    .expect("grid keys were checked to be run-config paths");
            }
            let mut cfg: RunConfig = t.try_into().map_err(|e: toml::de::Error| {
                err(
                    "grid".into(),
                    format!("{point_desc}: {}", e.message().trim()),
                )
            })?;
            resolve_init(&mut cfg, dir);
            // the error of a config check, named by the campaign key responsible for it
            let blame = |e: ConfigError| {
                if let Some((a, &i)) = axes.iter().zip(&idx).find(|(a, _)| a.key == e.key) {
                    err(
                        format!("{}[{i}]", grid_key_name(&a.written)),
                        format!("= {}: {}: {}", a.values[i], e.key, e.message),
                    )
                } else {
                    err(
                        format!("base.{}", e.key),
                        format!("{} ({point_desc})", e.message),
                    )
                }
            };
            cfg.validate().map_err(blame)?;
            let (particles, phi) = match (&cfg.system.init, cfg.system.box_lengths) {
                (Some(init), Some(lengths)) => {
                    if let Some(a) = axes
                        .iter()
                        .find(|a| a.key == "system.n" || a.key == "system.phi")
                    {
                        return Err(err(
                            grid_key_name(&a.written),
                            format!(
                                "{} is ignored when system.init is given (the file decides N \
                                 and the box decides phi)",
                                a.key
                            ),
                        ));
                    }
                    // φ of a file without radii depends on the species settings too
                    let ck = (
                        init.clone(),
                        lengths.map(f64::to_bits),
                        [cfg.system.size_ratio, cfg.system.large_fraction].map(f64::to_bits),
                    );
                    let (n, phi) = match init_cache.get(&ck) {
                        Some(v) => *v,
                        None => {
                            let (pos, radii) =
                                pairdrag_core::init::read_positions_csv(Path::new(init), lengths)
                                    .map_err(|e| {
                                    blame(ConfigError {
                                        key: "system.init".into(),
                                        message: e.to_string(),
                                    })
                                })?;
                            let n = pos.len();
                            let radii = radii.unwrap_or_else(|| {
                                pairdrag_core::config::species_radii(
                                    n,
                                    cfg.system.size_ratio,
                                    cfg.system.large_fraction,
                                )
                            });
                            let phi = pairdrag_core::init::volume_fraction(&radii, lengths);
                            init_cache.insert(ck, (n, phi));
                            (n, phi)
                        }
                    };
                    // 6 decimals: a computed φ, not one the user typed
                    (n, (phi * 1e6).round() / 1e6)
                }
                _ => (cfg.system.n, cfg.system.phi),
            };
            check_box(&cfg, particles, phi).map_err(blame)?;

            let mut segments = vec![
                format!("phi={}", format_f64(phi)),
                match (cfg.flow.rate_pe(), cfg.flow.shear_stress) {
                    (Some(pe), _) => format!("pe={}", format_f64(pe)),
                    (None, Some(s)) => format!("shear_stress={}", format_f64(s)),
                    (None, None) => unreachable!("rate_pe is Some without shear_stress"),
                },
                format!("n={particles}"),
            ];
            let mut grid_point = Vec::with_capacity(axes.len());
            for (a, &i) in axes.iter().zip(&idx) {
                if !LEADING.contains(&a.key.as_str()) {
                    segments.push(format!("{}={}", a.folder_key, a.labels[i]));
                }
                grid_point.push((a.key.clone(), a.labels[i].clone()));
            }
            for rep in 0..file.replicas {
                let mut segs = segments.clone();
                segs.push(format!("rep={rep}"));
                let id = segs.join("/");
                let folder: PathBuf = segs.iter().collect();
                let seed = run_seed(file.seed, &id);
                let mut c = cfg.clone();
                c.system.seed = seed;
                runs.push(RunSpec {
                    index: runs.len(),
                    id,
                    folder,
                    grid_point: grid_point.clone(),
                    replica: rep,
                    seed,
                    particles,
                    config: c,
                });
            }
            // odometer: the last axis varies fastest
            for d in (0..axes.len()).rev() {
                idx[d] += 1;
                if idx[d] < axes[d].values.len() {
                    break;
                }
                idx[d] = 0;
            }
        }
        Ok(Campaign {
            file,
            source,
            base,
            axes,
            runs,
        })
    }
}

/// 64-bit FNV-1a over `bytes` (offset basis 0xcbf29ce484222325, prime 0x100000001b3).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The seed of run `id` in a campaign with seed `campaign_seed`:
/// `hash_words(&[campaign_seed, fnv1a64(id)])`.
pub fn run_seed(campaign_seed: u64, id: &str) -> u64 {
    hash_words(&[campaign_seed, fnv1a64(id.as_bytes())])
}

pub use pairdrag_io::format_f64;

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

// ---------------------------------------------------------------------------------------------

/// What a dotted path names in the serialised default config.
enum Target {
    Scalar,
    Table,
    NotScalar,
    /// The parent table exists but the field has no default (an `Option` field such as
    /// `system.init`, or not a field at all): decided by deserialisation.
    Absent,
    NotAField,
}

fn classify(defaults: &Table, segs: &[&str]) -> Target {
    if segs.iter().any(|s| s.is_empty()) {
        return Target::NotAField;
    }
    let mut t = defaults;
    for (i, s) in segs.iter().enumerate() {
        let last = i + 1 == segs.len();
        match t.get(*s) {
            None if last && i > 0 => return Target::Absent,
            None => return Target::NotAField,
            Some(Value::Table(_)) if last => return Target::Table,
            Some(Value::Table(sub)) => t = sub,
            Some(Value::Array(_)) if last => return Target::NotScalar,
            Some(_) if last => return Target::Scalar,
            Some(_) => return Target::NotAField,
        }
    }
    Target::NotAField
}

fn lookup<'a>(t: &'a Table, segs: &[&str]) -> Option<&'a Value> {
    let (last, head) = segs.split_last()?;
    let mut t = t;
    for s in head {
        match t.get(*s)? {
            Value::Table(sub) => t = sub,
            _ => return None,
        }
    }
    t.get(*last)
}

fn insert_path(t: &mut Table, segs: &[&str], v: Value) -> Result<(), ()> {
    let (last, head) = segs.split_last().ok_or(())?;
    let mut t = t;
    for s in head {
        let e = t
            .entry(s.to_string())
            .or_insert_with(|| Value::Table(Table::new()));
        match e {
            Value::Table(sub) => t = sub,
            _ => return Err(()),
        }
    }
    t.insert(last.to_string(), v);
    Ok(())
}

/// Finds the first leaf of `table` that alone fails to deserialise as a run config:
/// (`prefix.dotted.path`, message).
fn locate_run_error(table: &Table, prefix: &str) -> Option<(String, String)> {
    fn leaves(t: &Table, path: &mut Vec<String>, out: &mut Vec<(Vec<String>, Value)>) {
        for (k, v) in t {
            path.push(k.clone());
            match v {
                Value::Table(sub) if !sub.is_empty() => leaves(sub, path, out),
                _ => out.push((path.clone(), v.clone())),
            }
            path.pop();
        }
    }
    let mut all = Vec::new();
    leaves(table, &mut Vec::new(), &mut all);
    // a leaf is tried with the table's `model.law`, which decides the keys [model] takes
    let law = match table.get("model") {
        Some(Value::Table(m)) => m.get("law").cloned(),
        _ => None,
    };
    for (path, v) in all {
        let segs: Vec<&str> = path.iter().map(String::as_str).collect();
        let mut t = Table::new();
        if let Some(law) = &law {
            insert_path(&mut t, &["model", "law"], law.clone()).ok()?;
        }
        insert_path(&mut t, &segs, v).ok()?;
        if let Err(e) = t.try_into::<RunConfig>() {
            let message = e.message().trim();
            // messages that name their own key (`model.hs_spring_k: …`) keep only the rest
            let message = match message.split_once(": ") {
                Some((key, rest)) if key == path.join(".") => rest,
                _ => message,
            };
            return Some((format!("{prefix}.{}", path.join(".")), message.to_string()));
        }
    }
    None
}

fn canonical_key(written: &str) -> Option<&str> {
    if let Some((_, c)) = ALIASES.iter().find(|(a, _)| *a == written) {
        return Some(c);
    }
    if written == "seed" {
        return Some("system.seed");
    }
    if written.contains('.') {
        Some(written)
    } else {
        None
    }
}

/// `grid.pe` or `grid."model.spring_k"` (TOML spelling of the key).
fn grid_key_name(written: &str) -> String {
    let bare = !written.is_empty()
        && written
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if bare {
        format!("grid.{written}")
    } else {
        format!("grid.{written:?}")
    }
}

/// Sort key of an axis: phi, pe, n first, then the canonical paths in byte order.
fn axis_rank(key: &str) -> (usize, String) {
    match LEADING.iter().position(|l| *l == key) {
        Some(p) => (p, String::new()),
        None => (LEADING.len(), key.to_string()),
    }
}

fn assign_folder_keys(axes: &mut [GridAxis]) {
    let last = |k: &str| k.rsplit('.').next().unwrap_or(k).to_string();
    let mut count: HashMap<String, usize> = HashMap::new();
    for name in ["phi", "pe", "shear_stress", "n", "rep"] {
        *count.entry(name.to_string()).or_default() += 1;
    }
    for a in axes.iter().filter(|a| !LEADING.contains(&a.key.as_str())) {
        *count.entry(last(&a.key)).or_default() += 1;
    }
    for a in axes.iter_mut() {
        a.folder_key = match LEADING.iter().position(|l| *l == a.key) {
            Some(p) => LEADING_FOLDERS[p].to_string(),
            None if count[&last(&a.key)] > 1 => a.key.clone(),
            None => last(&a.key),
        };
    }
}

fn resolve_init(cfg: &mut RunConfig, dir: &Path) {
    if let Some(init) = &cfg.system.init {
        cfg.system.init = Some(crate::run::resolve_path(dir, init));
    }
}

/// Mirrors the box-size check of `Simulation::new`: the box must exceed
/// 2 (1 + cutoff + skin) so the minimum image is unique.
/// The core's box check, on the box the run will have: the init file's, or the generator's
/// cubic box for n spheres of the configured species at φ.
fn check_box(cfg: &RunConfig, n: usize, phi: f64) -> Result<(), ConfigError> {
    let radii =
        pairdrag_core::config::species_radii(n, cfg.system.size_ratio, cfg.system.large_fraction);
    let lengths = match cfg.system.box_lengths {
        Some(b) if cfg.system.init.is_some() => b,
        _ => [pairdrag_core::init::cubic_box_length_for(&radii, phi); 3],
    };
    pairdrag_core::sim::check_box(cfg, lengths, &radii)
}

fn format_value(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Integer(i) => i.to_string(),
        Value::Float(f) => format_f64(*f),
        Value::Boolean(b) => b.to_string(),
        other => other.to_string(),
    }
}

fn is_safe_name(s: &str) -> bool {
    !s.is_empty()
        && s != "."
        && s != ".."
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'))
}

fn is_safe_label(s: &str) -> bool {
    !s.is_empty()
        && s != "."
        && s != ".."
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-' | '+'))
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// JSON with sorted object keys and no whitespace, independent of the map's own order.
fn write_json(v: &Value, out: &mut String) {
    let quote = |s: &str| serde_json::to_string(s).expect("strings serialise");
    match v {
        Value::String(s) => out.push_str(&quote(s)),
        Value::Integer(i) => out.push_str(&i.to_string()),
        Value::Float(f) if f.is_finite() => {
            out.push_str(&serde_json::to_string(f).expect("finite floats serialise"))
        }
        Value::Float(f) => out.push_str(&quote(&format!("{f}"))),
        Value::Boolean(b) => out.push_str(if *b { "true" } else { "false" }),
        Value::Datetime(d) => out.push_str(&quote(&d.to_string())),
        Value::Array(a) => {
            out.push('[');
            for (i, x) in a.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                write_json(x, out);
            }
            out.push(']');
        }
        Value::Table(t) => {
            let keys: BTreeSet<&String> = t.keys().collect();
            out.push('{');
            for (i, k) in keys.into_iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&quote(k));
                out.push(':');
                write_json(&t[k.as_str()], out);
            }
            out.push('}');
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn campaign(text: &str) -> Campaign {
        Campaign::from_toml(text, "test.toml").unwrap_or_else(|e| panic!("{e}"))
    }

    fn reject(text: &str) -> CampaignError {
        match Campaign::from_toml(text, "test.toml") {
            Ok(c) => panic!(
                "accepted: {:?}",
                c.runs().iter().map(|r| &r.id).collect::<Vec<_>>()
            ),
            Err(e) => e,
        }
    }

    const HEAD: &str = "name = \"t\"\nreplicas = 2\nseed = 7\n";

    /// A stress-controlled grid puts `shear_stress=` where rate control has `pe=`; giving a
    /// Péclet number as well is refused with the key named.
    #[test]
    fn stress_controlled_grid() {
        let c = campaign(&format!(
            "{HEAD}[grid]\nshear_stress = [150.0, 2000.0]\nn = [100]\n"
        ));
        let runs = c.expand();
        assert_eq!(runs.len(), 4);
        assert_eq!(runs[0].id, "phi=0.54/shear_stress=150/n=100/rep=0");
        assert_eq!(runs[3].id, "phi=0.54/shear_stress=2000/n=100/rep=1");
        assert!(runs.iter().all(|r| r.config.flow.pe.is_none()));
        assert_eq!(runs[2].config.flow.shear_stress, Some(2000.0));
        let e = reject(&format!(
            "{HEAD}[grid]\nshear_stress = [150.0]\n[base.flow]\npe = 100.0\n"
        ));
        assert!(e.to_string().contains("shear_stress"), "{e}");
    }

    #[test]
    fn expansion_order_and_count() {
        let c = campaign(&format!(
            "{HEAD}[grid]\npe = [100, 1000, 3000]\nphi = [0.5, 0.54]\n"
        ));
        let runs = c.expand();
        assert_eq!(runs.len(), 12);
        let keys: Vec<&str> = c.axes.iter().map(|a| a.key.as_str()).collect();
        assert_eq!(keys, ["system.phi", "flow.pe"]);
        let got: Vec<(f64, f64, u32)> = runs
            .iter()
            .map(|r| (r.config.system.phi, r.config.flow.pe.unwrap(), r.replica))
            .collect();
        let mut want = Vec::new();
        for phi in [0.5, 0.54] {
            for pe in [100.0, 1000.0, 3000.0] {
                for rep in 0..2 {
                    want.push((phi, pe, rep));
                }
            }
        }
        assert_eq!(got, want);
        for (i, r) in runs.iter().enumerate() {
            assert_eq!(r.index, i);
            assert_eq!(r.config.system.seed, r.seed);
        }
        assert_eq!(
            runs[3].grid_point,
            vec![
                ("system.phi".to_string(), "0.5".to_string()),
                ("flow.pe".to_string(), "1000".to_string())
            ]
        );
    }

    #[test]
    fn other_keys_sort_after_phi_pe_n() {
        let c = campaign(&format!(
            "{HEAD}[grid]\n\"run.strain\" = [2.0, 3.0]\n\"model.spring_k\" = [1e5]\nn = [200]\n\
             \"flow.pe\" = [1000]\n"
        ));
        let keys: Vec<&str> = c.axes.iter().map(|a| a.key.as_str()).collect();
        assert_eq!(
            keys,
            ["flow.pe", "system.n", "model.spring_k", "run.strain"]
        );
        let ids: Vec<&str> = c.runs().iter().map(|r| r.id.as_str()).collect();
        assert_eq!(
            ids,
            [
                "phi=0.54/pe=1000/n=200/spring_k=100000/strain=2/rep=0",
                "phi=0.54/pe=1000/n=200/spring_k=100000/strain=2/rep=1",
                "phi=0.54/pe=1000/n=200/spring_k=100000/strain=3/rep=0",
                "phi=0.54/pe=1000/n=200/spring_k=100000/strain=3/rep=1",
            ]
        );
        assert_eq!(c.runs()[2].config.run.strain, 3.0);
    }

    #[test]
    fn folder_names_are_hive_style() {
        let c = campaign("name = \"q\"\nreplicas = 1\nseed = 1\n[grid]\npe = [1000]\n");
        let r = &c.runs()[0];
        assert_eq!(r.id, "phi=0.54/pe=1000/n=200/rep=0");
        assert_eq!(
            r.folder,
            Path::new("phi=0.54")
                .join("pe=1000")
                .join("n=200")
                .join("rep=0")
        );
        // no grid at all: one point, still phi/pe/n from the base
        let c = campaign("name = \"q\"\nreplicas = 1\nseed = 1\n[base]\nsystem.n = 300\n");
        assert_eq!(c.runs()[0].id, "phi=0.54/pe=1000/n=300/rep=0");
        // strings and booleans
        let c = campaign(
            "name = \"q\"\nreplicas = 1\nseed = 1\n[grid]\n\"model.law\" = [\"coated\", \
             \"hard_sphere\"]\n\"model.brownian\" = [false]\n",
        );
        assert_eq!(
            c.runs()[1].id,
            "phi=0.54/pe=1000/n=200/brownian=false/law=hard_sphere/rep=0"
        );
    }

    #[test]
    fn seeds_are_stable_under_grid_growth() {
        let a = campaign(&format!("{HEAD}[grid]\npe = [100, 1000]\n"));
        let b = campaign(&format!("{HEAD}[grid]\npe = [100, 300, 1000]\n"));
        let seeds_b: HashMap<&str, u64> =
            b.runs().iter().map(|r| (r.id.as_str(), r.seed)).collect();
        for r in a.runs() {
            assert_eq!(seeds_b[r.id.as_str()], r.seed, "{}", r.id);
        }
        let all: BTreeSet<u64> = b.runs().iter().map(|r| r.seed).collect();
        assert_eq!(all.len(), b.len(), "every run has its own seed");
        assert_ne!(a.runs()[0].seed, a.runs()[1].seed, "replicas differ");
        assert_eq!(
            a.runs()[0].seed,
            hash_words(&[7, fnv1a64(b"phi=0.54/pe=100/n=200/rep=0")])
        );
        // another campaign seed changes every run seed
        let c = campaign("name = \"t\"\nreplicas = 2\nseed = 8\n[grid]\npe = [100, 1000]\n");
        assert_ne!(a.runs()[0].seed, c.runs()[0].seed);
    }

    #[test]
    fn fnv1a64_known_values() {
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn rejections_name_the_key() {
        let cases: &[(&str, &str)] = &[
            ("name = \"t\"\nreplicas = 1\nseed = 1\nfoo = 1\n", "foo"),
            ("name = \"t\"\nreplicas = 0\nseed = 1\n", "replicas"),
            ("name = \"t\"\nreplicas = 1\nseed = -1\n", "seed"),
            ("name = \"a/b\"\nreplicas = 1\nseed = 1\n", "name"),
            ("name = \"\"\nreplicas = 1\nseed = 1\n", "name"),
            ("replicas = 1\nseed = 1\n", "name"),
            ("name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\npe = []\n", "grid.pe"),
            ("name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nfoo = [1]\n", "grid.foo"),
            (
                "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\n\"model.nonexistent\" = [1]\n",
                "grid.\"model.nonexistent\"",
            ),
            (
                "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\n\"nosection.x\" = [1]\n",
                "grid.\"nosection.x\"",
            ),
            (
                "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\n\"model.cutoff.x\" = [1]\n",
                "grid.\"model.cutoff.x\"",
            ),
            ("name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nmodel = [1]\n", "grid.model"),
            (
                "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\n\"model.x\" = [1]\n",
                "grid.\"model.x\"",
            ),
            ("name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nseed = [1, 2]\n", "grid.seed"),
            (
                "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\n\"system.seed\" = [1]\n",
                "grid.\"system.seed\"",
            ),
            ("name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\npe = 100\n", "grid.pe"),
            (
                "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\npe = [100, [1]]\n",
                "grid.pe[1]",
            ),
            (
                "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\npe = [100, {a = 1}]\n",
                "grid.pe[1]",
            ),
            ("name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nn = [200, 0.5]\n", "grid.n[1]"),
            (
                "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\npe = [100, 100.0]\n",
                "grid.pe[1]",
            ),
            (
                "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nphi = [0.5]\n\"system.phi\" = [0.4]\n",
                "grid.",
            ),
            (
                "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\npe = [100, -1, 1000]\n",
                "grid.pe[1]",
            ),
            (
                "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\n\"model.coat_thickness\" = [0.01, 0.2]\n",
                "grid.\"model.coat_thickness\"[1]",
            ),
            ("name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nn = [2]\n", "grid.n[0]"),
            ("name = \"t\"\nreplicas = 1\nseed = 1\n[base]\nsystem.phii = 0.5\n", "base.system.phii"),
            ("name = \"t\"\nreplicas = 1\nseed = 1\n[base]\nfoo.x = 0.5\n", "base.foo.x"),
            ("name = \"t\"\nreplicas = 1\nseed = 1\n[base]\nflow.pe = \"x\"\n", "base.flow.pe"),
            ("name = \"t\"\nreplicas = 1\nseed = 1\n[base]\nmodel.cutoff = 5.0\n", "base.model.cutoff"),
            ("name = \"t\"\nreplicas = 1\nseed = 1\n[base]\nsystem.seed = 3\n", "base.system.seed"),
            ("name = \"t\"\nreplicas = 1\nseed = 1\n[base]\nrun.strain = 0.5\n", "base.run.warmup_strain"),
            ("name = \"t\"\nreplicas = 1\nseed = 1\n[base\n", "toml"),
        ];
        for (text, key) in cases {
            let e = reject(text);
            let k = e.key().unwrap();
            assert!(k.starts_with(key), "{text:?}: expected key {key}, got {e}");
            let shown = e.to_string();
            assert!(shown.starts_with("test.toml: "), "{shown}");
        }
    }

    #[test]
    fn out_of_range_grid_value_names_grid_and_config_key() {
        let e = reject(&format!("{HEAD}[grid]\nphi = [0.54, 0.7]\npe = [100]\n"));
        assert_eq!(e.key(), Some("grid.phi[1]"));
        let s = e.to_string();
        assert!(s.contains("system.phi") && s.contains("0.7"), "{s}");
        // a bad combination blamed on a base key names the grid point
        let e = reject(&format!(
            "{HEAD}[grid]\n\"model.cutoff\" = [0.25, 0.01]\n[base]\n\
             model.law = \"hard_sphere\"\nmodel.hs_spring_range = 0.02\n"
        ));
        assert_eq!(e.key(), Some("base.model.hs_spring_range"));
        assert!(e.to_string().contains("model.cutoff=0.01"), "{e}");
        // a key of the other pair law, in the base or on the grid
        let e = reject(&format!("{HEAD}[base]\nmodel.hs_spring_k = 1e6\n"));
        assert_eq!(e.key(), Some("base.model.hs_spring_k"));
        assert!(
            e.to_string().contains("set model.law = \"hard_sphere\""),
            "{e}"
        );
        let e = reject(&format!(
            "{HEAD}[grid]\n\"model.spring_k\" = [1e5]\n[base]\nmodel.law = \"hard_sphere\"\n"
        ));
        assert_eq!(e.key(), Some("grid.\"model.spring_k\"[0]"));
        assert!(e.to_string().contains("a key of law = \"coated\""), "{e}");
    }

    #[test]
    fn unknown_top_level_key_message_lists_allowed() {
        let e = reject("name = \"t\"\nreplicas = 1\nseed = 1\nreplica = 2\n");
        assert_eq!(e.key(), Some("replica"));
        assert!(e.to_string().contains("replicas"), "{e}");
    }

    #[test]
    fn shard_parsing_and_union() {
        assert_eq!("1/4".parse::<Shard>().unwrap(), Shard { k: 1, n: 4 });
        assert_eq!("0/1".parse::<Shard>().unwrap(), Shard::ALL);
        for bad in ["4/4", "5/4", "0/0", "1", "a/2", "1/b", "-1/2", ""] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        assert_eq!(Shard { k: 2, n: 3 }.to_string(), "2/3");
        let c = campaign(&format!(
            "{HEAD}[grid]\npe = [100, 1000, 3000]\nphi = [0.5, 0.54]\n"
        ));
        for n in 1..=5 {
            let mut seen = vec![0usize; c.len()];
            for k in 0..n {
                let s: Shard = format!("{k}/{n}").parse().unwrap();
                for r in c.runs().iter().filter(|r| s.contains(r.index)) {
                    seen[r.index] += 1;
                }
            }
            assert!(seen.iter().all(|&x| x == 1), "n = {n}: {seen:?}");
        }
    }

    #[test]
    fn canonical_text_ignores_formatting() {
        let a = "# quick\nname = \"t\"\nreplicas = 2\nseed = 7\n\n[grid]\nphi = [0.54]\n\
                 pe = [100, 1000]\n\n[base]\nrun.strain = 2.0\nmodel.spring_k = 1e5\n";
        let b = "seed=7\nreplicas=2\nname=\"t\"   # same campaign\n[base.model]\nspring_k = 1e5\n\
                 [base.run]\nstrain = 2.0\n[grid]\npe = [ 100,\n 1000 ]\n\"system.phi\" = [0.54]\n";
        let ca = campaign(a);
        let cb = campaign(b);
        assert_eq!(ca.canonical_text(), cb.canonical_text());
        let c = campaign(&a.replace("seed = 7", "seed = 8"));
        assert_ne!(ca.canonical_text(), c.canonical_text());
        let d = campaign(&a.replace("pe = [100, 1000]", "pe = [100, 1000, 3000]"));
        assert_ne!(ca.canonical_text(), d.canonical_text());
        // reading back without validation gives the same text
        let f = CampaignFile::from_toml(b, "copy.toml").unwrap();
        assert_eq!(f.canonical_text(), ca.canonical_text());
    }

    #[test]
    fn load_resolves_init_against_the_campaign_folder() {
        let dir = tempfile::tempdir().unwrap();
        let mut csv = String::from("x,y,z\n");
        for i in 0..3 {
            for j in 0..3 {
                for k in 0..3 {
                    csv.push_str(&format!(
                        "{},{},{}\n",
                        2.0 * i as f64,
                        2.0 * j as f64,
                        2.0 * k as f64
                    ));
                }
            }
        }
        std::fs::write(dir.path().join("start.csv"), csv).unwrap();
        let path = dir.path().join("c.toml");
        std::fs::write(
            &path,
            "name = \"init\"\nreplicas = 1\nseed = 1\n[grid]\npe = [10]\n[base]\n\
             system.init = \"start.csv\"\nsystem.box = [6.0, 6.0, 6.0]\n",
        )
        .unwrap();
        let c = Campaign::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let r = &c.runs()[0];
        assert_eq!(
            r.config.system.init.as_deref(),
            Some(dir.path().join("start.csv").to_string_lossy().as_ref())
        );
        assert_eq!(r.particles, 27);
        let phi = 27.0 * std::f64::consts::PI / (6.0 * 216.0);
        assert_eq!(
            r.id,
            format!("phi={}/pe=10/n=27/rep=0", (phi * 1e6).round() / 1e6)
        );
        // a missing file is an error before anything runs
        std::fs::remove_file(dir.path().join("start.csv")).unwrap();
        let e = Campaign::load(&path).unwrap_err();
        assert_eq!(e.key(), Some("base.system.init"), "{e}");
        let e = Campaign::load(&dir.path().join("absent.toml")).unwrap_err();
        assert!(e.to_string().contains("absent.toml"), "{e}");
    }
}
