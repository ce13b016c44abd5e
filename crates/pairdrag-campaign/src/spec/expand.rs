//! The expansion: every grid point's run config, validated, and its replicas as runs.

use super::axes::{grid_key_name, GridAxis, LEADING};
use super::error::{invalid, CampaignError};
use super::file::CampaignFile;
use super::seed::run_seed;
use super::table::insert_path;
use pairdrag_core::config::{ConfigError, RunConfig};
use pairdrag_io::format_f64;
use serde::Serialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// One run of the expansion.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunSpec {
    /// Position in [`Campaign::expand`](super::Campaign::expand) (the same on every machine).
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
    /// Number of spheres: `system.n`, or the number of particles in `system.init` or in the
    /// frame of `system.start_from`.
    pub particles: usize,
    /// The resolved, validated run config (seed set, `system.init` and `system.start_from`
    /// resolved, a `start_from` run's box recorded).
    pub config: RunConfig,
}

/// (file, box, species) → (n, φ) of an init file, read once
type InitKey = (String, [u64; 3], [u64; 2]);
type InitCache = HashMap<InitKey, (usize, f64)>;

/// All runs of the `points` grid points of `axes` (odometer order, replicas innermost), each
/// run config validated; relative init paths resolve against `dir`.
pub(super) fn expand_runs(
    file: &CampaignFile,
    axes: &[GridAxis],
    points: usize,
    dir: &Path,
    source: &str,
) -> Result<Vec<RunSpec>, CampaignError> {
    // a grid key would silently replace the same key of [base]
    for a in axes {
        let segs: Vec<&str> = a.key.split('.').collect();
        if super::table::lookup(&file.base, &segs).is_some() {
            return Err(invalid(
                source,
                grid_key_name(&a.written),
                format!("{} is given in [base] too; keep one of them", a.key),
            ));
        }
    }
    let mut runs = Vec::with_capacity(points * file.replicas as usize);
    let mut init_cache = InitCache::new();
    let mut idx = vec![0usize; axes.len()];
    for _ in 0..points {
        let point = GridPoint {
            axes,
            idx: &idx,
            desc: point_desc(axes, &idx),
            source,
        };
        let mut cfg = point.config(&file.base, dir)?;
        cfg.validate().map_err(|e| point.blame(e))?;
        let (particles, phi) = match crate::run::resolve_start(&mut cfg) {
            Ok(Some(last)) => point.start_size(&cfg, &last)?,
            Ok(None) => {
                let (particles, phi) = point.size(&cfg, &mut init_cache)?;
                cfg.system.n = pairdrag_core::config::n_of_file(&cfg, particles)
                    .map_err(|e| invalid(source, format!("base.{}", e.key), e.message))?;
                check_box(&cfg, particles, phi).map_err(|e| point.blame(e))?;
                (particles, phi)
            }
            Err(e) => return Err(point.blame(e)),
        };
        let (segments, grid_point) = point.folder(&cfg, phi, particles);
        push_replicas(&mut runs, file, &cfg, &segments, &grid_point, particles);
        next_point(&mut idx, axes);
    }
    Ok(runs)
}

/// One grid point: the axes, the value index on each, and how messages name it.
struct GridPoint<'a> {
    axes: &'a [GridAxis],
    idx: &'a [usize],
    desc: String,
    source: &'a str,
}

/// `at grid point system.phi=0.54, flow.pe=100` (or the base config's name when no grid).
fn point_desc(axes: &[GridAxis], idx: &[usize]) -> String {
    if axes.is_empty() {
        "in the base config, no grid".to_string()
    } else {
        let parts: Vec<String> = axes
            .iter()
            .zip(idx)
            .map(|(a, &i)| format!("{}={}", a.key, a.labels[i]))
            .collect();
        format!("at grid point {}", parts.join(", "))
    }
}

impl GridPoint<'_> {
    /// The point's run config: `[base]` with the point's values set, init resolved.
    fn config(&self, base: &toml::Table, dir: &Path) -> Result<RunConfig, CampaignError> {
        let mut t = base.clone();
        for (a, &i) in self.axes.iter().zip(self.idx) {
            let segs: Vec<&str> = a.key.split('.').collect();
            insert_path(&mut t, &segs, a.values[i].clone())
                .expect("grid keys were checked to be run-config paths");
        }
        let mut cfg: RunConfig = t.try_into().map_err(|e: toml::de::Error| {
            invalid(
                self.source,
                "grid",
                format!("{}: {}", self.desc, e.message().trim()),
            )
        })?;
        crate::run::resolve_paths(&mut cfg, dir);
        Ok(cfg)
    }

    /// The error of a config check, named by the campaign key responsible for it.
    fn blame(&self, e: ConfigError) -> CampaignError {
        if let Some((a, &i)) = self.axes.iter().zip(self.idx).find(|(a, _)| a.key == e.key) {
            invalid(
                self.source,
                format!("{}[{i}]", grid_key_name(&a.written)),
                format!("= {}: {}: {}", a.values[i], e.key, e.message),
            )
        } else {
            invalid(
                self.source,
                format!("base.{}", e.key),
                format!("{} ({})", e.message, self.desc),
            )
        }
    }

    /// (N, φ) of the run: the config's, or those of its init file and box.
    fn size(&self, cfg: &RunConfig, cache: &mut InitCache) -> Result<(usize, f64), CampaignError> {
        match (&cfg.system.init, cfg.system.box_lengths) {
            (Some(init), Some(lengths)) => self.init_size(cfg, init, lengths, cache),
            _ => Ok((cfg.system.n, cfg.system.phi)),
        }
    }

    /// A grid on n or phi is refused when a file (`file_key`) decides them.
    fn refuse_size_axes(&self, file_key: &str) -> Result<(), CampaignError> {
        if let Some(a) = self
            .axes
            .iter()
            .find(|a| a.key == "system.n" || a.key == "system.phi")
        {
            return Err(invalid(
                self.source,
                grid_key_name(&a.written),
                format!(
                    "{} is ignored when {file_key} is given (the file decides N \
                     and the box decides phi)",
                    a.key
                ),
            ));
        }
        Ok(())
    }

    /// (N, φ) of a run started from another run's frame (φ to 6 decimals), with the box
    /// checked for the frame's radii.
    fn start_size(
        &self,
        cfg: &RunConfig,
        last: &pairdrag_io::LastFrame,
    ) -> Result<(usize, f64), CampaignError> {
        self.refuse_size_axes("system.start_from")?;
        let s = &last.start;
        pairdrag_core::sim::check_box(cfg, s.lengths, &s.radii).map_err(|e| self.blame(e))?;
        let phi = pairdrag_core::init::volume_fraction(&s.radii, s.lengths);
        Ok((s.positions.len(), (phi * 1e6).round() / 1e6))
    }

    /// (N, φ) of an init file in its box (φ to 6 decimals); a grid on n or phi is refused,
    /// since the file decides them.
    fn init_size(
        &self,
        cfg: &RunConfig,
        init: &str,
        lengths: [f64; 3],
        cache: &mut InitCache,
    ) -> Result<(usize, f64), CampaignError> {
        self.refuse_size_axes("system.init")?;
        // φ of a file without radii depends on the species settings too
        let ck = (
            init.to_string(),
            lengths.map(f64::to_bits),
            [cfg.system.size_ratio, cfg.system.large_fraction].map(f64::to_bits),
        );
        let (n, phi) = match cache.get(&ck) {
            Some(v) => *v,
            None => {
                let (pos, radii) =
                    pairdrag_core::init::read_positions_csv(Path::new(init), lengths).map_err(
                        |e| {
                            self.blame(ConfigError {
                                key: "system.init".into(),
                                message: e.to_string(),
                            })
                        },
                    )?;
                let n = pos.len();
                let radii = radii.unwrap_or_else(|| {
                    pairdrag_core::config::species_radii(
                        n,
                        cfg.system.size_ratio,
                        cfg.system.large_fraction,
                    )
                });
                let phi = pairdrag_core::init::volume_fraction(&radii, lengths);
                cache.insert(ck, (n, phi));
                (n, phi)
            }
        };
        // 6 decimals: a computed φ, not one the user typed
        Ok((n, (phi * 1e6).round() / 1e6))
    }

    /// The point's folder segments (phi, pe or shear_stress, n, then the other axes) and its
    /// (key, label) pairs.
    fn folder(
        &self,
        cfg: &RunConfig,
        phi: f64,
        particles: usize,
    ) -> (Vec<String>, Vec<(String, String)>) {
        let mut segments = vec![
            format!("phi={}", format_f64(phi)),
            match (cfg.flow.rate_pe(), cfg.flow.shear_stress) {
                (Some(pe), _) => format!("pe={}", format_f64(pe)),
                (None, Some(s)) => format!("shear_stress={}", format_f64(s)),
                (None, None) => unreachable!("rate_pe is Some without shear_stress"),
            },
            format!("n={particles}"),
        ];
        let mut grid_point = Vec::with_capacity(self.axes.len());
        for (a, &i) in self.axes.iter().zip(self.idx) {
            if !LEADING.contains(&a.key.as_str()) {
                segments.push(format!("{}={}", a.folder_key, a.labels[i]));
            }
            grid_point.push((a.key.clone(), a.labels[i].clone()));
        }
        (segments, grid_point)
    }
}

/// The point's replicas as runs, each with its own id and seed.
fn push_replicas(
    runs: &mut Vec<RunSpec>,
    file: &CampaignFile,
    cfg: &RunConfig,
    segments: &[String],
    grid_point: &[(String, String)],
    particles: usize,
) {
    for rep in 0..file.replicas {
        let mut segs = segments.to_vec();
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
            grid_point: grid_point.to_vec(),
            replica: rep,
            seed,
            particles,
            config: c,
        });
    }
}

/// The odometer: the last axis varies fastest.
fn next_point(idx: &mut [usize], axes: &[GridAxis]) {
    for d in (0..axes.len()).rev() {
        idx[d] += 1;
        if idx[d] < axes[d].values.len() {
            break;
        }
        idx[d] = 0;
    }
}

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
