//! One state point end to end: config → simulation → run folder.
//!
//! Order of work, chosen so that bad input leaves nothing behind: parse and validate the
//! config, build the initial configuration, and only then create the output folder. A run
//! that fails later (overlap, non-finite value, I/O error) still closes its Parquet files so
//! that everything written so far is readable, writes summary.json with `status = "failed"`
//! and the message, and writes no DONE.

use pairdrag_core::config::{PeConvention, RunConfig};
use pairdrag_core::summary::{Estimate, SummaryAccumulator};
use pairdrag_core::{Observer, ObserverError, Sample, SimError, Simulation};
use pairdrag_io::{standard_metadata, write_done, write_json_atomic, RunWriters, WriterOptions};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Why a run did not finish. `BadInput` maps to exit code 2, the rest to 1.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{0}")]
    BadInput(String),
    #[error("run {dir} failed: {message}")]
    Failed { dir: PathBuf, message: String },
}

impl RunError {
    pub fn exit_code(&self) -> i32 {
        match self {
            RunError::BadInput(_) => 2,
            RunError::Failed { .. } => 1,
        }
    }
}

/// Reads and validates a run config. Relative `system.init` paths are resolved against the
/// config file's folder.
pub fn load_config(path: &Path) -> Result<RunConfig, RunError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| RunError::BadInput(format!("{}: cannot read: {e}", path.display())))?;
    let mut cfg = RunConfig::from_toml(&text)
        .map_err(|e| RunError::BadInput(format!("{}: {}", path.display(), e.message.trim())))?;
    if let Some(init) = &cfg.system.init {
        let p = Path::new(init);
        if p.is_relative() {
            let base = path.parent().unwrap_or(Path::new("."));
            cfg.system.init = Some(base.join(p).to_string_lossy().into_owned());
        }
    }
    cfg.validate()
        .map_err(|e| RunError::BadInput(format!("{}: {e}", path.display())))?;
    Ok(cfg)
}

pub fn pe_convention_name(c: PeConvention) -> &'static str {
    match c {
        PeConvention::SixPiEtaA3 => "6pi_eta_a3",
        PeConvention::EtaA3 => "eta_a3",
        PeConvention::EtaD3 => "eta_d3",
    }
}

#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Threads of this run's rayon pool (0 = rayon's default).
    pub threads: usize,
}

/// run.json: what was run, by what, when.
#[derive(Serialize)]
struct RunRecord<'a> {
    config: &'a RunConfig,
    seed: u64,
    shear_rate: f64,
    pe_convention: &'static str,
    pe_definition: &'static str,
    n: usize,
    phi: f64,
    box_lengths: [f64; 3],
    program: &'static str,
    version: &'static str,
    git_commit: &'static str,
    threads: usize,
    start_unix_seconds: u64,
    units: Units,
}

#[derive(Serialize)]
struct Units {
    length: &'static str,
    force: &'static str,
    time: &'static str,
    stress: &'static str,
}

const UNITS: Units = Units {
    length: "d",
    force: "kT/d",
    time: "6 pi eta a^3 / kT",
    stress: "kT/d^3",
};

/// summary.json (design.md §5 field names, plus errors and cost figures).
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    pub status: String,
    pub error: Option<String>,
    pub viscosity: f64,
    pub viscosity_err: f64,
    pub relative_viscosity: f64,
    pub relative_viscosity_err: f64,
    /// σxy/Pe with the stress in kT/a³ (8 times smaller), physics.md §1.3.
    pub viscosity_kt_per_a3: f64,
    pub n1_over_pe: f64,
    pub n1_over_pe_err: f64,
    pub n2_over_pe: f64,
    pub n2_over_pe_err: f64,
    pub brownian_viscosity: f64,
    pub contact_fraction: f64,
    pub contact_fraction_err: f64,
    pub contact_coordination: f64,
    pub contact_coordination_err: f64,
    pub bonds_per_particle: f64,
    /// Background-drag power over shear power σxy·γ̇ (should be ≪ 1, physics.md §4).
    pub background_drag_power_fraction: f64,
    pub production_samples: usize,
    pub warmup_strain: f64,
    pub strain: f64,
    pub steps: u64,
    pub rejected_steps: u64,
    pub solves: u64,
    pub cg_iterations_per_solve: f64,
    pub steps_per_strain: f64,
    pub wall_seconds: f64,
    pub wall_seconds_per_strain: f64,
    pub threads: usize,
    pub pe: f64,
    pub n: usize,
    pub phi: f64,
}

fn est(e: Estimate) -> (f64, f64) {
    (e.mean, e.err)
}

/// Counts samples for progress reporting and forwards them.
struct Tee<'a> {
    writers: &'a mut RunWriters,
    summary: &'a mut SummaryAccumulator,
    progress: &'a mut (dyn Observer + Send),
}

impl Observer for Tee<'_> {
    fn sample(&mut self, s: &Sample) -> Result<(), ObserverError> {
        self.writers.sample(s)?;
        self.summary.sample(s)?;
        self.progress.sample(s)
    }
}

/// Runs one state point into `out` (which must be absent or empty). `progress` sees every
/// sample (pass `&mut ()` for none).
pub fn run_point(
    cfg: &RunConfig,
    out: &Path,
    opts: &RunOptions,
    progress: &mut (dyn Observer + Send),
) -> Result<RunSummary, RunError> {
    cfg.validate()
        .map_err(|e| RunError::BadInput(e.to_string()))?;
    if out.exists() {
        let non_empty = std::fs::read_dir(out)
            .map_err(|e| {
                RunError::BadInput(format!("{}: cannot read output folder: {e}", out.display()))
            })?
            .next()
            .is_some();
        if non_empty {
            return Err(RunError::BadInput(format!(
                "{}: output folder is not empty; choose a new folder (nothing was written)",
                out.display()
            )));
        }
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .map_err(|e| RunError::BadInput(format!("--threads {}: {e}", opts.threads)))?;
    let threads = pool.current_num_threads();
    let start = Instant::now();
    let mut sim = pool
        .install(|| Simulation::new(cfg))
        .map_err(|e| RunError::BadInput(e.to_string()))?;
    let created = !out.exists();
    std::fs::create_dir_all(out).map_err(|e| {
        RunError::BadInput(format!(
            "{}: cannot create output folder: {e}",
            out.display()
        ))
    })?;
    let cleanup = |msg: String| {
        if created {
            let _ = std::fs::remove_dir_all(out);
        }
        RunError::BadInput(msg)
    };
    let config_json = serde_json::to_string(cfg).expect("config serialises");
    let record = RunRecord {
        config: cfg,
        seed: cfg.system.seed,
        shear_rate: sim.shear_rate(),
        pe_convention: pe_convention_name(cfg.flow.pe_convention),
        pe_definition: cfg.flow.pe_convention.describe(),
        n: sim.n_particles(),
        phi: sim.volume_fraction(),
        box_lengths: sim.box_lengths(),
        program: "pairdrag",
        version: env!("CARGO_PKG_VERSION"),
        git_commit: env!("PAIRDRAG_GIT_COMMIT"),
        threads,
        start_unix_seconds: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0),
        units: UNITS,
    };
    write_json_atomic(&out.join("run.json"), &record).map_err(|e| cleanup(e.to_string()))?;
    let meta = standard_metadata(&config_json, pe_convention_name(cfg.flow.pe_convention));
    let mut writers = RunWriters::create(out, &WriterOptions::from_output(&cfg.output, meta))
        .map_err(|e| cleanup(e.to_string()))?;
    let mut summary = SummaryAccumulator::new(cfg.run.warmup_strain, sim.n_particles());
    let result = pool.install(|| {
        sim.run(&mut Tee {
            writers: &mut writers,
            summary: &mut summary,
            progress,
        })
    });
    // close the files whatever happened, so what was written stays readable
    let closed = writers.finish();
    let wall = start.elapsed().as_secs_f64();
    let error: Option<String> = match (&result, &closed) {
        (Err(e), _) => Some(e.to_string()),
        (Ok(_), Err(e)) => Some(e.to_string()),
        _ => None,
    };
    let stats = sim.stats();
    let nums = summary.numbers();
    let (viscosity, viscosity_err) = est(nums.viscosity);
    let (relative_viscosity, relative_viscosity_err) = est(nums.relative_viscosity);
    let (n1_over_pe, n1_over_pe_err) = est(nums.n1_over_pe);
    let (n2_over_pe, n2_over_pe_err) = est(nums.n2_over_pe);
    let (contact_fraction, contact_fraction_err) = est(nums.contact_fraction);
    let (contact_coordination, contact_coordination_err) = est(nums.contact_coordination);
    let strain = sim.strain();
    let s = RunSummary {
        status: if error.is_none() { "done" } else { "failed" }.into(),
        error: error.clone(),
        viscosity,
        viscosity_err,
        relative_viscosity,
        relative_viscosity_err,
        viscosity_kt_per_a3: viscosity * pairdrag_core::units::STRESS_D3_TO_A3,
        n1_over_pe,
        n1_over_pe_err,
        n2_over_pe,
        n2_over_pe_err,
        brownian_viscosity: nums.brownian_viscosity.mean,
        contact_fraction,
        contact_fraction_err,
        contact_coordination,
        contact_coordination_err,
        bonds_per_particle: nums.bonds_per_particle.mean,
        background_drag_power_fraction: nums.background_drag_power_fraction,
        production_samples: nums.samples,
        warmup_strain: cfg.run.warmup_strain,
        strain,
        steps: stats.steps,
        rejected_steps: stats.rejected_steps,
        solves: stats.solves,
        cg_iterations_per_solve: stats.cg_iterations as f64 / (stats.solves.max(1)) as f64,
        steps_per_strain: stats.steps as f64 / strain.max(f64::MIN_POSITIVE),
        wall_seconds: wall,
        wall_seconds_per_strain: wall / strain.max(f64::MIN_POSITIVE),
        threads,
        pe: sim.shear_rate(),
        n: sim.n_particles(),
        phi: sim.volume_fraction(),
    };
    let failed = |message: String| RunError::Failed {
        dir: out.to_path_buf(),
        message,
    };
    write_json_atomic(&out.join("summary.json"), &s).map_err(|e| failed(e.to_string()))?;
    if let Some(message) = error {
        return Err(failed(message));
    }
    write_done(out).map_err(|e| failed(e.to_string()))?;
    Ok(s)
}

/// Whether a simulation error is the user's input rather than the run's dynamics.
pub fn is_input_error(e: &SimError) -> bool {
    matches!(e, SimError::Config(_) | SimError::Init(_))
}
