//! Physics validation of the whole solver that runs in CI (a few seconds each).

mod common;

use pairdrag_core::config::{
    DragFraction, HardSphereLaw, LawConfig, PreconditionerChoice, RunConfig, SpringRange, Stiffness,
};
use pairdrag_core::laws::PairLaw;
use pairdrag_core::neighbours::build_verlet_list;
use pairdrag_core::resistance::{BackgroundDrag, PairSet, Resistance};
use pairdrag_core::summary::SummaryAccumulator;
use pairdrag_core::vec3::{cross, sub, V3};
use pairdrag_core::{LeesEdwardsBox, Observer, ObserverError, Sample, Simulation};

fn quiet_config() -> RunConfig {
    let mut c = RunConfig::default();
    c.model.brownian = false;
    c
}

/// Two spheres along x pushed apart by a Hookean spring through regularised Reynolds drag:
/// the gap obeys (α(h) + ζ/2) ḣ = k (R − h) with α = 1/(2(h + ε)) − s, whose solution is
///   t(h) = [ln((h+ε)/(h₀+ε)) − ln((R−h)/(R−h₀))] / (2k(R+ε)) − (ζ/2 − s)/k · ln((R−h)/(R−h₀)).
/// The simulated gap at time T must match the analytic inverse.
#[test]
fn two_sphere_squeeze_against_analytic_reynolds() {
    let mut c = quiet_config();
    c.model.law = LawConfig::HardSphere(HardSphereLaw {
        spring_range: SpringRange::new(0.2).unwrap(),
        spring_k: Stiffness::new(100.0).unwrap(),
        ..HardSphereLaw::default()
    });
    c.flow.pe = Some(1.0); // the pair lies along x, so the shear does not act on it (n_x n_y = 0)
    c.run.strain = 0.05;
    c.run.warmup_strain = 0.0;
    c.run.sample_every = 0.05;
    c.run.frames_every = 0.0;
    c.run.dt_max_strain = 1e-4;
    let h0 = 0.05;
    let pos = vec![[5.0, 5.0, 5.0], [6.0 + h0, 5.0, 5.0]];
    let mut sim = Simulation::from_positions(&c, [10.0; 3], pos).unwrap();
    sim.run(&mut ()).unwrap();
    let p = sim.positions();
    let h_sim = p[1][0] - p[0][0] - 1.0;
    assert!(
        (p[1][1] - p[0][1]).abs() < 1e-12,
        "no motion off the line of centres"
    );

    let (eps, range, k) = (5e-4, 0.2, 100.0);
    let zeta = 0.01 * 4.0;
    let shift = 1.0 / (2.0 * (0.25 + eps));
    let t_of = |h: f64| {
        let lr = ((range - h) / (range - h0)).ln();
        (((h + eps) / (h0 + eps)).ln() - lr) / (2.0 * k * (range + eps))
            - (zeta / 2.0 - shift) / k * lr
    };
    // invert t(h) = T by bisection
    let t_end = sim.time();
    let (mut lo, mut hi) = (h0, range);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if t_of(mid) < t_end {
            lo = mid
        } else {
            hi = mid
        }
    }
    let h_exact = 0.5 * (lo + hi);
    assert!(
        h_exact - h0 > 0.05,
        "the pair must separate substantially: {h_exact}"
    );
    assert!(
        ((h_sim - h_exact) / (h_exact - h0)).abs() < 1e-4,
        "h_sim = {h_sim}, exact = {h_exact}, T = {t_end}"
    );
}

/// `model.hs_spring_k_per_pe` is the spring k = hs_spring_k_per_pe · Pe: the two-sphere
/// squeeze above at Pe 2 with hs_spring_k_per_pe = 50 ends bit for bit where hs_spring_k = 100
/// does, and not where the fixed default k = 10⁶ it overrides would.
#[test]
fn the_rate_scaled_hard_sphere_spring_is_k_per_pe_times_pe() {
    let final_gap = |k: Option<f64>, per_pe: Option<f64>| {
        let mut c = quiet_config();
        let mut law = HardSphereLaw {
            spring_range: SpringRange::new(0.2).unwrap(),
            spring_k_per_pe: per_pe.map(|k| Stiffness::new(k).unwrap()),
            ..HardSphereLaw::default()
        };
        if let Some(k) = k {
            law.spring_k = Stiffness::new(k).unwrap();
        }
        c.model.law = LawConfig::HardSphere(law);
        c.flow.pe = Some(2.0);
        c.run.strain = 0.05;
        c.run.warmup_strain = 0.0;
        c.run.sample_every = 0.05;
        c.run.frames_every = 0.0;
        c.run.dt_max_strain = 1e-4;
        let pos = vec![[5.0, 5.0, 5.0], [6.05, 5.0, 5.0]];
        let mut sim = Simulation::from_positions(&c, [10.0; 3], pos).unwrap();
        sim.run(&mut ()).unwrap();
        let p = sim.positions();
        p[1][0] - p[0][0] - 1.0
    };
    let fixed = final_gap(Some(100.0), None);
    let scaled = final_gap(None, Some(50.0));
    assert_eq!(fixed.to_bits(), scaled.to_bits(), "{fixed} vs {scaled}");
    assert!(fixed > 0.1, "the spring pushed the pair apart: {fixed}");
    let stiff = final_gap(None, None);
    assert!((stiff - fixed).abs() > 1e-3, "{stiff} vs {fixed}");
}

fn cluster(n: usize, seed: u64) -> (PairSet, Vec<V3>, LeesEdwardsBox) {
    let l = pairdrag_core::units::cubic_box_length(n, 0.5);
    let pos = pairdrag_core::init::random_packing(&vec![0.5; n], [l; 3], 0.005, seed).unwrap();
    let b = LeesEdwardsBox {
        lengths: [l; 3],
        offset: 0.3 * l,
    };
    let law = PairLaw::from_model(&RunConfig::default().model);
    let list = build_verlet_list(&b, &pos, 1.35);
    let mut ps = PairSet::default();
    ps.update(&list, &b, &pos, &vec![0.5; pos.len()], &law);
    (ps, pos, b)
}

/// ⟨F_B F_Bᵀ⟩ = 2kT R/Δt (docs/model.md §5.1), element by element within sampling error.
#[test]
fn pair_noise_covariance_is_twice_the_resistance() {
    let n = 24;
    let (mut ps, _, _) = cluster(n, 3);
    let zeta = 0.04;
    let dim = 3 * n;
    // R column by column
    let op = Resistance {
        pairs: &ps,
        drag: &BackgroundDrag::uniform(ps.n_particles(), zeta),
    };
    let mut r = vec![vec![0.0; dim]; dim];
    let mut e = vec![[0.0; 3]; n];
    let mut col = vec![[0.0; 3]; n];
    for c in 0..dim {
        e.iter_mut().for_each(|v| *v = [0.0; 3]);
        e[c / 3][c % 3] = 1.0;
        op.apply(&e, &mut col);
        for row in 0..dim {
            r[row][c] = col[row / 3][row % 3];
        }
    }
    let drag = BackgroundDrag::uniform(ps.n_particles(), zeta);
    let mut f = vec![[0.0; 3]; n];
    let worst = common::worst_noise_covariance_deviation(&r, 40_000, |step| {
        ps.brownian_forcing_unit(99, step, &drag, &mut f); // Δt = 1
        f.iter().flatten().copied().collect()
    });
    // 72² correlated elements: the largest deviation of a correct generator stays below ~5 sd
    assert!(worst < 5.5, "largest deviation {worst} sd");
    assert!(ps.pairs.len() > 20, "the test needs a connected cluster");
}

/// Frame invariance (docs/model.md §5.3): adding a rigid translation and rotation to the
/// non-affine velocities changes no pair force; with u = 0 (pure affine motion) every pair
/// force equals the affine forcing.
#[test]
fn pair_forces_ignore_rigid_motion() {
    let (ps, pos, _) = cluster(40, 8);
    let n = pos.len();
    let base: Vec<V3> = (0..n)
        .map(|k| {
            [
                0.01 * k as f64,
                -0.02 * (k % 7) as f64,
                0.005 * (k % 3) as f64,
            ]
        })
        .collect();
    let omega = [0.3, -1.1, 0.7];
    let centre = [1.0, 2.0, 0.5];
    // a rigid rotation must use the same (minimum-image) geometry as the pair: rotate
    // about the pair's own separation, so use u_j − u_i = Ω × r_ij for each pair
    let rate = 500.0;
    for p in &ps.pairs {
        let ui = base[p.i as usize];
        let uj = base[p.j as usize];
        let rij = pairdrag_core::vec3::scale(p.r, p.n);
        let shift = [0.4, -0.3, 0.9];
        let rot_i = cross(omega, sub(pos[p.i as usize], centre));
        let rot_j = pairdrag_core::vec3::add(rot_i, cross(omega, rij));
        let moved = vec![
            pairdrag_core::vec3::add(pairdrag_core::vec3::add(ui, shift), rot_i),
            pairdrag_core::vec3::add(pairdrag_core::vec3::add(uj, shift), rot_j),
        ];
        let mut q = *p;
        q.i = 0;
        q.j = 1;
        let f0 = q.lubrication_force(&[ui, uj], rate);
        let f1 = q.lubrication_force(&moved, rate);
        assert!((f0 - f1).abs() < 1e-9 * f0.abs().max(1.0), "{f0} vs {f1}");
        // pure affine motion (u = 0): f = −α γ̇ r n_x n_y, the affine forcing on the pair
        let fa = q.lubrication_force(&[[0.0; 3], [0.0; 3]], rate);
        let want = -p.terms.alpha * rate * p.r * p.n[0] * p.n[1];
        assert!((fa - want).abs() < 1e-12 * want.abs().max(1.0));
    }
}

#[derive(Default)]
struct Record {
    rows: Vec<(u64, [f64; 6], f64, usize)>,
}

impl Observer for Record {
    fn sample(&mut self, s: &Sample) -> Result<(), ObserverError> {
        let bonds_checksum: f64 = s.bonds.iter().map(|b| b.f_lub * (b.i as f64 + 1.0)).sum();
        self.rows.push((
            s.index,
            s.stress.total().components(),
            bonds_checksum,
            s.bonds.len(),
        ));
        Ok(())
    }
}

fn run_in_pool(threads: usize, cfg: &RunConfig) -> (Record, Vec<V3>) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut sim = Simulation::new(cfg).unwrap();
        let mut rec = Record::default();
        sim.run(&mut rec).unwrap();
        (rec, sim.positions().to_vec())
    })
}

/// Same seed, 1 or 2 threads: bit-identical stress, bond forces and positions, with either
/// preconditioner. N = 1100 so that every per-particle and per-pair loop is split across
/// threads.
#[test]
fn bit_identical_for_one_and_two_threads() {
    for preconditioner in [
        PreconditionerChoice::BlockJacobi,
        PreconditionerChoice::Factor,
    ] {
        let mut c = RunConfig::default();
        c.system.n = 1100;
        c.flow.pe = Some(300.0);
        c.run.strain = 0.004;
        c.run.warmup_strain = 0.0;
        c.run.sample_every = 0.002;
        c.run.preconditioner = preconditioner;
        same_for_one_and_two_threads(&c);
    }
}

fn same_for_one_and_two_threads(c: &RunConfig) {
    let (a, pa) = run_in_pool(1, c);
    let (b, pb) = run_in_pool(2, c);
    assert_eq!(a.rows.len(), 2);
    for (x, y) in a.rows.iter().zip(&b.rows) {
        assert_eq!(x.0, y.0);
        for k in 0..6 {
            assert_eq!(x.1[k].to_bits(), y.1[k].to_bits());
        }
        assert_eq!(x.2.to_bits(), y.2.to_bits());
        assert_eq!(x.3, y.3);
    }
    for (p, q) in pa.iter().zip(&pb) {
        for k in 0..3 {
            assert_eq!(p[k].to_bits(), q[k].to_bits());
        }
    }
}

fn short_run(dt_scale: f64) -> (f64, f64) {
    short_run_with(dt_scale, RunConfig::default().run.cg_tolerance)
}

fn short_run_with(dt_scale: f64, cg_tolerance: f64) -> (f64, f64) {
    short_run_preconditioned(dt_scale, cg_tolerance, PreconditionerChoice::Auto)
}

/// The viscosity of a 2-strain run at Pe 1000, N = 64, and its standard error.
fn short_run_preconditioned(
    dt_scale: f64,
    cg_tolerance: f64,
    preconditioner: PreconditionerChoice,
) -> (f64, f64) {
    let mut c = RunConfig::default();
    c.run.cg_tolerance = cg_tolerance;
    c.run.preconditioner = preconditioner;
    c.system.n = 64;
    c.system.seed = 4;
    c.flow.pe = Some(1000.0);
    c.run.strain = 2.0;
    c.run.warmup_strain = 0.5;
    c.run.sample_every = 0.01;
    c.run.frames_every = 0.0;
    c.run.dt_max_strain *= dt_scale;
    c.run.dt_gap_fraction *= dt_scale;
    c.run.dt_spring_fraction *= dt_scale;
    c.run.dt_brownian_fraction *= dt_scale;
    let mut sim = Simulation::new(&c).unwrap();
    let mut acc = SummaryAccumulator::new(c.run.warmup_strain, 64);
    sim.run(&mut acc).unwrap();
    let v = acc.numbers().viscosity;
    (v.mean, v.err)
}

/// Halving every time-step limit changes the viscosity of a short run by less than the
/// statistical error of the difference (2 combined standard errors: the two runs follow
/// different noise histories, so their difference is a random variable).
#[test]
fn halving_the_time_step_leaves_the_viscosity_unchanged() {
    let (v1, e1) = short_run(1.0);
    let (v2, e2) = short_run(0.5);
    let combined = (e1 * e1 + e2 * e2).sqrt();
    assert!(v1 > 0.0 && v2 > 0.0);
    assert!(
        (v1 - v2).abs() < 2.0 * combined,
        "dt: {v1} ± {e1}; dt/2: {v2} ± {e2}"
    );
}

/// The default CG tolerance (10⁻⁶, looser than docs/model.md's 10⁻⁸) gives the same viscosity as
/// a tight 10⁻⁹ within the statistical error of the difference, as for the Δt halving. The
/// two runs share the noise (keyed by step), so they start identical and separate only as the
/// solver differences are amplified.
#[test]
fn tightening_the_solver_tolerance_leaves_the_viscosity_unchanged() {
    let default = RunConfig::default().run.cg_tolerance;
    assert_eq!(default, 1e-6);
    let (v1, e1) = short_run_with(1.0, default);
    let (v2, e2) = short_run_with(1.0, 1e-9);
    let combined = (e1 * e1 + e2 * e2).sqrt();
    assert!(v1 > 0.0 && v2 > 0.0);
    assert!(
        (v1 - v2).abs() < 2.0 * combined,
        "tol 1e-6: {v1} ± {e1}; tol 1e-9: {v2} ± {e2}"
    );
}

/// The stale-factor preconditioner solves the same equations to the same tolerance as
/// block Jacobi: the viscosity agrees within the statistical error of the difference (shared
/// noise, as for the tolerance check above).
#[test]
fn the_stale_factor_leaves_the_viscosity_unchanged() {
    let tol = RunConfig::default().run.cg_tolerance;
    let (v1, e1) = short_run_preconditioned(1.0, tol, PreconditionerChoice::BlockJacobi);
    let (v2, e2) = short_run_preconditioned(1.0, tol, PreconditionerChoice::Factor);
    let combined = (e1 * e1 + e2 * e2).sqrt();
    assert!(v1 > 0.0 && v2 > 0.0);
    assert!(
        (v1 - v2).abs() < 2.0 * combined,
        "block Jacobi: {v1} ± {e1}; factor: {v2} ± {e2}"
    );
}

/// Without background drag the solver projects out the per-component translations
/// (docs/model.md §6.3); a short Brownian run must still go through with finite stress.
#[test]
fn runs_without_background_drag() {
    let mut c = RunConfig::default();
    c.system.n = 64;
    c.model.background_drag = DragFraction::new(0.0).unwrap();
    c.flow.pe = Some(500.0);
    c.run.strain = 0.05;
    c.run.warmup_strain = 0.0;
    let mut sim = Simulation::new(&c).unwrap();
    let mut acc = SummaryAccumulator::new(0.0, 64);
    sim.run(&mut acc).unwrap();
    let v = acc.numbers().viscosity;
    assert!(v.mean.is_finite() && v.mean > 0.0, "{v:?}");
    assert_eq!(acc.numbers().background_drag_power_fraction, 0.0);
}

/// A run continued from a snapshot ends bit-identical to one that was never interrupted,
/// with either preconditioner. With the stale factor the snapshot falls between two
/// rebuilds, so the restored run must rebuild the factor of the earlier configuration; or
/// just before a rebuild, which the restored run must then do at its first step.
#[test]
fn restore_from_snapshot_is_bit_identical() {
    restore_is_bit_identical_with(PreconditionerChoice::BlockJacobi, false);
    restore_is_bit_identical_with(PreconditionerChoice::Factor, false);
    restore_is_bit_identical_with(PreconditionerChoice::Factor, true);
}

/// `due`: snapshot at a step after which the factor is to be rebuilt.
fn restore_is_bit_identical_with(preconditioner: PreconditionerChoice, due: bool) {
    let mut c = RunConfig::default();
    c.run.preconditioner = preconditioner;
    c.system.n = 64;
    c.flow.pe = Some(100.0);
    c.run.strain = 0.3;
    c.run.warmup_strain = 0.0;
    c.run.sample_every = 0.01;
    let mut whole = Simulation::new(&c).unwrap();
    let mut rec_whole = Record::default();
    whole.run(&mut rec_whole).unwrap();

    let mut first = Simulation::new(&c).unwrap();
    let mut rec = Record::default();
    // far enough for the Lees–Edwards offset to have moved by much more than the skin
    // (and, with the factor, to a step with the rebuild flag as asked)
    let factor = preconditioner == PreconditionerChoice::Factor;
    while first.strain() < 0.2 || (factor && first.snapshot().factor.due != due) {
        first.advance(c.run.strain, &mut rec).unwrap();
    }
    let snap = first.snapshot();
    drop(first);
    if factor {
        assert_eq!(snap.factor.positions.len(), 64);
        assert!(
            snap.factor.steps > 0 && snap.factor.due == due,
            "{:?}",
            snap.factor
        );
    }
    let mut second = Simulation::restore(&c, snap).unwrap();
    second.run(&mut rec).unwrap();
    if factor {
        // the restored factor, and rebuilds after it
        assert!(second.factorizations() > 1, "{}", second.factorizations());
    }
    assert_eq!(rec.rows.len(), rec_whole.rows.len());
    for (x, y) in rec.rows.iter().zip(&rec_whole.rows) {
        assert_eq!(x.1.map(f64::to_bits), y.1.map(f64::to_bits));
        assert_eq!(x.2.to_bits(), y.2.to_bits());
    }
    let (a, b) = (second.positions(), whole.positions());
    assert!(a
        .iter()
        .zip(b)
        .all(|(p, q)| p.map(f64::to_bits) == q.map(f64::to_bits)));
    assert_eq!(second.stats(), whole.stats());
}
