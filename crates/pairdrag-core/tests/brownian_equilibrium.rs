//! Brownian equilibrium of two coated spheres (docs/model.md §5.2): in an equilibrium run
//! (`flow.pe = 0`) the gap h of the pair must be distributed as (1 + h)² exp(−U(h)/kT) (the shell area of the
//! centre–centre distance r = 1 + h, times the spring's Boltzmann factor), normalised beyond
//! the drag cutoff where nothing acts.
//!
//! The density is the time spent in each gap bin (every accepted step weighs its Δt at its
//! start position). Error bars come from `BLOCKS` equal stretches of the run: the pair's gap
//! decorrelates in about L²/D_rel ≈ 9 d² / 5 d²/τ_a ≈ 2 τ_a (free diffusion across the box;
//! background drag 0.1 gives ζ = 0.4 and D = kT/ζ = 2.5 d²/τ_a per sphere), so a block of
//! 15 τ_a (of a 150 τ_a run) holds several independent crossings.
//!
//! `cargo test --release -p pairdrag-core --test brownian_equilibrium -- --ignored --nocapture`
//! (`PAIRDRAG_EQ_SEED` sets the seed, default 1; `PAIRDRAG_EQ_DRAG` the background drag,
//! default 0.1, whose cube the scheme's turning drift goes as (docs/model.md §5.2);
//! `PAIRDRAG_EQ_DT_SCALE` scales every Δt limit, `PAIRDRAG_EQ_GAP_FRACTION` and
//! `PAIRDRAG_EQ_SPRING_FRACTION` set the deterministic ones. The laws share the dynamics outside the coat,
//! so with one seed their outer bins fluctuate together: compare seeds, not laws, to tell a
//! bias from noise.)
//!
//! The coat holds the pair for about 0.5 % of the time, so one 150 τ_a run of the code
//! (15 min) measures the coat's density to ±0.1–0.15. The two-sphere reference
//! ([`two_sphere_reference`]), an independent implementation of the documented step, takes
//! the code's steps to 10⁻¹⁰ d (`the_code_takes_the_documented_two_sphere_steps`, in the
//! default suite) and runs about 10× faster, so its long runs carry the statistics:
//! `cargo test --release -p pairdrag-core --test brownian_equilibrium reference_samples --
//! --ignored --nocapture`.

use pairdrag_core::config::{Clock, PoreSize, RunConfig, SpringExponent, Stiffness};
use pairdrag_core::summary::SummaryAccumulator;
use pairdrag_core::{LeesEdwardsBox, Simulation};

#[path = "brownian_equilibrium/two_sphere_reference.rs"]
mod two_sphere_reference;
use two_sphere_reference::Reference;

const BLOCKS: usize = 10;
/// A bin is judged when Boltzmann expects at least this much time in it over the run (τ_a):
/// 0.05 τ_a per block, many visits of a coat bin (a visit of a bin 5·10⁻⁴ d wide at
/// A ≈ 7 500 lasts about w²A/2 ≈ 10⁻³ τ_a). Deeper bins are printed, not judged.
const MIN_EXPECTED_TIME: f64 = 0.5;
const BOX: f64 = 3.0;

/// Bin edges in h (d): logarithmic through the coat, linear outside it.
fn edges() -> Vec<f64> {
    let mut e: Vec<f64> = (0..=8).map(|k| 1e-3 * 20f64.powf(k as f64 / 8.0)).collect();
    e.extend([0.04, 0.08, 0.12, 0.16, 0.2, 0.25, 0.3, 0.4, 0.5]);
    e
}

/// The number in environment variable `name`, if it is set and parses.
fn env_number<T: std::str::FromStr>(name: &str) -> Option<T> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}

fn config(spring_p: f64, time: f64) -> RunConfig {
    let mut c = RunConfig::default();
    c.flow.pe = Some(0.0);
    let coat = c.model.law.coated_mut().unwrap();
    coat.spring_k = Stiffness::new(1e4).unwrap();
    coat.spring_p = SpringExponent::new(spring_p).unwrap();
    coat.pore_size = PoreSize::new(0.005).unwrap();
    c.model.background_drag = pairdrag_core::config::DragFraction::new(0.1).unwrap();
    c.run.time = Some(time);
    c.run.sample_every = 0.01;
    c.run.frames_every = 0.0;
    if let Some(seed) = env_number("PAIRDRAG_EQ_SEED") {
        c.system.seed = seed;
    }
    if let Some(f) = env_number("PAIRDRAG_EQ_CB") {
        c.run.dt_brownian_fraction = f;
    }
    if let Some(f) = env_number("PAIRDRAG_EQ_CF") {
        c.run.dt_free_fraction = f;
    }
    if let Some(f) = env_number("PAIRDRAG_EQ_C1") {
        c.run.dt_one_body_fraction = f;
    }
    // the one-body drag sets how much more freely the pair turns than its gap changes
    if let Some(f) = env_number("PAIRDRAG_EQ_DRAG") {
        c.model.background_drag = pairdrag_core::config::DragFraction::new(f).unwrap();
    }
    // the deterministic limits, to show whether they bind at equilibrium
    if let Some(f) = env_number("PAIRDRAG_EQ_GAP_FRACTION") {
        c.run.dt_gap_fraction = f;
    }
    if let Some(f) = env_number("PAIRDRAG_EQ_SPRING_FRACTION") {
        c.run.dt_spring_fraction = f;
    }
    // every Δt limit at once: the scheme's bias goes to zero with Δt
    if let Some(f) = env_number("PAIRDRAG_EQ_DT_SCALE") {
        c.run.dt_scale = f;
    }
    c
}

/// Time spent per bin and block, and the rejected / accepted step counts.
type Histogram = (Vec<Vec<f64>>, u64, u64);

/// Adds the time `dt` of a step that started at gap `gap` and time `t0` to its bin and block.
fn add_time(h: &mut [Vec<f64>], edges: &[f64], time: f64, t0: f64, gap: f64, dt: f64) {
    let block = ((t0 / time * BLOCKS as f64) as usize).min(BLOCKS - 1);
    if let Some(k) = edges.windows(2).position(|w| gap >= w[0] && gap < w[1]) {
        h[block][k] += dt;
    }
}

/// The starting positions of the long runs: two spheres 0.1 d apart in the middle of the box.
const START: [[f64; 3]; 2] = [[1.0, 1.5, 1.5], [2.1, 1.5, 1.5]];

/// The code's run ([`Simulation`]).
fn gap_histogram(c: &RunConfig, time: f64) -> Histogram {
    let mut sim = Simulation::from_positions(c, [BOX; 3], START.to_vec()).unwrap();
    let e = edges();
    let mut h = vec![vec![0.0; e.len() - 1]; BLOCKS];
    let b = LeesEdwardsBox::new([BOX; 3]);
    while sim.time() < time * (1.0 - 1e-12) {
        let t0 = sim.time();
        let p = sim.positions();
        let d = b.minimum_image(pairdrag_core::vec3::sub(p[1], p[0]));
        let gap = pairdrag_core::vec3::norm(d) - 1.0;
        sim.advance(time, &mut ()).unwrap();
        add_time(&mut h, &e, time, t0, gap, sim.time() - t0);
    }
    let stats = sim.stats();
    (h, stats.rejected_steps, stats.steps)
}

/// The same run by the two-sphere reference ([`Reference`]), with no sample boundaries.
fn reference_histogram(c: &RunConfig, time: f64) -> Histogram {
    let reference = Reference::new(c, BOX);
    let e = edges();
    let mut h = vec![vec![0.0; e.len() - 1]; BLOCKS];
    let b = LeesEdwardsBox::new([BOX; 3]);
    let (mut x, mut t, mut steps, mut rejected) = (START, 0.0, 0u64, 0u64);
    let mut bound: std::collections::BTreeMap<String, u64> = Default::default();
    while t < time {
        let d = b.minimum_image(pairdrag_core::vec3::sub(x[1], x[0]));
        let gap = pairdrag_core::vec3::norm(d) - 1.0;
        let (step, limit) = reference.step(x, steps, f64::INFINITY);
        *bound.entry(format!("{limit:?}")).or_default() += 1;
        add_time(&mut h, &e, time, t, gap, step.dt);
        (x, t) = (step.x1.map(|p| b.wrap(p)), t + step.dt);
        steps += 1;
        rejected += u64::from(step.rejected);
    }
    println!("steps by the limit that set them: {bound:?}");
    (h, rejected, steps)
}

/// ∫ (1 + h)² exp(−U(h)) dh over each bin, U(h) = ∫_h^∞ F_c dh' of the run's spring.
fn reference(c: &RunConfig) -> Vec<f64> {
    let law = pairdrag_core::laws::PairLaw::from_model(&c.model);
    let e = edges();
    let fine = 20_000;
    // U on a fine grid from the outside in
    let (lo, hi): (f64, f64) = (1e-4, 0.5);
    let hs: Vec<f64> = (0..=fine)
        .map(|k| lo * (hi / lo).powf(k as f64 / fine as f64))
        .collect();
    let mut u = vec![0.0; hs.len()];
    for k in (0..fine).rev() {
        let f = 0.5 * (law.spring(hs[k]).force + law.spring(hs[k + 1]).force);
        u[k] = u[k + 1] + f * (hs[k + 1] - hs[k]);
    }
    let mut w = vec![0.0; e.len() - 1];
    for k in 0..fine {
        let hm = 0.5 * (hs[k] + hs[k + 1]);
        let um = 0.5 * (u[k] + u[k + 1]);
        if let Some(b) = e.windows(2).position(|x| hm >= x[0] && hm < x[1]) {
            w[b] += (1.0 + hm).powi(2) * (-um).exp() * (hs[k + 1] - hs[k]);
        }
    }
    w
}

/// One gap bin (or range of bins): its edges, density over Boltzmann with its block error, and the time the
/// Boltzmann density expects there over the whole run (τ_a).
struct Bin {
    h: f64,
    hi: f64,
    ratio: f64,
    err: f64,
    expected_time: f64,
}

/// Gap ranges (d) judged as one bin besides the bins themselves: the coat from the bin at
/// 0.0045 d to its edge, and
/// the lubrication zone outside it. Neighbouring bins are strongly correlated (one long
/// excursion away from contact lowers them all), so a deficit shared by several bins is
/// judged by the time spent in their range, with its own block error.
const RANGES: [(f64, f64); 2] = [(0.004, 0.02), (0.02, 0.25)];

/// Density over reference per bin, then per range of [`RANGES`], with block errors, all
/// normalised on the bins beyond the cutoff (h ≥ 0.3).
fn compare(c: &RunConfig, (h, rejected, steps): Histogram) -> (Vec<Bin>, u64, u64) {
    let w = reference(c);
    let e = edges();
    let outer: Vec<usize> = (0..w.len()).filter(|&k| e[k] >= 0.3).collect();
    let norm_w: f64 = outer.iter().map(|&k| w[k]).sum();
    // bins 0..w.len(), then one per range
    let groups: Vec<Vec<usize>> = (0..w.len())
        .map(|k| vec![k])
        .chain(RANGES.iter().map(|&(lo, hi)| {
            (0..w.len())
                .filter(|&k| e[k] >= lo * (1.0 - 1e-9) && e[k + 1] <= hi * (1.0 + 1e-9))
                .collect()
        }))
        .collect();
    let ratio = |hist: &[f64]| -> Vec<f64> {
        let norm_h: f64 = outer.iter().map(|&k| hist[k]).sum();
        groups
            .iter()
            .map(|g| {
                let got: f64 = g.iter().map(|&k| hist[k]).sum();
                let want: f64 = g.iter().map(|&k| w[k]).sum();
                (got / norm_h) / (want / norm_w)
            })
            .collect()
    };
    let per_block: Vec<Vec<f64>> = h.iter().map(|b| ratio(b)).collect();
    let total: Vec<f64> = (0..w.len()).map(|k| h.iter().map(|b| b[k]).sum()).collect();
    let outer_time: f64 = outer.iter().map(|&k| total[k]).sum();
    let mean = ratio(&total);
    println!(
        "{steps} steps, {rejected} rejected ({:.3} %)",
        100.0 * rejected as f64 / steps as f64
    );
    let bins = groups
        .iter()
        .enumerate()
        .map(|(k, g)| {
            let xs: Vec<f64> = per_block.iter().map(|r| r[k]).collect();
            let m = xs.iter().sum::<f64>() / BLOCKS as f64;
            let var = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (BLOCKS - 1) as f64;
            let err = (var / BLOCKS as f64).sqrt();
            let expected_time = g.iter().map(|&k| w[k]).sum::<f64>() / norm_w * outer_time;
            let (lo, hi) = (e[g[0]], e[g[g.len() - 1] + 1]);
            let what = if g.len() > 1 { " (range)" } else { "" };
            println!(
                "  h ∈ [{lo:.4}, {hi:.4}){what}: density / Boltzmann = {:.3} ± {:.3} (Boltzmann time {:.3} τ_a)",
                mean[k],
                err,
                expected_time
            );
            Bin {
                h: lo,
                hi,
                ratio: mean[k],
                err,
                expected_time,
            }
        })
        .collect();
    (bins, rejected, steps)
}

/// A short stretch of the equilibrium run (in the default test suite): the Δt limits leave
/// well under 1 % of attempts rejected (the rules before 2026-12-23 rejected 4.3 per accepted
/// step here), the pair limit sets Δt while the pair is within the cutoff and the one-body
/// limit while it is apart.
#[test]
fn two_spheres_at_equilibrium_rarely_reject_a_step() {
    let time = 0.05;
    let c = config(1.0, time);
    let pos = vec![[1.0, 1.5, 1.5], [2.1, 1.5, 1.5]];
    let mut sim = Simulation::from_positions(&c, [BOX; 3], pos).unwrap();
    let mut acc = SummaryAccumulator::new(0.0, 2);
    acc.clock = Clock::Time;
    sim.run(&mut acc).unwrap();
    let (stats, limits) = (sim.stats(), sim.dt_limit_counts());
    // an equilibrium run: no strain, it ends at run.time exactly and samples every 0.01 τ_a
    assert_eq!(sim.strain(), 0.0);
    assert_eq!(sim.time(), time);
    assert_eq!(stats.samples, 5, "samples at t = 0, 0.01, …, 0.04");
    let nums = acc.numbers();
    assert!(nums.viscosity.mean.is_nan() && nums.n1_over_pe.mean.is_nan());
    assert!(nums.stress.xy.mean.is_finite() && nums.stress.brownian_n1.mean.is_finite());
    assert!(stats.steps > 1000, "{stats:?}");
    assert!(
        (stats.rejected_steps as f64) < 0.01 * stats.steps as f64,
        "{stats:?}"
    );
    assert!(limits.brownian > 0 && limits.one_body > 0, "{limits:?}");
}

/// Two spheres half way into the lubrication zone (h = 0.05 d) are not moved across their axis
/// by a quarter skin: every particle's step is bounded by c_f ζ s²/2. With the pair limit
/// alone (Δt ≈ 1.6·10⁻⁵ τ_a there, 0.009 d per axis), 11 of the 120 steps of this run were
/// rejected (2026-12-24).
#[test]
fn a_pair_in_the_lubrication_zone_is_not_moved_a_quarter_skin() {
    let time = 2e-3;
    let mut c = config(1.0, time);
    c.run.sample_every = time;
    let pos = vec![[1.0, 1.5, 1.5], [2.05, 1.5, 1.5]];
    let mut sim = Simulation::from_positions(&c, [BOX; 3], pos).unwrap();
    sim.run(&mut ()).unwrap();
    let (stats, limits) = (sim.stats(), sim.dt_limit_counts());
    assert_eq!(stats.rejected_steps, 0, "{stats:?} {limits:?}");
    assert!(limits.one_body > 0, "{limits:?}");
}

/// A Hookean pair (coat energy finite at contact) started at the cores, h = 2·10⁻⁷ d, where
/// Brownian motion brings it, is not held there by its own noise: the gap limit reads this
/// step's deterministic ḣ. With ḣ from the previous step's total velocity, whose Brownian part
/// grows as 1/√Δt, the gap limit was Δt ≈ (c_g²/2) A h² and this run fell below run.dt_min
/// within its first steps (docs/model.md §6.4). Here the pair limit, whose length is floored at
/// run.dt_brownian_gap_floor, sets every step while the pair is that close.
#[test]
fn a_hookean_pair_at_the_cores_keeps_steps_of_the_brownian_limit() {
    use pairdrag_core::config::SpringKind;
    let time = 2e-4;
    let mut c = config(1.0, time);
    c.model.law.coated_mut().unwrap().spring_law = SpringKind::Hookean;
    c.run.sample_every = time;
    let pos = vec![[1.0, 1.5, 1.5], [2.0 + 2e-7, 1.5, 1.5]];
    let mut sim = Simulation::from_positions(&c, [BOX; 3], pos).unwrap();
    sim.run(&mut ()).unwrap();
    let (stats, limits) = (sim.stats(), sim.dt_limit_counts());
    assert_eq!(sim.time(), time);
    // near the cores the pair limit c_B A h_f² is ~10⁻⁷ τ_a: about a thousand steps, not the
    // 10⁻¹² τ_a (run.dt_min) of a limit ∝ h²
    assert!(stats.steps < 100_000, "{stats:?} {limits:?}");
    assert!(limits.brownian > limits.gap, "{limits:?}");
}

/// The laws of the long validation: the power spring (p = 1 and 3), the Hookean and
/// Alexander–de Gennes springs with the Darcy coat lubrication, and the power spring (p = 1)
/// with the multiplicative coat form.
fn case(name: &str, time: f64) -> RunConfig {
    use pairdrag_core::config::{CoatLubricationKind, SpringKind};
    let mut c = config(1.0, time);
    let coat = c.model.law.coated_mut().unwrap();
    match name {
        "power1" => {}
        "power3" => coat.spring_p = SpringExponent::new(3.0).unwrap(),
        "hookean" => coat.spring_law = SpringKind::Hookean,
        "adg" => coat.spring_law = SpringKind::AlexanderDeGennes,
        "multiplicative" => coat.coat_lubrication = CoatLubricationKind::Multiplicative,
        other => panic!("unknown case {other}: power1, power3, hookean, adg, multiplicative"),
    }
    c
}

/// Every case of `PAIRDRAG_EQ_CASES` (comma-separated, default all) for `PAIRDRAG_EQ_TIME`
/// τ_a (default `default_time`), its histogram from `histogram`, judged by [`judge`].
fn judge_every_case(default_time: f64, who: &str, histogram: fn(&RunConfig, f64) -> Histogram) {
    let time: f64 = std::env::var("PAIRDRAG_EQ_TIME")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or(default_time);
    let cases = std::env::var("PAIRDRAG_EQ_CASES")
        .unwrap_or("power1,power3,hookean,adg,multiplicative".into());
    let mut bad = Vec::new();
    for name in cases.split(',') {
        let c = case(name, time);
        println!("{who}, case {name}, {time} τ_a");
        judge(name, compare(&c, histogram(&c, time)), &mut bad);
    }
    assert!(bad.is_empty(), "bins off the Boltzmann density: {bad:#?}");
}

/// Every bin from 10⁻³ d to half the box that Boltzmann visits long enough
/// ([`MIN_EXPECTED_TIME`]) within 3σ (σ at least 0.02) of the Boltzmann density, and
/// rejections below 1 % of the accepted steps; what is off goes to `bad`.
fn judge(name: &str, (bins, rejected, steps): (Vec<Bin>, u64, u64), bad: &mut Vec<String>) {
    if rejected as f64 >= 0.01 * steps as f64 {
        bad.push(format!("{name}: {rejected} rejected of {steps} steps"));
    }
    for b in bins {
        if b.h < 1e-3 {
            continue;
        }
        if b.expected_time < MIN_EXPECTED_TIME {
            println!("  h ∈ [{}, {}): too rarely visited to judge", b.h, b.hi);
            continue;
        }
        if (b.ratio - 1.0).abs() > 3.0 * b.err.max(0.02) {
            bad.push(format!(
                "{name}, h ∈ [{}, {}): {:.3} ± {:.3}",
                b.h, b.hi, b.ratio, b.err
            ));
        }
    }
}

/// The code, every case (or those of `PAIRDRAG_EQ_CASES`) for `PAIRDRAG_EQ_TIME` τ_a
/// (default 100), judged by [`judge`]. A Hookean coat (finite energy at contact) brings the
/// pair to the inner guard: that run must reach its end.
/// `PAIRDRAG_EQ_CASES=hookean PAIRDRAG_EQ_TIME=50 cargo test --release -p pairdrag-core
/// --test brownian_equilibrium two_coated -- --ignored --nocapture`
#[test]
#[ignore = "long: a Brownian equilibrium run, see the module doc for the command"]
fn two_coated_spheres_sample_the_boltzmann_gap_distribution() {
    judge_every_case(100.0, "code", gap_histogram);
}

/// The two-sphere reference, every case for `PAIRDRAG_EQ_TIME` τ_a (default 1000, about
/// 10 min per case): the stationary distribution of the documented rules, with the
/// statistics of seven runs of the code, judged by [`judge`].
/// `cargo test --release -p pairdrag-core --test brownian_equilibrium reference_samples --
/// --ignored --nocapture`
#[test]
#[ignore = "long: see the doc comment for the command"]
fn the_two_sphere_reference_samples_the_boltzmann_gap_distribution() {
    judge_every_case(1000.0, "reference", reference_histogram);
}

/// The code's steps are the documented ones: at every step of short equilibrium runs (from
/// beyond the cutoff, the lubrication zone, the coat, and a Hookean pair at the cores, where
/// attempts are rejected), the reference started from the code's positions takes the same
/// Δt (relative 10⁻⁹), under the same limit, rejects as many attempts and ends within
/// 10⁻¹⁰ d of the code. The solver tolerance is 10⁻¹², so that the two solves agree to
/// round-off.
#[test]
fn the_code_takes_the_documented_two_sphere_steps() {
    use pairdrag_core::config::SpringKind;
    use two_sphere_reference::Limit;
    let cases: [(&str, f64, f64); 4] = [
        ("power1", 0.3, 2e-3),
        ("power1", 0.1, 2e-3),
        ("power1", 0.008, 2e-3),
        ("hookean", 2e-7, 2e-4),
    ];
    let b = LeesEdwardsBox::new([BOX; 3]);
    let (mut all_limits, mut all_rejected) = (Vec::new(), 0);
    for (law, gap, time) in cases {
        let mut c = config(1.0, time);
        if law == "hookean" {
            c.model.law.coated_mut().unwrap().spring_law = SpringKind::Hookean;
        }
        c.run.cg_tolerance = 1e-12;
        c.run.sample_every = time / 4.0;
        let reference = Reference::new(&c, BOX);
        let pos = vec![[1.0, 1.5, 1.5], [2.0 + gap, 1.5, 1.5]];
        let mut sim = Simulation::from_positions(&c, [BOX; 3], pos).unwrap();
        let (mut limits, mut rejected) = (Vec::new(), 0);
        while sim.time() < time * (1.0 - 1e-12) {
            let x0 = [sim.positions()[0], sim.positions()[1]];
            let (t0, step0) = (sim.time(), sim.state().step);
            let plan = pairdrag_core::schedule::plan_step(sim.params(), sim.state(), time).unwrap();
            let rejected0 = sim.stats().rejected_steps;
            let counts0 = sim.dt_limit_counts();
            let (want, limit) = reference.step(x0, step0, plan.boundary - t0);
            sim.advance(time, &mut ()).unwrap();
            let dt = sim.time() - t0;
            let what = format!("{law} from h = {gap}, step {step0}, {limit:?}");
            assert!(
                (dt - want.dt).abs() <= 1e-9 * want.dt,
                "{what}: Δt {dt} against {}",
                want.dt
            );
            let code_rejected = sim.stats().rejected_steps - rejected0;
            assert_eq!(code_rejected, u64::from(want.rejected), "{what}");
            for k in 0..2 {
                let d = b.minimum_image(pairdrag_core::vec3::sub(sim.positions()[k], want.x1[k]));
                assert!(
                    pairdrag_core::vec3::norm(d) < 1e-10,
                    "{what}: sphere {k} off by {d:?}"
                );
            }
            // the limit the code counted for this step is the reference's
            let counts = sim.dt_limit_counts();
            let code_limit = [
                (counts.gap - counts0.gap, "gap"),
                (counts.spring - counts0.spring, "spring"),
                (counts.brownian - counts0.brownian, "brownian"),
                (counts.one_body - counts0.one_body, "one_body"),
                (counts.boundary - counts0.boundary, "boundary"),
                (counts.halved - counts0.halved, "halved"),
            ]
            .into_iter()
            .find(|(n, _)| *n > 0)
            .map(|(_, l)| l);
            let expected = match (want.rejected, limit) {
                (1.., _) => "halved",
                (0, Limit::Gap) => "gap",
                (0, Limit::Spring) => "spring",
                (0, Limit::Brownian | Limit::Approach) => "brownian",
                (0, Limit::OneBody | Limit::Free) => "one_body",
                (0, Limit::Boundary) => "boundary",
            };
            assert_eq!(code_limit, Some(expected), "{what}");
            limits.push(limit);
            rejected += want.rejected;
        }
        println!(
            "{law} from h = {gap}: {} steps, {rejected} rejected",
            limits.len()
        );
        assert!(
            limits.len() > 100,
            "{law} from h = {gap}: {} steps",
            limits.len()
        );
        all_limits.extend(limits);
        all_rejected += rejected;
    }
    // the comparison went through every limit the two spheres meet and through retries
    for l in [
        Limit::Brownian,
        Limit::Approach,
        Limit::OneBody,
        Limit::Free,
    ] {
        assert!(all_limits.contains(&l), "no step under {l:?}");
    }
    assert!(all_rejected > 0, "no rejected attempt compared");
}
