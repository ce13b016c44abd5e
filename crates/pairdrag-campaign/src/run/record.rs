//! run.json and summary.json: what was run, and what it measured and cost.

use pairdrag_core::config::{PeConvention, RunConfig};
use pairdrag_core::summary::{Estimate, SummaryAccumulator};
use pairdrag_core::Simulation;
use pairdrag_io::write_json_atomic;
use serde::Serialize;
use std::path::Path;

pub fn pe_convention_name(c: PeConvention) -> &'static str {
    match c {
        PeConvention::SixPiEtaA3 => "6pi_eta_a3",
        PeConvention::EtaA3 => "eta_a3",
        PeConvention::EtaD3 => "eta_d3",
    }
}

/// run.json: what was run, by what, when.
#[derive(Serialize)]
struct RunRecord<'a> {
    config: &'a RunConfig,
    seed: u64,
    /// The imposed γ̇τ_a; absent under stress control (the rate is in stress.parquet).
    #[serde(skip_serializing_if = "Option::is_none")]
    shear_rate: Option<f64>,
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
    /// The frame a `system.start_from` run started from; absent for every other run.
    #[serde(skip_serializing_if = "Option::is_none")]
    start: Option<StartRecord>,
}

/// run.json `start`: which frame of which file the run started from (docs/outputs.md).
#[derive(Serialize)]
struct StartRecord {
    file: String,
    sample: u64,
    strain: f64,
    lees_edwards_offset: f64,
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

/// summary.json (docs/outputs.md field names, plus errors and cost figures).
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    pub status: String,
    pub error: Option<String>,
    /// A damaged segment found on resume and where the run resumed instead
    /// (docs/outputs.md, "Sums"); absent when nothing was recovered.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recovered: Option<String>,
    /// Size and FNV-1a-64 sum of each final Parquet file, for readers to check them
    /// (`pairdrag analyze` does); empty when the merge failed.
    pub files: pairdrag_io::file_sums::FileSums,
    pub viscosity: f64,
    pub viscosity_err: f64,
    pub relative_viscosity: f64,
    pub relative_viscosity_err: f64,
    /// σxy/Pe with the stress in kT/a³ (8 times smaller), docs/model.md §1.3.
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
    /// Background-drag power over shear power σxy·γ̇ (should be ≪ 1, docs/model.md §4).
    pub background_drag_power_fraction: f64,
    pub production_samples: usize,
    /// The stress itself in kT/d³ over the production window (batch means): total σxy,
    /// N₁, N₂ and their Brownian parts. What an equilibrium run (Pe = 0) reports; there the
    /// σ/Pe fields above are null.
    pub stress_xy: f64,
    pub stress_xy_err: f64,
    pub stress_n1: f64,
    pub stress_n1_err: f64,
    pub stress_n2: f64,
    pub stress_n2_err: f64,
    pub brownian_stress_xy: f64,
    pub brownian_stress_xy_err: f64,
    pub brownian_stress_n1: f64,
    pub brownian_stress_n1_err: f64,
    pub brownian_stress_n2: f64,
    pub brownian_stress_n2_err: f64,
    pub warmup_strain: f64,
    /// Equilibrium runs: the warm-up in τ_a (`run.warmup_time`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub warmup_time: Option<f64>,
    pub strain: f64,
    /// Time simulated, τ_a.
    pub time: f64,
    pub steps: u64,
    pub rejected_steps: u64,
    pub solves: u64,
    pub cg_iterations_per_solve: f64,
    pub steps_per_strain: f64,
    pub wall_seconds: f64,
    pub wall_seconds_per_strain: f64,
    /// Wall seconds by part of the step loop (`pairdrag_core::StageTimes`), over every
    /// process that ran the run from strain `time_split_from_strain` (the time an interrupted
    /// process spent after its last checkpoint is not in it, as in `wall_seconds`).
    pub time_split: pairdrag_core::StageTimes,
    /// Which docs/model.md §6.4 limit set the accepted steps' Δt (counts, same span as
    /// `time_split`).
    pub dt_limits: pairdrag_core::DtLimitCounts,
    /// Where `time_split` and `dt_limits` start: 0, or the strain of a checkpoint written
    /// before they were kept in it (`PDCKPT04` or older) that the run resumed from.
    pub time_split_from_strain: f64,
    /// Peak resident memory of the process in MB (Linux `VmHWM`; shared by the runs of one
    /// campaign process), when known.
    pub peak_rss_mb: Option<f64>,
    pub threads: usize,
    /// The CG preconditioner the run used, "factor" or "block_jacobi": what
    /// `run.preconditioner` resolved to (run.json keeps "auto" implicit).
    pub preconditioner: &'static str,
    /// Mean shear rate γ̇τ_a of the production window (the imposed Pe under rate control,
    /// the realised mean rate under stress control; viscosities are then ⟨σ⟩/⟨γ̇⟩).
    pub pe: f64,
    pub pe_err: f64,
    /// Stress control: the target σxy in kT/d³.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shear_stress: Option<f64>,
    pub n: usize,
    pub phi: f64,
}

/// The process's peak resident set size in MB, from /proc/self/status (Linux).
pub fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn est(e: Estimate) -> (f64, f64) {
    (e.mean, e.err)
}

/// What the earlier processes of a resumed run measured (from its checkpoint), and the
/// strain those totals start at.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Measured {
    pub(super) stage_times: pairdrag_core::StageTimes,
    pub(super) dt_limits: pairdrag_core::DtLimitCounts,
    pub(super) from_strain: f64,
}

/// `wall` and `before` cover the earlier processes of a resumed run as well as this one's
/// `sim`.
pub(super) fn summarise(
    cfg: &RunConfig,
    sim: &Simulation,
    summary: &SummaryAccumulator,
    wall: f64,
    before: Measured,
    threads: usize,
    error: Option<String>,
) -> RunSummary {
    let stats = sim.stats();
    let nums = summary.numbers();
    let (viscosity, viscosity_err) = est(nums.viscosity);
    let (relative_viscosity, relative_viscosity_err) = est(nums.relative_viscosity);
    let (n1_over_pe, n1_over_pe_err) = est(nums.n1_over_pe);
    let (n2_over_pe, n2_over_pe_err) = est(nums.n2_over_pe);
    let (contact_fraction, contact_fraction_err) = est(nums.contact_fraction);
    let (contact_coordination, contact_coordination_err) = est(nums.contact_coordination);
    let strain = sim.strain();
    let st = nums.stress;
    // per strain unit is undefined without strain (an equilibrium run): null, not 1e308
    let per_strain = |x: f64| {
        if strain > 0.0 {
            x / strain
        } else {
            f64::NAN
        }
    };
    RunSummary {
        status: if error.is_none() { "done" } else { "failed" }.into(),
        error,
        recovered: None,
        files: Default::default(),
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
        stress_xy: st.xy.mean,
        stress_xy_err: st.xy.err,
        stress_n1: st.n1.mean,
        stress_n1_err: st.n1.err,
        stress_n2: st.n2.mean,
        stress_n2_err: st.n2.err,
        brownian_stress_xy: st.brownian_xy.mean,
        brownian_stress_xy_err: st.brownian_xy.err,
        brownian_stress_n1: st.brownian_n1.mean,
        brownian_stress_n1_err: st.brownian_n1.err,
        brownian_stress_n2: st.brownian_n2.mean,
        brownian_stress_n2_err: st.brownian_n2.err,
        warmup_strain: cfg.run.warmup_strain,
        warmup_time: cfg.equilibrium().then(|| cfg.warmup_length()),
        strain,
        time: sim.time(),
        steps: stats.steps,
        rejected_steps: stats.rejected_steps,
        solves: stats.solves,
        cg_iterations_per_solve: stats.cg_iterations as f64 / (stats.solves.max(1)) as f64,
        steps_per_strain: per_strain(stats.steps as f64),
        wall_seconds: wall,
        wall_seconds_per_strain: per_strain(wall),
        time_split: before.stage_times + sim.stage_times(),
        dt_limits: before.dt_limits + sim.dt_limit_counts(),
        time_split_from_strain: before.from_strain,
        peak_rss_mb: peak_rss_mb(),
        threads,
        preconditioner: if pairdrag_core::sim::uses_factor(cfg, sim.n_particles()) {
            "factor"
        } else {
            "block_jacobi"
        },
        pe: match cfg.shear_rate() {
            Some(rate) => rate,
            None => nums.shear_rate.mean,
        },
        pe_err: if cfg.flow.stress_controlled() {
            nums.shear_rate.err
        } else {
            0.0
        },
        shear_stress: cfg.flow.shear_stress,
        n: sim.n_particles(),
        phi: sim.volume_fraction(),
    }
}

/// Writes run.json for a run that starts from the beginning.
pub(super) fn write_run_record(
    cfg: &RunConfig,
    sim: &Simulation,
    threads: usize,
    out: &Path,
    start_frame: Option<&pairdrag_io::LastFrame>,
) -> Result<(), String> {
    let record = RunRecord {
        config: cfg,
        seed: cfg.system.seed,
        shear_rate: cfg.shear_rate(),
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
        start: start_frame.map(|f| StartRecord {
            file: f.file.to_string_lossy().into_owned(),
            sample: f.sample,
            strain: f.strain,
            lees_edwards_offset: f.start.lees_edwards_offset,
        }),
    };
    write_json_atomic(&out.join("run.json"), &record).map_err(|e| e.to_string())
}
