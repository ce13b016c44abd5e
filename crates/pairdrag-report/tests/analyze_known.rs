//! `analyze` on synthetic run folders whose answers are known by construction.
//!
//! The run folder holds a perfect FCC crystal (3×3×3 conventional cells, N = 108) with lattice
//! constant a = 1.01·√2, so nearest neighbours sit at a/√2 = 1.01 (gap h = 0.01 < 2δ = 0.02:
//! every one of the 12 nearest-neighbour bonds of a particle is a coat contact). The bonds are the
//! 6N = 648 nearest-neighbour pairs, with forces set by the bond direction (see [`Forces`]), so
//! Table 1, the contact network, the Voronoi cells, S(q) and the string order parameter all have
//! closed-form values, derived in the comments next to each assertion.
//!
//! Samples are taken every 1/3 strain unit (sample k at strain k/3, k = 0…10), each with a frame.
//! The Lees–Edwards offset is then Δx = (k/3)·Ly mod Lx = k·a mod 3a, and the translation
//! (k a, 3a, 0) = (a/2)(2k, 6, 0) is an FCC lattice vector (even index sum), so the crystal is a
//! valid periodic configuration of every one of these sheared boxes. Sample 0 (strain 0) is
//! before the warm-up strain 0.3 and carries 100× larger forces: if it leaked into any
//! production-window result, the assertions below would fail.

use std::collections::HashMap;
use std::f64::consts::{FRAC_1_SQRT_2, PI, SQRT_2};
use std::path::{Path, PathBuf};

use pairdrag_core::rng::SplitMix64;
use pairdrag_core::{
    Bond, BondClass, Frame, LeesEdwardsBox, RunConfig, Sample, StressParts, StressTensor,
};
use pairdrag_io::campaign_folder::{Manifest, ManifestEntry, RunState};
use pairdrag_io::{Compression, RunWriters, WriterOptions};
use pairdrag_report::run::PHI_BIN;
use pairdrag_report::{analyze, Analysis, AnalyzeError, AnalyzeOptions};

/// Conventional cells per side.
const CELLS: i64 = 3;
/// Half-lattice units per side: positions are (a/2)(u, v, w), u + v + w even, 0 ≤ u, v, w < 6.
const HALF_UNITS: i64 = 2 * CELLS;
const N: usize = 4 * (CELLS * CELLS * CELLS) as usize; // 108
const GAP: f64 = 0.01;
const R: f64 = 1.0 + GAP;
const PE: f64 = 1000.0;
const WARMUP: f64 = 0.3;
/// Samples k = 0..=LAST at strain k/3; k = 0 is in the warm-up.
const LAST: u64 = 10;
const PRODUCTION: usize = LAST as usize;
/// |f_lub| of every bond in the equal-force run: above the 2×10³ kT/d high-force threshold, and
/// in the middle of force bin 200 (bin width Pe/100 = 10 kT/d).
const F: f64 = 2005.0;
/// Spring force of sample k in the equal-force run: S_k = 50 k (so the mean over k = 1…10 is
/// 275); it moves σ but not the |f_lub| histograms.
const SPRING_STEP: f64 = 50.0;
/// Scale of the exponential |f_lub| distribution of the second run.
const F_EXP: f64 = 1000.0;

fn lattice_constant() -> f64 {
    (1.0 + GAP) * SQRT_2
}

fn box_length() -> f64 {
    CELLS as f64 * lattice_constant()
}

fn volume() -> f64 {
    box_length().powi(3)
}

fn strain_of(k: u64) -> f64 {
    k as f64 / 3.0
}

/// FCC sites in half-lattice units, in a fixed order, and the index of each site.
fn sites() -> (Vec<[i64; 3]>, HashMap<[i64; 3], u32>) {
    let mut list = Vec::new();
    for u in 0..HALF_UNITS {
        for v in 0..HALF_UNITS {
            for w in 0..HALF_UNITS {
                if (u + v + w) % 2 == 0 {
                    list.push([u, v, w]);
                }
            }
        }
    }
    let index = list
        .iter()
        .enumerate()
        .map(|(i, s)| (*s, i as u32))
        .collect();
    (list, index)
}

/// The 12 nearest-neighbour steps (±1, ±1, 0) and permutations, in half-lattice units.
fn steps() -> Vec<[i64; 3]> {
    let mut out = Vec::new();
    for (p, q) in [(0, 1), (0, 2), (1, 2)] {
        for sp in [-1, 1] {
            for sq in [-1, 1] {
                let mut d = [0; 3];
                d[p] = sp;
                d[q] = sq;
                out.push(d);
            }
        }
    }
    out
}

/// Lees–Edwards wrap in half-lattice units for an offset of `k_offset` cells (2·k_offset half
/// units): leaving through y = Ly moves x back by the offset (the image above sits at x + Δx).
fn wrap_sheared(mut s: [i64; 3], k_offset: i64) -> [i64; 3] {
    if s[1] >= HALF_UNITS {
        s[1] -= HALF_UNITS;
        s[0] -= 2 * k_offset;
    } else if s[1] < 0 {
        s[1] += HALF_UNITS;
        s[0] += 2 * k_offset;
    }
    [
        s[0].rem_euclid(HALF_UNITS),
        s[1],
        s[2].rem_euclid(HALF_UNITS),
    ]
}

/// Pair (i < j) and its unit vector n from i to j (minimum image), with the step it came from.
struct Pair {
    i: u32,
    j: u32,
    step: [i64; 3],
}

fn pairs(k_offset: i64) -> Vec<Pair> {
    let (list, index) = sites();
    let mut out = Vec::new();
    for (i, s) in list.iter().enumerate() {
        for d in steps() {
            let t = wrap_sheared([s[0] + d[0], s[1] + d[1], s[2] + d[2]], k_offset);
            let j = index[&t];
            if (i as u32) < j {
                out.push(Pair {
                    i: i as u32,
                    j,
                    step: d,
                });
            }
        }
    }
    out
}

/// Direction classes of the FCC nearest-neighbour lines (n up to sign):
/// A = (1, −1, 0)/√2 (n_x n_y = −½), B = (1, 1, 0)/√2 (n_x n_y = +½),
/// C = (1, 0, ±1)/√2 (n_x² = ½, n_y = 0), D = (0, 1, ±1)/√2 (n_x = 0, n_y² = ½).
/// Each line carries N bonds, so per sample A: N, B: N, C: 2N, D: 2N bonds.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Line {
    A,
    B,
    C,
    D,
}

fn line_of(d: [i64; 3]) -> Line {
    match (d[0] != 0, d[1] != 0) {
        (true, true) if d[0] * d[1] < 0 => Line::A,
        (true, true) => Line::B,
        (true, false) => Line::C,
        (false, true) => Line::D,
        (false, false) => unreachable!("a nearest-neighbour step has two nonzero components"),
    }
}

/// The rule for the forces: A and C bonds are compression bonds with f_lub = +|f| (repulsive),
/// B and D bonds extension bonds with f_lub = −|f| (attractive); every bond also carries the
/// spring force `spring`. |f| comes from `magnitude(sample, bond number)`.
struct Forces<'a> {
    magnitude: &'a dyn Fn(u64, usize) -> f64,
    spring: &'a dyn Fn(u64) -> f64,
}

fn bonds_of(k: u64, forces: &Forces) -> Vec<Bond> {
    pairs(k as i64 % CELLS)
        .iter()
        .enumerate()
        .map(|(m, p)| {
            let n = p.step.map(|c| c as f64 * FRAC_1_SQRT_2);
            let compression = matches!(line_of(p.step), Line::A | Line::C);
            let mag = (forces.magnitude)(k, m);
            let f_lub = if compression { mag } else { -mag };
            let f_spring = (forces.spring)(k);
            let f = f_lub + f_spring;
            Bond {
                i: p.i,
                j: p.j,
                gap: GAP,
                n,
                f_lub,
                f_spring,
                in_contact: true,
                class: if compression {
                    BondClass::Compression
                } else {
                    BondClass::Extension
                },
                sxy: -R * f * n[0] * n[1],
                n1: -R * f * (n[0] * n[0] - n[1] * n[1]),
            }
        })
        .collect()
}

fn frame_of(offset: f64) -> Frame {
    let half = 0.5 * lattice_constant();
    let (list, _) = sites();
    Frame {
        lees_edwards_offset: offset,
        positions: list.iter().map(|s| s.map(|c| c as f64 * half)).collect(),
        velocities: vec![[0.0; 3]; list.len()],
        radii: vec![0.5; list.len()],
    }
}

/// σ parts of one sample from its bonds: σ = −(1/V) Σ r f n nᵀ (tension positive).
fn stress_of(bonds: &[Bond]) -> StressParts {
    let v = volume();
    let mut lub = StressTensor::default();
    let mut spring = StressTensor::default();
    for b in bonds {
        lub.add_dyad(-R * b.f_lub / v, b.n, b.n);
        spring.add_dyad(-R * b.f_spring / v, b.n, b.n);
    }
    StressParts {
        coat_lubrication: lub,
        outer_lubrication: StressTensor::default(),
        spring,
        brownian: StressTensor::default(),
    }
}

fn config() -> RunConfig {
    let mut c = RunConfig::default();
    c.system.n = N;
    c.system.init = Some("fcc.csv".into());
    c.system.box_lengths = Some([box_length(); 3]);
    c.flow.pe = Some(PE);
    c.run.strain = strain_of(LAST);
    c.run.warmup_strain = WARMUP;
    c.run.sample_every = 1.0 / 3.0;
    c.run.frames_every = 1.0 / 3.0;
    c
}

/// FCC packing fraction of unit spheres: 4 per cell of volume a³.
fn phi_fcc() -> f64 {
    4.0 * (PI / 6.0) / lattice_constant().powi(3)
}

/// Writes a complete run folder (run.json, the three Parquet files, summary.json and, when
/// `done`, DONE). Returns the bonds of every sample for the expected values.
fn write_run(dir: &Path, forces: &Forces, done: bool) -> Vec<Vec<Bond>> {
    let cfg = config();
    let config_json = serde_json::to_string(&cfg).unwrap();
    let lengths = [box_length(); 3];
    let record = serde_json::json!({
        "config": cfg,
        "seed": cfg.system.seed,
        "n": N,
        "phi": phi_fcc(),
        "box_lengths": lengths,
        "program": "analyze_known test",
    });
    std::fs::create_dir_all(dir).unwrap();
    pairdrag_io::write_json_atomic(&dir.join("run.json"), &record).unwrap();
    let options = WriterOptions {
        stress: true,
        bonds: true,
        frames: true,
        compression: Compression::Zstd,
        // 648 bonds per sample: samples straddle row groups, as in long runs
        row_group_rows: 1000,
        metadata: pairdrag_io::standard_metadata(&config_json, "6pi_eta_a3"),
    };
    let mut writers = RunWriters::create(dir, &options).unwrap();
    let bx = LeesEdwardsBox::new([box_length(); 3]);
    let mut all = Vec::new();
    for k in 0..=LAST {
        let strain = strain_of(k);
        let bonds = bonds_of(k, forces);
        // the offset a real run would record: (γ Ly) mod Lx = k a (mod 3a), up to rounding
        let offset = bx.offset_for_strain(strain);
        assert!(
            (offset - (k as i64 % CELLS) as f64 * lattice_constant()).abs() < 1e-12,
            "offset {offset} at strain {strain}"
        );
        let frame = frame_of(offset);
        let stress = stress_of(&bonds);
        let sample = Sample {
            index: k,
            strain,
            time: strain / PE,
            progress: strain,
            dt: 1e-5,
            step: 100 * k,
            pe: PE,
            stress,
            solver_iterations: 10.0,
            rejected_steps: 0,
            background_drag_power: 0.0,
            bonds: &bonds,
            frame: Some(&frame),
        };
        writers.write_sample(&sample).unwrap();
        all.push(bonds);
    }
    writers.finish().unwrap();
    let summary = serde_json::json!({
        "viscosity": 2.5,
        "viscosity_err": 0.125,
        "relative_viscosity": 1.0 + 0.75 * PI * 2.5,
        "strain": strain_of(LAST),
        "status": "done",
    });
    pairdrag_io::write_json_atomic(&dir.join("summary.json"), &summary).unwrap();
    if done {
        pairdrag_io::write_done(dir).unwrap();
    }
    all
}

fn equal_magnitude(k: u64, _: usize) -> f64 {
    // sample 0 is in the warm-up: 100× forces that must not show anywhere
    if k == 0 {
        100.0 * F
    } else {
        F
    }
}

fn linear_spring(k: u64) -> f64 {
    SPRING_STEP * k as f64
}

fn no_spring(_: u64) -> f64 {
    0.0
}

/// Exponential |f| of scale F_EXP by inverse CDF, a deterministic stream per (sample, bond).
fn exponential_magnitude(k: u64, m: usize) -> f64 {
    let mut rng = SplitMix64::new(pairdrag_core::rng::hash_words(&[7, k, m as u64]));
    let scale = if k == 0 { 100.0 * F_EXP } else { F_EXP };
    -scale * (1.0 - rng.uniform()).ln()
}

fn equal_forces() -> Forces<'static> {
    Forces {
        magnitude: &equal_magnitude,
        spring: &linear_spring,
    }
}

fn exponential_forces() -> Forces<'static> {
    Forces {
        magnitude: &exponential_magnitude,
        spring: &no_spring,
    }
}

fn scalar(a: &Analysis, key: &str) -> (f64, Option<f64>) {
    let e = a.points[0]
        .results
        .scalars
        .get(key)
        .unwrap_or_else(|| panic!("no scalar {key}"));
    (e.mean, e.err)
}

fn mean(a: &Analysis, key: &str) -> f64 {
    scalar(a, key).0
}

#[track_caller]
fn assert_close(got: f64, want: f64, rel: f64, what: &str) {
    assert!(
        (got - want).abs() <= rel * want.abs().max(1e-300),
        "{what}: got {got}, want {want} (rel. tol. {rel})"
    );
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

fn without_timing(mut v: serde_json::Value) -> serde_json::Value {
    let o = v.as_object_mut().unwrap();
    o.remove("wall_seconds");
    o.remove("bond_rows_per_second");
    v
}

fn pngs(out: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(out.join("figures"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .collect();
    v.sort();
    v
}

/// The equal-force crystal: every production number in closed form.
#[test]
fn fcc_crystal_with_equal_forces() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("fcc");
    write_run(&run, &equal_forces(), true);
    let out = tmp.path().join("out");
    let opts = AnalyzeOptions::default();
    let a = analyze(&run, Some(&out), &opts).unwrap();

    assert_eq!(a.campaign, None);
    assert!(a.skipped.is_empty());
    assert_eq!(a.points.len(), 1);
    assert_eq!(a.runs.len(), 1);
    let p = &a.points[0];
    assert_eq!((p.n, p.replicas), (N, 1));
    assert_eq!(p.pe, PE);
    // init is a file, so φ is run.json's (the FCC value), not config.system.phi
    assert_eq!(p.phi, phi_fcc());
    let bonds_per_sample = 6 * N; // 12 neighbours per particle, each pair once
    let r = &a.runs[0];
    // every row is read (warm-up included), but only the 10 production samples are analysed
    assert_eq!(r.bond_rows, (bonds_per_sample * (PRODUCTION + 1)) as u64);
    assert_eq!(a.bond_rows, r.bond_rows);
    assert_eq!(
        (r.samples, r.frames),
        (PRODUCTION as u64, PRODUCTION as u64)
    );
    // one replica: the grid point's scalars are the run's
    assert_eq!(
        r.scalars,
        p.results
            .scalars
            .clone()
            .into_iter()
            .filter(|(k, _)| !k.starts_with("pooled."))
            .collect()
    );

    // summary.json passes through unchanged
    assert_eq!(scalar(&a, "viscosity"), (2.5, Some(0.125)));
    assert_eq!(mean(&a, "relative_viscosity"), 1.0 + 0.75 * PI * 2.5);

    // --- contact network (docs/model.md §8.3) ---
    // every bond is a contact: fraction 1; Z_c = 2·6N/N = 12 in every sample, so the batch-means
    // error over 5 blocks of 2 is exactly 0
    assert_eq!(scalar(&a, "contact_fraction"), (1.0, Some(0.0)));
    assert_eq!(scalar(&a, "contact_coordination"), (12.0, Some(0.0)));
    // the contact network is the whole crystal, which wraps the box along x, y and z
    assert_eq!(scalar(&a, "percolating_fraction"), (1.0, Some(0.0)));
    assert_eq!(scalar(&a, "percolation_dimension"), (3.0, Some(0.0)));
    assert_eq!(mean(&a, "largest_contact_cluster_fraction"), 1.0);

    // --- Voronoi (docs/model.md §8.1, §8.8) ---
    // FCC cells are rhombic dodecahedra: 12 faces, one per nearest neighbour; the second
    // neighbours (at a, along the axes) only touch the 4-valent vertices, zero area
    assert_eq!(scalar(&a, "voronoi.coordination"), (12.0, Some(0.0)));
    // the 6N Voronoi pairs are exactly the 6N pair-term bonds
    assert_eq!(mean(&a, "voronoi.pairs_with_pair_term"), 1.0);
    assert_eq!(mean(&a, "voronoi.pair_terms_that_are_voronoi"), 1.0);
    assert_eq!(mean(&a, "voronoi.contact_fraction"), 1.0);
    assert_eq!(mean(&a, "voronoi.contact_coordination"), 12.0);
    // V_i = a³/4, so φ_i = (π/6)/(a³/4) = 0.71871 for every cell (= the global φ). The histogram
    // mean is binned (bin centres, width 0.0025): φ/0.0025 = 287.48, so every cell is in bin
    // 287 and the mean is its centre 287.5·0.0025 = 0.71875, within half a bin of φ.
    let phi = phi_fcc();
    assert!((phi - 0.71871).abs() < 1e-5, "{phi}");
    let bin = (phi / PHI_BIN).floor();
    assert_eq!(bin, 287.0);
    let lp = &p.results.local_phi;
    assert_eq!(lp.particles, (N * PRODUCTION) as u64);
    // Every cell has the same volume a³/4, so both means are φ itself (exact sums, not bins).
    assert_close(lp.mean.unwrap(), phi, 1e-12, "local φ mean");
    assert_close(
        lp.harmonic_mean.unwrap(),
        phi,
        1e-12,
        "local φ harmonic mean",
    );
    assert_close(mean(&a, "local_phi.mean"), phi, 1e-12, "local φ key");
    // peak: the fullest 0.01-wide bin, [0.71, 0.72), centre 0.715
    assert_close(lp.peak.unwrap(), 0.715, 1e-12, "local φ peak");
    // high-force particles: the top 5 % of each frame's particles by largest bond force,
    // ⌈0.05·108⌉ = 6 per frame (all forces tie; ties go to the lowest indices)
    assert_eq!(lp.high_force_particles, 6 * PRODUCTION as u64);
    assert_close(lp.high_force_mean.unwrap(), phi, 1e-12, "high-force φ");

    // --- Table 1 (docs/model.md §7.4), subset = contacts (Pe ≥ 300) ---
    // Per bond sxy = −r f n_x n_y, n1 = −r f (n_x² − n_y²), f = f_lub + S_k, r = 1.01:
    //   A (N bonds, f =  F + S): sxy = +r(F+S)/2, n1 = 0
    //   B (N bonds, f = −F + S): sxy = +r(F−S)/2, n1 = 0
    //   C (2N bonds, f =  F + S): sxy = 0,        n1 = −r(F+S)/2
    //   D (2N bonds, f = −F + S): sxy = 0,        n1 = −r(S−F)(−½) = −r(F−S)/2
    // so with c = N r/(2 V Pe), per sample
    //   compression (A + C): visco = c(F + S),  N1/Pe = −2c(F + S)
    //   extension   (B + D): visco = c(F − S),  N1/Pe = −2c(F − S)
    //   total:               visco = 2cF,       N1/Pe = −4cF
    // Both halves thicken (visco > 0) and both have N1 < 0, as the paper's Pe ≥ 500 rows.
    // Averaged over S_k = 50k, k = 1…10: S̄ = 275. Batch means over 5 blocks of 2: block means
    // of S are 50·(1.5, 3.5, …, 9.5), deviations 50·(−4, −2, 0, 2, 4), Σ dev² = 50²·40, so
    // err(S) = √(50²·40/(5·4)) = 50√2; err(visco) = c·50√2, err(N1/Pe) = 2c·50√2.
    // N2: −r f (n_y² − n_z²): A −r(F+S)/2 (N), C +r(F+S)/2 (2N) → compression N r(F+S)/2 = c(F+S)
    // in V Pe units; B +r(F−S)/2 (N), D 0 → extension c(F−S).
    let c = N as f64 * R / (2.0 * volume() * PE);
    let s_bar = SPRING_STEP * 5.5;
    let s_err = SPRING_STEP * SQRT_2;
    let tol = 1e-12;
    for subset in ["contact", "high_force"] {
        // |f_lub| = 2005 > 2000 for every bond: the high-force subset is the contact network
        let k = format!("table1.{subset}.lub_class");
        let check = |key: &str, want: f64, want_err: f64| {
            let (m, e) = scalar(&a, &format!("{k}.{key}"));
            assert_close(m, want, tol, key);
            let e = e.unwrap();
            assert!(
                (e - want_err).abs() <= tol * want.abs(),
                "{k}.{key} err {e} vs {want_err}"
            );
        };
        check("compression.visco", c * (F + s_bar), c * s_err);
        check("extension.visco", c * (F - s_bar), c * s_err);
        check("total.visco", 2.0 * c * F, 0.0);
        check(
            "compression.n1_over_pe",
            -2.0 * c * (F + s_bar),
            2.0 * c * s_err,
        );
        check(
            "extension.n1_over_pe",
            -2.0 * c * (F - s_bar),
            2.0 * c * s_err,
        );
        check("total.n1_over_pe", -4.0 * c * F, 0.0);
        check("compression.n2_over_pe", c * (F + s_bar), c * s_err);
        check("extension.n2_over_pe", c * (F - s_bar), c * s_err);
        assert!(mean(&a, &format!("{k}.compression.visco")) > 0.0);
        assert!(mean(&a, &format!("{k}.extension.visco")) > 0.0);
        // 3N bonds per half per sample, half of all bonds
        assert_eq!(
            mean(&a, &format!("{k}.compression.bonds_per_sample")),
            3.0 * N as f64
        );
        assert_eq!(
            mean(&a, &format!("{k}.extension.bonds_per_sample")),
            3.0 * N as f64
        );
        assert_eq!(
            mean(&a, &format!("{k}.total.bonds_per_sample")),
            6.0 * N as f64
        );
        assert_eq!(mean(&a, &format!("{k}.compression.fraction_of_bonds")), 0.5);
        // fabric F = Σ n nᵀ / count. Compression: A gives N/2 [[1,−1,0],[−1,1,0],[0,0,0]],
        // C gives N diag(1, 0, 1); over 3N bonds F = (1/3)[[3/2, −1/2, 0], [−1/2, 1/2, 0],
        // [0, 0, 1]]. The xy block has eigenvalues 1 ± 1/√2 (×1/3), the larger (1.707/3) above
        // the zz value 1/3; its eigenvector satisfies y = (3/2 − λ)x/(1/2) = −(√2 − 1)x =
        // −tan(π/8) x: the axis is at 180° − 22.5° = 157.5°, (x, y) = (−cos π/8, sin π/8) with
        // y > 0. Extension: B gives N/2 [[1,1,0],[1,1,0],[0,0,0]], D gives N diag(0, 1, 1):
        // F = (1/3)[[1/2, 1/2, 0], [1/2, 3/2, 0], [0, 0, 1]], axis at 67.5°,
        // (x, y) = (sin π/8, cos π/8). (The total fabric is isotropic: no axis asserted.)
        let (cs, sn) = ((PI / 8.0).cos(), (PI / 8.0).sin());
        assert_close(
            mean(&a, &format!("{k}.compression.fabric_x")),
            -cs,
            1e-9,
            "comp x",
        );
        assert_close(
            mean(&a, &format!("{k}.compression.fabric_y")),
            sn,
            1e-9,
            "comp y",
        );
        assert_close(
            mean(&a, &format!("{k}.compression.fabric_angle_deg")),
            157.5,
            1e-9,
            "comp angle",
        );
        assert_close(
            mean(&a, &format!("{k}.extension.fabric_x")),
            sn,
            1e-9,
            "ext x",
        );
        assert_close(
            mean(&a, &format!("{k}.extension.fabric_y")),
            cs,
            1e-9,
            "ext y",
        );
        assert_close(
            mean(&a, &format!("{k}.extension.fabric_angle_deg")),
            67.5,
            1e-9,
            "ext angle",
        );
        // extension share of the subset's N1: (F − S̄)/(2F)
        assert_close(
            mean(&a, &format!("{k}.extension_n1_share")),
            (F - s_bar) / (2.0 * F),
            tol,
            "n1 share",
        );
    }
    // Split by the sign of f_total: compression bonds have f = F + S > 0, extension bonds
    // f = S − F < 0 (S ≤ 500 < F), so the net-sign split is the lubrication-class split.
    for half in ["compression", "extension", "total"] {
        for q in ["visco", "n1_over_pe", "n2_over_pe"] {
            let lub = scalar(&a, &format!("table1.contact.lub_class.{half}.{q}"));
            let net = scalar(&a, &format!("table1.contact.net_sign.{half}.{q}"));
            assert_eq!(lub, net, "{half}.{q}");
        }
    }
    // Stress parts from stress.parquet: the lubrication part is the bonds' f_lub stress, 2cF
    // (S cancels between halves); the spring part has σxy ∝ S(N/2 − N/2) = 0 and
    // N1 ∝ S(−2N/2 + 2N/2) = 0, up to rounding.
    assert_close(
        mean(&a, "stress_parts.coat_lubrication.visco"),
        2.0 * c * F,
        tol,
        "lub part",
    );
    assert_close(
        mean(&a, "stress_parts.coat_lubrication.n1_over_pe"),
        -4.0 * c * F,
        tol,
        "lub N1",
    );
    assert!(mean(&a, "stress_parts.spring.visco").abs() < 1e-12);
    assert!(mean(&a, "stress_parts.spring.n1_over_pe").abs() < 1e-12);
    assert_eq!(mean(&a, "stress_parts.brownian.visco"), 0.0);

    // --- force distribution (docs/model.md §8.2) ---
    // All |f_lub| = 2005 fall in bin 200 (width Pe/100 = 10). The two-exponential fit needs 4
    // non-empty bins: it fails with `Degenerate`, reported in two_exponentials_error. The tail
    // starts at the 0.9 quantile 10·(200 + 0.9) = 2009, rounded to the bin edge 2010, above
    // which there is nothing: no tail fit. The contact-only single exponential sees one bin at
    // index k = 200 from 0: the geometric MLE gives λ = ln(1 + 1/k), scale = h/λ, with
    // σ_λ = (1 − e^−λ)/√(n e^−λ), σ_scale = scale σ_λ/λ, n = 3N·10 bonds per class.
    let forces = &p.results.forces;
    assert_eq!(forces.bin_width, 10.0);
    let n_class = (3 * N * PRODUCTION) as u64;
    let lambda = (1.0f64 / 200.0).ln_1p();
    let scale = 10.0 / lambda;
    let rho = (-lambda).exp();
    let scale_err = scale * (1.0 - rho) / (n_class as f64 * rho).sqrt() / lambda;
    assert!((scale - F).abs() < 0.01, "{scale}");
    for (set, res) in [
        ("force", forces),
        ("voronoi_force", &p.results.voronoi_forces),
    ] {
        for (cf, class) in res.classes.iter().zip(["compression", "extension"]) {
            assert_eq!(cf.class, class);
            assert_eq!((cf.bonds, cf.contact_bonds), (n_class, n_class));
            assert!(cf.two_exponentials.is_none());
            let e = cf.two_exponentials_error.as_deref().unwrap();
            assert!(e.contains("1 non-empty bins"), "{e}");
            assert!(cf.tail.is_none());
            let co = cf.contact_only.as_ref().unwrap();
            assert_close(co.scale, scale, 1e-12, "contact-only scale");
            assert_close(co.scale_err, scale_err, 1e-9, "contact-only scale error");
            let (m, e) = scalar(&a, &format!("{set}.{class}.contact_scale"));
            assert_close(m, scale, 1e-12, "contact_scale key");
            assert_close(e.unwrap(), scale_err, 1e-9, "contact_scale err");
            assert!(!a.points[0]
                .results
                .scalars
                .contains_key(&format!("{set}.{class}.tail_scale")));
            assert!(!a.points[0]
                .results
                .scalars
                .contains_key(&format!("{set}.{class}.f2")));
            // the figure density is rebinned to ≤ 120 bins: bins 0…200 are grouped by
            // ⌈201/120⌉ = 2, width 20, so the one non-empty group is [2000, 2020), centre 2010,
            // density 1/20 (the warm-up's 2×10⁵ would have made it ~1700 bins wide)
            assert_eq!(cf.density.len(), 1);
            assert_close(cf.density[0].0, 2010.0, 1e-12, "density f");
            assert_close(cf.density[0].1, 0.05, 1e-12, "density");
        }
    }

    // --- S(q) in the flow–gradient plane (docs/model.md §8.7) ---
    // The FCC reciprocal lattice is (2π/a)(h, k, l) with h, k, l all even or all odd; in the
    // q_z = 0 plane (l = 0) h and k must be even, so the first reflections are (±2, 0, 0) and
    // (0, ±2, 0), |q| = 4π/a = 8.797, inside the map's q_max = 3π = 9.42 but outside the
    // first-neighbour ring |q| ≤ 2π where the peak is searched. The N sites are one period of
    // the FCC lattice for the sheared image lattice, so at every allowed q that is not an FCC
    // reciprocal vector Σ_k e^(−iq·r_k) = 0 exactly, and the peak inside the ring is round-off:
    // |Σ| ≲ Nε(N + 4|q·r|max) ≈ 10⁻¹¹, S = |Σ|²/N ≲ 10⁻²⁴.
    let st = &p.results.structure;
    assert_eq!(st.frames, PRODUCTION as u64);
    let peak = st.peak.unwrap();
    assert!(peak.s < 1e-20, "{peak:?}");
    assert!(
        peak.qx.hypot(peak.qy) <= 2.0 * PI * (1.0 + 1e-12),
        "{peak:?}"
    );
    // the map: S = N exactly at the 4 reflections (on the grid: 4π/a = 6·2π/L), ≈ 0 elsewhere.
    // With offset k a, q_y = 2π(n₂ − n₁k/3)/Ly is on the grid for n₁ ∈ 6ℤ, so each reflection
    // gets one value per frame.
    let q200 = 4.0 * PI / lattice_constant();
    let mut reflections = 0;
    for q in &st.map {
        if q.s > 1.0 {
            reflections += 1;
            assert_close(q.s, N as f64, 1e-9, "Bragg peak");
            assert_eq!(q.count, PRODUCTION as u64);
            let on_axis = (q.qx.abs() - q200).abs() < 1e-9 && q.qy.abs() < 1e-9
                || (q.qy.abs() - q200).abs() < 1e-9 && q.qx.abs() < 1e-9;
            assert!(on_axis, "{q:?}");
        } else {
            assert!(q.s < 1e-20, "{q:?}");
        }
    }
    assert_eq!(reflections, 4);
    // Cluster graphs: the contact (and gap < 0.05) graph is the whole crystal, which wraps the
    // box, so no cluster enters the gyration fits and every particle is in a wrapping cluster.
    for name in ["contact", "gap_below_0.05"] {
        let g = p.results.gyration.iter().find(|g| g.name == name).unwrap();
        assert!(g.scaling.bins.is_empty(), "{name}");
        assert_eq!(mean(&a, &format!("clusters.{name}.wrapping_fraction")), 1.0);
    }
    // the 6 high-force particles per frame give a partial map
    assert!(st.high_force_peak.is_some() && !st.high_force_map.is_empty());

    // --- string order ψ (docs/model.md §8.7) ---
    // ψ uses q = (0, q_y, q_z), which see the projection along x: the FCC sites project onto a
    // square lattice of spacing a/2 in (y, z), whose first reflections are at 2π/(a/2) = 4π/a
    // = 8.797 (the (0, 2, 0)-type FCC reflections; (0, 1, 1) has mixed parity and is absent).
    // That is outside q_ring = 2π·1.25 = 7.854, so ψ is round-off.
    let (psi, _) = scalar(&a, "string_order");
    assert!(psi.abs() < 1e-20, "ψ = {psi}");

    // --- stress history exists (the run's last 2 strain units) ---
    let h = p.results.stress_history.as_ref().unwrap();
    assert_eq!(h.history.tracked.len(), 3);
    assert!(!h.history.samples.is_empty());

    // --- outputs ---
    assert!(out.join("analysis.json").is_file());
    let on_disk = json(&out.join("analysis.json"));
    // it reads back into the types and writes back byte for byte
    let text = std::fs::read_to_string(out.join("analysis.json")).unwrap();
    let back: Analysis = serde_json::from_str(&text).unwrap();
    assert_eq!(
        format!("{}\n", serde_json::to_string_pretty(&back).unwrap()),
        text
    );
    let pt = &on_disk["points"][0]["results"]["scalars"];
    assert_eq!(pt["contact_coordination"]["mean"], 12.0);
    assert_eq!(on_disk["runs"][0]["bond_rows"], r.bond_rows);
    let figures = pngs(&out);
    let names: Vec<String> = figures
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().any(|n| n == "flow_curve.png"), "{names:?}");
    assert!(names.iter().any(|n| n.starts_with("forces_")), "{names:?}");
    assert!(names.iter().any(|n| n.starts_with("sq_")), "{names:?}");
    for f in &figures {
        let bytes = std::fs::read(f).unwrap();
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{}", f.display());
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains(
        "| φ | N | Pe | subset | class | N1/Pe | paper | visco | visco in kT/a³ | paper | x | paper | y | paper |"
    ));
    for name in &names {
        assert!(
            report.contains(&format!("](figures/{name})")),
            "{name} not in report.md"
        );
    }
    // the Table 1 rows: ours beside the paper's Pe = 1000 values (docs/model.md §9.2)
    let row = |class: &str| {
        report
            .lines()
            .find(|l| l.contains(&format!("| contact | {class} |")))
            .unwrap_or_else(|| panic!("no Table 1 row for {class}:\n{report}"))
            .to_string()
    };
    let comp = row("compression");
    for cell in [
        "| -5.000 |",
        "| 34.000 |",
        "| -0.7400 |",
        "| 0.6600 |",
        "| 324.0 |",
    ] {
        assert!(comp.contains(cell), "{cell} not in {comp}");
    }
    assert!(
        comp.contains(&format!("| {:.3} ± ", c * (F + s_bar))),
        "{comp}"
    );
    assert!(
        comp.contains(&format!("| {:.4} |", -(PI / 8.0).cos())),
        "{comp}"
    );
    let ext = row("extension");
    for cell in ["| -12.000 |", "| 19.000 |", "| 0.6200 |", "| 0.7800 |"] {
        assert!(ext.contains(cell), "{cell} not in {ext}");
    }
    assert!(
        ext.contains(&format!("| {:.3} ± ", -2.0 * c * (F - s_bar))),
        "{ext}"
    );

    // ψ with a ring that takes in the projected square lattice's first reflection
    // (q_ring = 9.5 > 8.797): all N sites project onto it in phase, S = N, ψ = 1.
    let wide = AnalyzeOptions {
        q_ring: 9.5,
        ..AnalyzeOptions::default()
    };
    let a2 = analyze(&run, Some(&tmp.path().join("out2")), &wide).unwrap();
    assert_close(
        mean(&a2, "string_order"),
        1.0,
        1e-12,
        "ψ with the wide ring",
    );
}

/// Exponential forces: the fits recover the scale; Table 1 equals the sums over the bonds
/// written; the result does not depend on the rayon thread count.
#[test]
fn fcc_crystal_with_exponential_forces() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("fcc_exp");
    let written = write_run(&run, &exponential_forces(), true);
    let opts = AnalyzeOptions::default();
    let outs = [tmp.path().join("out1"), tmp.path().join("out2")];
    let mut analyses = Vec::new();
    for (threads, out) in [1, 2].into_iter().zip(&outs) {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        analyses.push(pool.install(|| analyze(&run, Some(out), &opts)).unwrap());
    }
    // determinism: identical analysis.json except the timing fields
    let j1 = without_timing(json(&outs[0].join("analysis.json")));
    let j2 = without_timing(json(&outs[1].join("analysis.json")));
    assert!(j1 == j2, "analysis.json depends on the thread count");
    let a = &analyses[0];
    let p = &a.points[0];

    // Table 1 from the bonds as written (production samples only), per-sample Σ/(V Pe)
    // averaged; the subsets are the contacts (all bonds) and |f_lub| > 2000.
    let scale = 1.0 / (volume() * PE);
    for (subset, keep) in [
        ("contact", &(|_: &Bond| true) as &dyn Fn(&Bond) -> bool),
        ("high_force", &|b: &Bond| b.f_lub.abs() > 2000.0),
    ] {
        for (half, class) in [
            ("compression", Some(BondClass::Compression)),
            ("extension", Some(BondClass::Extension)),
            ("total", None),
        ] {
            let select = |b: &&Bond| keep(b) && class.is_none_or(|c| b.class == c);
            let per_sample = |g: fn(&Bond) -> f64| {
                written[1..]
                    .iter()
                    .map(|s| s.iter().filter(select).map(g).sum::<f64>() * scale)
                    .sum::<f64>()
                    / PRODUCTION as f64
            };
            let k = format!("table1.{subset}.lub_class.{half}");
            assert_close(
                mean(a, &format!("{k}.visco")),
                per_sample(|b| b.sxy),
                1e-10,
                &k,
            );
            assert_close(
                mean(a, &format!("{k}.n1_over_pe")),
                per_sample(|b| b.n1),
                1e-10,
                &k,
            );
            let count: usize = written[1..]
                .iter()
                .map(|s| s.iter().filter(select).count())
                .sum();
            assert_close(
                mean(a, &format!("{k}.bonds_per_sample")),
                count as f64 / PRODUCTION as f64,
                1e-12,
                &k,
            );
        }
        // both halves thicken: compression bonds push (f > 0) along n_x n_y ≤ 0, extension
        // bonds pull (f < 0) along n_x n_y ≥ 0, so every bond has sxy ≥ 0
        assert!(mean(a, &format!("table1.{subset}.lub_class.compression.visco")) > 0.0);
        assert!(mean(a, &format!("table1.{subset}.lub_class.extension.visco")) > 0.0);
    }
    // no springs: the net-sign split is the lubrication-class split again
    assert_eq!(
        scalar(a, "table1.high_force.net_sign.extension.visco"),
        scalar(a, "table1.high_force.lub_class.extension.visco")
    );

    // Force fits. Binned exponential data of scale s are exactly geometric with λ = h/s, and
    // above a bin edge the tail is the same geometric (memorylessness), so the contact-only fit
    // (all 3N·10 = 3240 bonds of a class, σ ≈ s/√3240 ≈ 1.8 %) and the tail fit (above the 0.9
    // quantile, ≈ 324 bonds, σ ≈ 5.6 %) both estimate F_EXP. Pass within 4 standard errors
    // (the draws are deterministic, so this is not flaky).
    for class in ["compression", "extension"] {
        let (s, e) = scalar(a, &format!("force.{class}.contact_scale"));
        let e = e.unwrap();
        assert!(
            (e / s - 1.0 / 3240f64.sqrt()).abs() < 0.002,
            "{class}: σ = {e}"
        );
        assert!(
            (s - F_EXP).abs() < 4.0 * e,
            "{class}: contact scale {s} ± {e}"
        );
        let (t, te) = scalar(a, &format!("force.{class}.tail_scale"));
        let te = te.unwrap();
        assert!(
            (t - F_EXP).abs() < 4.0 * te,
            "{class}: tail scale {t} ± {te}"
        );
        let cf = &p.results.forces.classes[if class == "compression" { 0 } else { 1 }];
        assert_eq!(cf.bonds, 3240);
        let tail = cf.tail.as_ref().unwrap();
        assert!((tail.n as f64 - 324.0).abs() < 40.0, "{}", tail.n);
        // the warm-up's 100× forces would reach ~10⁶; production tops out near F_EXP·ln 3240
        let top = cf.density.last().unwrap().0;
        assert!(top < 20.0 * F_EXP, "{top}");
        // one exponential: two components are not decisively better
        match &cf.two_exponentials {
            Some(f) => assert!(f.delta_aic < 10.0, "{class}: ΔAIC = {}", f.delta_aic),
            None => panic!("{class}: {:?}", cf.two_exponentials_error),
        }
        // every bond is a contact and a Voronoi pair: the Voronoi-bond fits are the same
        assert_eq!(
            scalar(a, &format!("voronoi_force.{class}.contact_scale")),
            scalar(a, &format!("force.{class}.contact_scale"))
        );
    }

    // One exponential: no decisive second component, so nothing is compared with the contacts.
    for c in &p.results.forces.classes {
        assert!(c.contact_share_of_high_component.is_none(), "{}", c.class);
        assert!(
            c.high_component_responsibility_contact.is_none(),
            "{}",
            c.class
        );
    }

    // high-force particles exist now; their cells are the same rhombic dodecahedra, so their
    // φ mean is everyone's (to the round-off of a different number of terms)
    let lp = &p.results.local_phi;
    assert!(lp.high_force_particles > 0);
    assert!((lp.high_force_mean.unwrap() - lp.mean.unwrap()).abs() < 1e-12);
    // S(q) and ψ do not see forces
    assert!(p.results.structure.peak.unwrap().s < 1e-20);
    assert!(mean(a, "string_order").abs() < 1e-20);
    assert_eq!(mean(a, "voronoi.coordination"), 12.0);
    assert_eq!(mean(a, "percolation_dimension"), 3.0);
}

fn entry(index: usize, id: &str, replica: u32, status: RunState) -> ManifestEntry {
    ManifestEntry {
        index,
        id: id.into(),
        folder: PathBuf::from(format!("pe=1000/rep={replica}")),
        grid_point: vec![("flow.pe".into(), "1000".into())],
        replica,
        seed: replica as u64 + 1,
        strain_target: strain_of(LAST),
        status,
        strain: strain_of(LAST),
        error: None,
        seconds_per_strain: None,
    }
}

/// Folders that are not run or campaign folders, and a campaign with an unfinished run.
#[test]
fn bad_input_and_unfinished_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let opts = AnalyzeOptions::default();

    // an empty folder: neither manifest.json nor run.json
    let empty = tmp.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let e = analyze(&empty, None, &opts).unwrap_err();
    assert!(matches!(e, AnalyzeError::Input { .. }), "{e:?}");
    assert_eq!(e.exit_code(), 2);
    let msg = e.to_string();
    assert!(msg.contains(&empty.display().to_string()), "{msg}");
    assert!(msg.contains("neither a campaign folder"), "{msg}");

    // a missing folder
    let missing = tmp.path().join("nope");
    let e = analyze(&missing, None, &opts).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(
        e.to_string().contains(&missing.display().to_string()),
        "{e}"
    );

    // a campaign of two replicas of one grid point, replica 1 without DONE
    let camp = tmp.path().join("camp");
    let manifest = Manifest {
        campaign: "known".into(),
        runs: vec![
            entry(0, "r0", 0, RunState::Done),
            entry(1, "r1", 1, RunState::Interrupted),
        ],
    };
    std::fs::create_dir_all(&camp).unwrap();
    pairdrag_io::write_json_atomic(&camp.join("manifest.json"), &manifest).unwrap();
    write_run(&camp.join("pe=1000/rep=0"), &equal_forces(), true);
    write_run(&camp.join("pe=1000/rep=1"), &equal_forces(), false);
    let a = analyze(&camp, None, &opts).unwrap();
    assert_eq!(a.campaign.as_deref(), Some("known"));
    assert_eq!(a.runs.len(), 1);
    assert_eq!(a.runs[0].id, "r0");
    assert_eq!(a.skipped.len(), 1);
    assert_eq!(a.skipped[0].id, "r1");
    assert!(
        a.skipped[0].reason.contains("DONE"),
        "{}",
        a.skipped[0].reason
    );
    assert_eq!(a.points.len(), 1);
    assert_eq!(a.points[0].replicas, 1);
    assert_eq!(a.points[0].runs, vec!["r0".to_string()]);
    assert_eq!(mean(&a, "contact_coordination"), 12.0);
    // outputs go to the campaign folder when no out folder is given
    assert!(camp.join("analysis.json").is_file());
    let report = std::fs::read_to_string(camp.join("report.md")).unwrap();
    assert!(report.contains("campaign `known`"), "{report}");
    assert!(
        report.contains("Skipped (unfinished) runs: `r1`."),
        "{report}"
    );

    // a campaign with no finished run at all is an input error naming the folder
    std::fs::remove_file(camp.join("pe=1000/rep=0/DONE")).unwrap();
    let e = analyze(&camp, Some(&tmp.path().join("out")), &opts).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    let msg = e.to_string();
    assert!(msg.contains("no finished run"), "{msg}");
    assert!(msg.contains(&camp.display().to_string()), "{msg}");
}

/// One sample of a synthetic run written by [`write_synthetic`].
struct Synthetic {
    strain: f64,
    pe: f64,
    bonds: Vec<Bond>,
    frame: Option<Frame>,
    stress: StressParts,
}

/// σ parts from the bonds, σ = −(1/V) Σ r f n nᵀ with the true centre distance r = |d|.
fn stress_with_distances(bonds: &[Bond], r: &[f64], v: f64) -> StressParts {
    let mut lub = StressTensor::default();
    let mut spring = StressTensor::default();
    for (b, &r) in bonds.iter().zip(r) {
        lub.add_dyad(-r * b.f_lub / v, b.n, b.n);
        spring.add_dyad(-r * b.f_spring / v, b.n, b.n);
    }
    StressParts {
        coat_lubrication: lub,
        outer_lubrication: StressTensor::default(),
        spring,
        brownian: StressTensor::default(),
    }
}

/// Writes a finished run folder (run.json, Parquet tables through the real writers,
/// summary.json, DONE) from explicit samples.
fn write_synthetic(
    dir: &Path,
    cfg: &RunConfig,
    n: usize,
    phi: f64,
    lengths: [f64; 3],
    samples: &[Synthetic],
) {
    let config_json = serde_json::to_string(cfg).unwrap();
    let record = serde_json::json!({
        "config": cfg,
        "seed": cfg.system.seed,
        "n": n,
        "phi": phi,
        "box_lengths": lengths,
        "program": "analyze_known test",
    });
    std::fs::create_dir_all(dir).unwrap();
    pairdrag_io::write_json_atomic(&dir.join("run.json"), &record).unwrap();
    let options = WriterOptions {
        stress: true,
        bonds: true,
        frames: samples.iter().any(|s| s.frame.is_some()),
        compression: Compression::Zstd,
        row_group_rows: 1000,
        metadata: pairdrag_io::standard_metadata(&config_json, "6pi_eta_a3"),
    };
    let mut writers = RunWriters::create(dir, &options).unwrap();
    // time advances by Δγ/γ̇ over the interval ending at each sample (at that sample's rate)
    let mut time = 0.0;
    for (k, s) in samples.iter().enumerate() {
        if k > 0 {
            time += (s.strain - samples[k - 1].strain) / s.pe;
        } else {
            time = s.strain / s.pe;
        }
        let sample = Sample {
            index: k as u64,
            strain: s.strain,
            time,
            progress: s.strain,
            dt: 1e-5,
            step: 100 * k as u64,
            pe: s.pe,
            stress: s.stress,
            solver_iterations: 10.0,
            rejected_steps: 0,
            background_drag_power: 0.0,
            bonds: &s.bonds,
            frame: s.frame.as_ref(),
        };
        writers.write_sample(&sample).unwrap();
    }
    writers.finish().unwrap();
    // what a simulation's summary.json would say; stress-controlled runs must not use it
    let summary = serde_json::json!({
        "viscosity": 2.5,
        "viscosity_err": 0.125,
        "relative_viscosity": 1.0 + 0.75 * PI * 2.5,
        "status": "done",
    });
    pairdrag_io::write_json_atomic(&dir.join("summary.json"), &summary).unwrap();
    pairdrag_io::write_done(dir).unwrap();
}

// ---- a bidisperse crystal: CsCl structure ----
//
// Large spheres (a_L = 0.7, diameter 1.4) on a simple cubic lattice of spacing s = 1.41, small
// ones (a_S = 0.5) at the cube centres; 3×3×3 cells, N = 54 (particles 0…26 large, as
// `species_radii(54, 1.4, 0.5)` numbers them). Neighbours: L–L along the axes at s (gap 0.01,
// coats in contact), L–S along the body diagonals at D = s√3/2 = 1.22110 (gap 0.0211, a pair
// term but no contact), S–S at s (gap 0.41, beyond the cutoff).
//
// Radical cells (weights a²): the plane between S and L sits x_S = (D² + a_S² − a_L²)/(2D) from
// S, so with Δ = a_L² − a_S² = 0.24 the S cell is the octahedron |u| + |v| + |w| ≤ ℓ,
// ℓ = √3 x_S = 3s/4 − Δ/s, cut by the S–S bisectors |u|, |v|, |w| ≤ s/2 into six square caps of
// height h = ℓ − s/2 = s/4 − Δ/s > 0 (a truncated octahedron, the BCC Voronoi cell when Δ = 0):
//   V_S = (4/3) ℓ³ − 6 · (2/3) h³.
// The L cells fill the rest of each cell: V_L = s³ − V_S. Every cell has 14 faces (8 hexagons
// to the other species, 6 squares to its own).

const CS_A_LARGE: f64 = 0.7;
const CS_A_SMALL: f64 = 0.5;
const CS_S: f64 = 1.41;
const CS_CELLS: usize = 3;
const CS_N: usize = 2 * CS_CELLS * CS_CELLS * CS_CELLS;

fn cs_positions() -> Vec<[f64; 3]> {
    let mut large = Vec::new();
    let mut small = Vec::new();
    for i in 0..CS_CELLS {
        for j in 0..CS_CELLS {
            for k in 0..CS_CELLS {
                let c = [i, j, k].map(|c| c as f64 * CS_S);
                large.push(c);
                small.push(c.map(|x| x + 0.5 * CS_S));
            }
        }
    }
    large.extend(small);
    large
}

fn cs_radii() -> Vec<f64> {
    (0..CS_N)
        .map(|p| if p < CS_N / 2 { CS_A_LARGE } else { CS_A_SMALL })
        .collect()
}

fn cs_length() -> f64 {
    CS_CELLS as f64 * CS_S
}

fn cs_config(frames: bool) -> RunConfig {
    let mut c = config();
    c.system.n = CS_N;
    c.system.box_lengths = Some([cs_length(); 3]);
    c.system.size_ratio = 2.0 * CS_A_LARGE;
    c.system.large_fraction = 0.5;
    c.run.frames_every = if frames { 1.0 / 3.0 } else { 0.0 };
    c
}

/// The exact radical-cell volumes (V_L, V_S).
fn cs_volumes() -> (f64, f64) {
    let delta = CS_A_LARGE * CS_A_LARGE - CS_A_SMALL * CS_A_SMALL;
    let l = 0.75 * CS_S - delta / CS_S;
    let h = 0.25 * CS_S - delta / CS_S;
    assert!(h > 0.0 && l < CS_S);
    let v_small = 4.0 / 3.0 * l.powi(3) - 4.0 * h.powi(3);
    (CS_S.powi(3) - v_small, v_small)
}

/// Bonds of the crystal in the box at `offset` (pairs with h < 0.25 by minimum image), with
/// f_lub = F on the L–L bonds along y and 0 on all others; the centre distances beside them.
fn cs_bonds(offset: f64) -> (Vec<Bond>, Vec<f64>) {
    let bx = LeesEdwardsBox {
        lengths: [cs_length(); 3],
        offset,
    };
    let pos = cs_positions();
    let radii = cs_radii();
    let mut bonds = Vec::new();
    let mut dist = Vec::new();
    for i in 0..CS_N {
        for j in i + 1..CS_N {
            let d = bx.minimum_image([0, 1, 2].map(|c| pos[j][c] - pos[i][c]));
            let r = d.iter().map(|c| c * c).sum::<f64>().sqrt();
            let gap = r - (radii[i] + radii[j]);
            if gap >= 0.25 {
                continue;
            }
            let n = d.map(|c| c / r);
            let f_lub = if n[1].abs() > 0.9 { F } else { 0.0 };
            bonds.push(Bond {
                i: i as u32,
                j: j as u32,
                gap,
                n,
                f_lub,
                f_spring: 0.0,
                in_contact: gap < 0.02,
                class: BondClass::Compression,
                sxy: -r * f_lub * n[0] * n[1],
                n1: -r * f_lub * (n[0] * n[0] - n[1] * n[1]),
            });
            dist.push(r);
        }
    }
    (bonds, dist)
}

fn write_cs_run(dir: &Path, frames: bool) {
    let lengths = [cs_length(); 3];
    let v = cs_length().powi(3);
    let bx = LeesEdwardsBox::new(lengths);
    let samples: Vec<Synthetic> = (0..=LAST)
        .map(|k| {
            let strain = strain_of(k);
            // (γ Ly) mod Lx = k s (mod 3s): the crystal is periodic in every sheared box
            let offset = bx.offset_for_strain(strain);
            let (bonds, dist) = cs_bonds(offset);
            Synthetic {
                strain,
                pe: PE,
                stress: stress_with_distances(&bonds, &dist, v),
                frame: frames.then(|| Frame {
                    lees_edwards_offset: offset,
                    positions: cs_positions(),
                    velocities: vec![[0.0; 3]; CS_N],
                    radii: cs_radii(),
                }),
                bonds,
            }
        })
        .collect();
    let phi = (CS_N / 2) as f64 * 4.0 / 3.0 * PI * (CS_A_LARGE.powi(3) + CS_A_SMALL.powi(3)) / v;
    let mut cfg = cs_config(frames);
    if !frames {
        // without frames the analysis reads the init file: one without a radius column, so
        // the radii come from the config's species rule
        std::fs::create_dir_all(dir).unwrap();
        let csv = dir.join("init.csv");
        let rows: String = cs_positions()
            .iter()
            .map(|p| format!("{},{},{}\n", p[0], p[1], p[2]))
            .collect();
        std::fs::write(&csv, format!("x,y,z\n{rows}")).unwrap();
        cfg.system.init = Some(csv.to_string_lossy().into_owned());
    }
    write_synthetic(dir, &cfg, CS_N, phi, lengths, &samples);
}

/// Radical cells, local φ, bond vectors and the N₂ lever arm of a bidisperse crystal.
#[test]
fn bidisperse_cscl_crystal() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("cscl");
    write_cs_run(&run, true);
    let (bonds, _) = cs_bonds(0.0);
    let n_large = CS_N / 2;
    // 6 axis neighbours per L (3 pairs each) and 8 S neighbours per L
    assert_eq!(bonds.len(), 3 * n_large + 8 * n_large);
    assert_eq!(bonds.iter().filter(|b| b.in_contact).count(), 3 * n_large);
    let a = analyze(
        &run,
        Some(&tmp.path().join("out")),
        &AnalyzeOptions::default(),
    )
    .unwrap();
    assert!(a.failed.is_empty(), "{:?}", a.failed);
    let p = &a.points[0];

    // --- radical cells: exact volumes (docs/model.md §8.1, §8.8) ---
    let (v_l, v_s) = cs_volumes();
    let (v_sphere_l, v_sphere_s) = (
        4.0 / 3.0 * PI * CS_A_LARGE.powi(3),
        4.0 / 3.0 * PI * CS_A_SMALL.powi(3),
    );
    let (phi_l, phi_s) = (v_sphere_l / v_l, v_sphere_s / v_s);
    // ℓ = 0.88729, h = 0.18229: V_S = 0.90717 d³ and V_L = 1.89605 d³, so the large spheres
    // (1.43676 d³) fill φ_L = 0.7578 of their cells and the small ones (0.52360 d³) φ_S = 0.5772
    assert!(
        (v_s - 0.90717).abs() < 1e-5 && (v_l - 1.89605).abs() < 1e-5,
        "{v_l} {v_s}"
    );
    assert!(
        (phi_l - 0.7578).abs() < 1e-4 && (phi_s - 0.5772).abs() < 1e-4,
        "{phi_l} {phi_s}"
    );
    let lp = &p.results.local_phi;
    assert_eq!(lp.particles, (CS_N * PRODUCTION) as u64);
    assert_close(lp.mean.unwrap(), 0.5 * (phi_l + phi_s), 1e-12, "mean φᵢ");
    assert_close(
        lp.harmonic_mean.unwrap(),
        2.0 / (1.0 / phi_l + 1.0 / phi_s),
        1e-12,
        "harmonic mean",
    );
    // the cells tile the box: Σ vᵢ / Σ Vᵢ is the box φ
    let phi_box = (v_sphere_l + v_sphere_s) / CS_S.powi(3);
    assert_close(
        lp.volume_fraction.unwrap(),
        phi_box,
        1e-12,
        "volume fraction",
    );
    assert_close(mean(&a, "local_phi.volume_fraction"), phi_box, 1e-12, "key");
    // two populations, half the cells each, in the bins of φ_L and φ_S
    let in_bin = |phi: f64| {
        lp.histogram
            .iter()
            .find(|(c, _)| (c - phi).abs() <= 0.005)
            .map(|(_, d)| *d)
            .unwrap_or(0.0)
    };
    assert_close(in_bin(phi_l) * 0.01, 0.5, 1e-12, "φ_L bin");
    assert_close(in_bin(phi_s) * 0.01, 0.5, 1e-12, "φ_S bin");
    // 14 faces per cell (8 + 6); the pair terms (8 L–S + 3 L–L per unit cell) are Voronoi
    // pairs, and 11 of the 14 Voronoi pairs per unit cell carry one (S–S do not)
    assert_eq!(scalar(&a, "voronoi.coordination"), (14.0, Some(0.0)));
    assert_eq!(mean(&a, "voronoi.pair_terms_that_are_voronoi"), 1.0);
    assert_close(
        mean(&a, "voronoi.pairs_with_pair_term"),
        11.0 / 14.0,
        1e-12,
        "Voronoi pairs with a pair term",
    );

    // --- contact network: bond vectors n (a_i + a_j + h) ---
    // The contacts are the L–L bonds, a simple cubic network of spacing 1.41 wrapping the box
    // in 3 dimensions. Vectors n (1 + h) = 1.01 n would close no loop onto a lattice vector
    // and the run would fail.
    assert_eq!(scalar(&a, "contact_coordination"), (3.0, Some(0.0)));
    assert_close(
        mean(&a, "contact_fraction"),
        3.0 / 11.0,
        1e-12,
        "contact fraction",
    );
    assert_eq!(scalar(&a, "percolation_dimension"), (3.0, Some(0.0)));
    assert_eq!(mean(&a, "largest_contact_cluster_fraction"), 0.5);
    assert_eq!(mean(&a, "clusters.contact.wrapping_fraction"), 0.5);

    // --- Table 1, N₂ with r = a_i + a_j + h = 1.41 ---
    // Only the 27 L–L bonds along y carry a force (f = F, compression class): each adds
    // −r F (n_y² − n_z²) = −1.41 F to V·N₂ and its stored n1 = +1.41 F to V·N₁; σxy = 0.
    let c = n_large as f64 * 1.41 * F / (CS_S.powi(3) * 27.0 * PE);
    let k = "table1.contact.lub_class.compression";
    assert_close(mean(&a, &format!("{k}.n2_over_pe")), -c, 1e-12, "N2");
    assert_close(mean(&a, &format!("{k}.n1_over_pe")), c, 1e-12, "N1");
    assert!(mean(&a, &format!("{k}.visco")).abs() < 1e-12);
    assert_eq!(
        mean(&a, &format!("{k}.bonds_per_sample")),
        3.0 * n_large as f64
    );

    // Without frames the radii come from the config (size_ratio 1.4, large_fraction 0.5:
    // particles 0…26 large), and the contact network still closes.
    let bare = tmp.path().join("cscl_no_frames");
    write_cs_run(&bare, false);
    let b = analyze(
        &bare,
        Some(&tmp.path().join("out2")),
        &AnalyzeOptions::default(),
    )
    .unwrap();
    assert!(b.failed.is_empty(), "{:?}", b.failed);
    assert_eq!(scalar(&b, "percolation_dimension"), (3.0, Some(0.0)));
    assert_close(
        mean(&b, "table1.contact.lub_class.compression.n2_over_pe"),
        -c,
        1e-12,
        "N2 without frames",
    );
    assert_eq!(b.points[0].results.local_phi.particles, 0);
}

// ---- a stress-controlled run: the FCC crystal at a fluctuating rate ----

/// Imposed shear stress of the stress-controlled runs, kT/d³.
const SIGMA: f64 = 50.0;

/// Realised rate of sample k: about 1000, varying by ±20 % (times `scale`); the warm-up
/// sample has 50× that, which must not enter ⟨γ̇⟩.
fn realised_rate(k: u64, scale: f64) -> f64 {
    let r = scale * PE * (1.0 + 0.2 * (k as f64).sin());
    if k == 0 {
        50.0 * r
    } else {
        r
    }
}

fn stress_config() -> RunConfig {
    let mut c = config();
    c.flow.pe = None;
    c.flow.shear_stress = Some(SIGMA);
    c
}

/// The FCC crystal with equal forces, sampled at the rates `realised_rate(k, scale)`.
fn write_stress_run(dir: &Path, scale: f64) -> Vec<Synthetic> {
    let cfg = stress_config();
    assert_eq!(cfg.shear_rate(), None);
    let bx = LeesEdwardsBox::new([box_length(); 3]);
    let samples: Vec<Synthetic> = (0..=LAST)
        .map(|k| {
            let bonds = bonds_of(k, &equal_forces());
            let strain = strain_of(k);
            Synthetic {
                strain,
                pe: realised_rate(k, scale),
                stress: stress_of(&bonds),
                frame: Some(frame_of(bx.offset_for_strain(strain))),
                bonds,
            }
        })
        .collect();
    write_synthetic(dir, &cfg, N, phi_fcc(), [box_length(); 3], &samples);
    samples
}

/// Time averages over the production samples (strain ≥ warm-up: samples 1…), as defined for
/// stress control: sample k ≥ 2 stands for the interval ending at it, Δt_k = Δγ_k/γ̇_k, and
/// the result is (Σ x_k Δt_k / Σ Δγ_k, Σ Δγ_k / Σ Δt_k) = (⟨x⟩_t/⟨γ̇⟩_t, ⟨γ̇⟩_t).
fn production_means(samples: &[Synthetic], x: fn(&Synthetic) -> f64) -> (f64, f64) {
    let prod = &samples[1..];
    let (mut xt, mut dg, mut dt) = (0.0, 0.0, 0.0);
    for w in prod.windows(2) {
        let g = w[1].strain - w[0].strain;
        let t = g / w[1].pe;
        xt += x(&w[1]) * t;
        dg += g;
        dt += t;
    }
    (xt / dg, dg / dt)
}

/// Under stress control Pe is the time-averaged realised rate and every σ/Pe a ratio of time
/// averages: the viscosity is ⟨σxy⟩_t/⟨γ̇⟩_t (not ⟨σxy/γ̇⟩ over samples).
#[test]
fn stress_controlled_run_uses_the_mean_realised_rate() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("stress");
    let samples = write_stress_run(&run, 1.0);
    let out = tmp.path().join("out");
    let a = analyze(&run, Some(&out), &AnalyzeOptions::default()).unwrap();
    assert!(a.failed.is_empty(), "{:?}", a.failed);
    let p = &a.points[0];

    let (visco_t, rate) = production_means(&samples, |s| s.stress.total().xy);
    assert_close(p.pe, rate, 1e-12, "Pe");
    assert_eq!(p.shear_stress, Some(SIGMA));
    assert_eq!(
        p.grid_point,
        [
            ("system.phi".to_string(), pairdrag_io::format_f64(phi_fcc())),
            ("flow.shear_stress".to_string(), "50".to_string()),
            ("system.n".to_string(), N.to_string()),
        ]
    );
    // ⟨γ̇⟩_t = the harmonic mean of 1000 (1 + 0.2 sin k), k = 2…10, = 993.58 (the arithmetic
    // mean of the production samples' rates is 1028.2: samples are spaced in strain)
    assert!((rate - 993.58).abs() < 0.01, "{rate}");
    let (r, r_err) = scalar(&a, "shear_rate");
    assert_close(r, rate, 1e-12, "shear_rate");
    assert!(r_err.unwrap() > 0.0);

    // viscosity = ⟨σxy⟩_t/⟨γ̇⟩_t; the mean of σxy/γ̇ over samples differs by ~1 %
    let (visco, visco_err) = scalar(&a, "viscosity");
    assert_close(visco, visco_t, 1e-12, "viscosity");
    let per_sample: f64 = samples[1..]
        .iter()
        .map(|s| s.stress.total().xy / s.pe)
        .sum::<f64>()
        / PRODUCTION as f64;
    assert!(
        (per_sample / visco - 1.0).abs() > 1e-3,
        "{per_sample} vs {visco}"
    );
    // delta-method error: 9 intervals, 4 blocks of 2 (the last interval is left over); Δγ is
    // the same for every interval, so the residuals are X_k − R·Δγ and
    // err = sd(X_k)/√4/Δγ with X_k the block means of σxy Δt
    let sxy = samples[1].stress.total().xy;
    let x: Vec<f64> = samples[1..]
        .windows(2)
        .map(|w| sxy * (w[1].strain - w[0].strain) / w[1].pe)
        .collect();
    let blocks: Vec<f64> = x[..8].chunks(2).map(|c| (c[0] + c[1]) / 2.0).collect();
    let x_bar = blocks.iter().sum::<f64>() / 4.0;
    let sd = (blocks.iter().map(|y| (y - x_bar).powi(2)).sum::<f64>() / 3.0).sqrt();
    assert_close(
        visco_err.unwrap(),
        sd / 2.0 / (1.0 / 3.0),
        1e-6,
        "visco err",
    );
    assert_close(
        mean(&a, "relative_viscosity"),
        1.0 + 0.75 * PI * visco,
        1e-15,
        "relative viscosity",
    );
    let (n1, _) = production_means(&samples, |s| s.stress.total().n1());
    assert_close(mean(&a, "n1_over_pe"), n1, 1e-12, "N1/Pe");
    assert_eq!(mean(&a, "brownian_viscosity"), 0.0);

    // Table 1 and the stress parts normalise by the same ⟨γ̇⟩: the contact total is 2cF with
    // c = N r/(2 V ⟨γ̇⟩) (cf. the rate-controlled crystal, where ⟨γ̇⟩ = Pe)
    let c = N as f64 * R / (2.0 * volume() * rate);
    assert_close(
        mean(&a, "table1.contact.lub_class.total.visco"),
        2.0 * c * F,
        1e-12,
        "Table 1",
    );
    assert_close(
        mean(&a, "stress_parts.coat_lubrication.visco"),
        2.0 * c * F,
        1e-12,
        "lub part",
    );
    // force bins: ⟨Pe⟩ = 994 rounded to 100 · 2³, width 8 kT/d
    assert_eq!(p.results.forces.bin_width, 8.0);

    // the report and the figure names label the point by its stress
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("Stress-controlled points"), "{report}");
    assert!(report.contains("(σxy = 50)"), "{report}");
    assert!(
        pngs(&out)
            .iter()
            .any(|f| f.to_string_lossy().contains("stress50")),
        "{:?}",
        pngs(&out)
    );
    let on_disk = json(&out.join("analysis.json"));
    assert_eq!(on_disk["points"][0]["shear_stress"], SIGMA);
}

/// Two replicas of one stress-controlled grid point realise different rates: the point's Pe is
/// the mean of their ⟨γ̇⟩, and their force histograms (bins 8 and 16 kT/d) merge.
#[test]
fn stress_controlled_replicas_merge() {
    let tmp = tempfile::tempdir().unwrap();
    let camp = tmp.path().join("camp");
    let folder = |rep: u32| format!("phi=0.7187/shear_stress=50/n={N}/rep={rep}");
    let manifest = Manifest {
        campaign: "stress".into(),
        runs: (0..2u32)
            .map(|rep| ManifestEntry {
                folder: PathBuf::from(folder(rep)),
                grid_point: vec![("flow.shear_stress".into(), "50".into())],
                ..entry(rep as usize, &folder(rep), rep, RunState::Done)
            })
            .collect(),
    };
    std::fs::create_dir_all(&camp).unwrap();
    pairdrag_io::write_json_atomic(&camp.join("manifest.json"), &manifest).unwrap();
    let s0 = write_stress_run(&camp.join(folder(0)), 1.0);
    let s1 = write_stress_run(&camp.join(folder(1)), 1.6);
    let a = analyze(&camp, None, &AnalyzeOptions::default()).unwrap();
    assert!(a.failed.is_empty(), "{:?}", a.failed);
    assert_eq!((a.points.len(), a.runs.len()), (1, 2));
    let p = &a.points[0];
    let rates = [&s0, &s1].map(|s| production_means(s, |s| s.stress.total().xy));
    assert_close(p.pe, (rates[0].1 + rates[1].1) / 2.0, 1e-12, "Pe");
    assert_eq!(p.shear_stress, Some(SIGMA));
    // ⟨Pe⟩ = 994 and 1590: bins of 8 and 16 kT/d, merged at 16
    for (run, width) in a.runs.iter().zip([8.0, 16.0]) {
        assert_eq!(run.results.forces.bin_width, width);
    }
    assert_eq!(p.results.forces.bin_width, 16.0);
    assert_eq!(
        p.results.forces.classes[0].bonds,
        2 * (3 * N * PRODUCTION) as u64
    );
    // the replica mean of the two ⟨σxy⟩_t/⟨γ̇⟩_t
    let v = rates.map(|(visco, _)| visco);
    assert_close(
        mean(&a, "viscosity"),
        (v[0] + v[1]) / 2.0,
        1e-15,
        "viscosity",
    );
}
