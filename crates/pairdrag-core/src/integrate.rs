//! The Ball–Melrose mid-point step (docs/model.md §5.2) with step rejection (§6.6).
//!
//! One step from X₀ at strain γ₀ (positions wrapped at the start of the step):
//! 1. pairs, forcing F_C + F_E and the Brownian forcing F_B (noise keyed by seed, step, i, j)
//!    at X₀; with F_B the deterministic part R(X₀) U_D = F_C + F_E is solved here; Δt from the
//!    limits of §6.4 (ḣ from U_D when it is solved), clipped to land on the next sample
//!    boundary ([`crate::timestep`]);
//! 2. solve R(X₀) U₀ = F_C + F_E + F_B (with F_B: R U_B = F_B, U₀ = U_D + U_B); predictor
//!    X' = X₀ + Δt (U₀ + γ̇ y₀ e_x), unwrapped;
//! 3. at X' with the Lees–Edwards offset of γ₀ + γ̇Δt: solve R(X') U' = F_C(X') + F_E(X') + F'_B
//!    − 2K, F'_B the same deviates and amplitudes with each pair's squeeze noise along its
//!    axis at X', K the turning correction ([`turned_noise`]; pairs that entered the cutoff
//!    get drag, no noise);
//! 4. X₁ = X₀ + (Δt/2)(U₀ + U' + γ̇ (y₀ + y') e_x), then wrap.
//!    A gap ≤ h_min at X' or X₁, or displacements the Verlet list does not cover, reject the
//!    attempt: Δt is halved and the deviates are drawn afresh (keyed by step and attempt).
//!
//! With shear modes the unknowns U are (u, w): 2N vectors, w = ω − Ω∞ (only u moves the
//! particles). Under stress control step 1 also solves R U_C = F_C and R U_E = F_E(γ̇ = 1) at
//! X₀ and takes the rate that gives the target deterministic σxy
//! ([`crate::stress_control`]); the whole step then runs at that rate. On sampling steps the
//! parts are solved apart ([`crate::sample`]).

use crate::config::Clock;
use crate::error::{SimError, STAGE0, STAGE1};
use crate::factor_policy;
use crate::lees_edwards::LeesEdwardsBox;
use crate::measure::lap;
use crate::neighbours::VerletList;
use crate::observe::Observer;
use crate::params::{Flow, Params};
use crate::resistance::ClosestPair;
use crate::stage_solve::{solver_of, StageSolve, StageWarm, Terms};
use crate::state::State;
use crate::timestep::{choose_dt, Attempt};
use crate::vec3::{add, dot, norm, scale, sub, V3};
use crate::workspace::Workspace;
use rayon::prelude::*;
use std::time::Instant;

/// What one step is asked to do, from the sampling schedule ([`crate::schedule`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepPlan {
    /// Build a sample of this step and hand it to the observer.
    pub sampling: bool,
    /// With a frame (positions and velocities) in the sample.
    pub frame: bool,
    /// The strain the step must not pass (the next sample boundary, or the end).
    pub boundary: f64,
}

/// Which stages are solved in two parts (deterministic and Brownian): stage 0 always (its
/// deterministic part is solved before Δt is chosen), stage 1 on sampling steps; never
/// without noise.
#[derive(Clone, Copy, Debug)]
struct Splits {
    stage0: bool,
    stage1: bool,
}

/// The verdict on an attempt once its corrector is known.
enum Verdict {
    Accepted,
    /// A gap ≤ h_min at X' or X₁.
    Overlap(ClosestPair),
    /// The Verlet list does not cover the attempt's displacements; they are short enough
    /// for a list rebuilt at X₀ to cover them.
    Uncovered,
    /// A particle moves by more than a quarter of the skin in the attempt: too long a step,
    /// whatever the list (so the verdict does not depend on when the list was built, and a
    /// run restored from a checkpoint, whose list is new, takes the same steps).
    TooLong,
}

/// One accepted step (with as many rejected attempts as needed): advances `s` by one step
/// and, when `plan.sampling`, hands its sample to `observer`. On error the state is the one
/// at the start of the step.
pub fn step(
    p: &Params,
    s: &mut State,
    ws: &mut Workspace,
    plan: StepPlan,
    observer: &mut dyn Observer,
) -> Result<(), SimError> {
    let mut t = Instant::now();
    let b0 = s.le_box(s.strain);
    prepare(p, s, ws, &b0, &mut t)?;
    let rate = ws.rate;
    let choice = {
        // ḣ from this step's deterministic velocity where `prepare` solved it (its noise
        // would make the gap limit a Brownian limit with no floor, docs/model.md §6.4, and
        // under stress control the rate can change a lot from step to step); otherwise
        // from the previous step's velocities
        let u = if deterministic_first(p) {
            &ws.stage0.u
        } else {
            &s.warm.unknowns
        };
        choose_dt(p, &ws.stage0.pairs, u, rate)
    };
    lap(&mut t, &mut ws.meters.times.time_step);
    // Δt to the boundary on the run's clock: strain at rate γ̇, or time at Pe = 0
    let clock_rate = match p.schedule.clock {
        Clock::Strain => rate,
        Clock::Time => 1.0,
    };
    let mut attempt = Attempt::first(&choice, (plan.boundary - p.progress(s)) / clock_rate);
    let mut list_fresh = false;
    let splits = Splits {
        stage0: p.brownian,
        stage1: p.brownian && plan.sampling,
    };
    loop {
        attempt.check_collapse(p, s.step, s.strain)?;
        scale_noise(p, ws, attempt.dt);
        lap(&mut t, &mut ws.meters.times.brownian);
        let strain1 = predictor(p, s, ws, &attempt, &plan, splits, &mut t)?;
        let b1 = s.le_box(strain1);
        lap(&mut t, &mut ws.meters.times.integrate);
        match corrector(p, s, ws, &b1, strain1, &attempt, &plan, splits, &mut t)? {
            Verdict::Accepted => {}
            Verdict::Uncovered if !list_fresh => {
                // rebuild at X0 and redo the attempt with the same Δt (the pairs at
                // X0, and so the forcing and stage-0 solutions, are unchanged)
                ws.neighbours.rebuild(&b0, &s.pos, s.strain);
                list_fresh = true;
                lap(&mut t, &mut ws.meters.times.neighbours);
                let nb = &ws.neighbours.list;
                ws.stage0.pairs.update(nb, &b0, &s.pos, &s.radii, &p.law);
                lap(&mut t, &mut ws.meters.times.pairs);
                continue;
            }
            Verdict::Uncovered | Verdict::TooLong => {
                // one step moves particles by more than the skin allows: shorten it
                attempt.halvings += 1;
                s.stats.rejected_steps += 1;
                attempt.halve();
                redraw_noise(p, s, ws, attempt.halvings);
                continue;
            }
            Verdict::Overlap(c) => {
                attempt.culprit = Some((c.i, c.j, c.gap));
                attempt.halvings += 1;
                s.stats.rejected_steps += 1;
                if attempt.halvings > p.dt.max_rejections {
                    return Err(overlap(s, c, attempt.halvings - 1, attempt.dt));
                }
                attempt.halve();
                redraw_noise(p, s, ws, attempt.halvings);
                continue;
            }
        }
        if plan.sampling {
            crate::sample::emit(p, s, ws, attempt.dt, plan.frame, observer)?;
        }
        let time1 = match p.schedule.clock {
            Clock::Time if attempt.lands => plan.boundary,
            _ => s.time + attempt.dt,
        };
        return commit(p, s, ws, &b1, (strain1, time1), &attempt, splits);
    }
}

/// The failure of a step at `s` whose closest pair `c` overlaps after `halvings` halvings
/// (the last attempt's Δt `dt`; 0 and 0 for an overlap at the step's start).
fn overlap(s: &State, c: ClosestPair, halvings: u32, dt: f64) -> SimError {
    SimError::Overlap {
        step: s.step,
        strain: s.strain,
        i: c.i,
        j: c.j,
        gap: c.gap,
        halvings,
        dt,
    }
}

/// Whether step 1 solves stage 0's deterministic part, before Δt is chosen: with Brownian
/// forces (Δt then comes from the deterministic ḣ, and only the Brownian part is solved
/// again when an attempt is rejected) and under stress control (it solves for the rate).
fn deterministic_first(p: &Params) -> bool {
    p.brownian || p.stress_controlled()
}

/// Step 1 at X₀: the Verlet list when due, the stage-0 pairs (an overlap there fails the
/// step), the factor when due, the rate and deterministic forcing (and, when
/// [`deterministic_first`], its solve), the unit noise.
fn prepare(
    p: &Params,
    s: &mut State,
    ws: &mut Workspace,
    b0: &LeesEdwardsBox,
    t: &mut Instant,
) -> Result<(), SimError> {
    if ws.neighbours.tracker.needs_rebuild(s.strain) {
        ws.neighbours.rebuild(b0, &s.pos, s.strain);
    }
    lap(t, &mut ws.meters.times.neighbours);
    let st0 = &mut ws.stage0;
    st0.pairs
        .update(&ws.neighbours.list, b0, &s.pos, &s.radii, &p.law);
    if let Some(c) = st0.pairs.closest.filter(|c| c.gap <= p.law.min_gap) {
        return Err(overlap(s, c, 0, 0.0));
    }
    st0.update_components(p.drag.is_on());
    lap(t, &mut ws.meters.times.pairs);
    factor_policy::refresh_before_step(p, s, ws)?;
    lap(t, &mut ws.meters.times.solve);
    match p.flow {
        Flow::Stress { target, min_rate } => {
            lap(t, &mut ws.meters.times.pairs);
            let geometry = (s.pos.len(), s.volume());
            let mut solver = solver_of!(p, ws, s);
            ws.rate = crate::stress_control::solve_rate(
                &mut solver,
                &mut ws.stage0,
                &mut ws.stress_control,
                &s.warm,
                target,
                min_rate,
                geometry,
                &mut ws.meters.dt_limits,
            )?;
            lap(t, &mut ws.meters.times.solve);
        }
        Flow::Rate(rate) => {
            ws.rate = rate;
            let st0 = &mut ws.stage0;
            st0.pairs.deterministic_forcing(rate, &mut st0.forcing);
            lap(t, &mut ws.meters.times.pairs);
            if deterministic_first(p) {
                let mut solver = solver_of!(p, ws, s);
                let st0 = &mut ws.stage0;
                let (comps, rhs) = (st0.components.as_ref(), Terms::One(&st0.forcing));
                let warm = Some(Terms::One(&s.warm.unknowns));
                solver.solve(STAGE0, &st0.pairs, comps, rhs, &mut st0.u, warm)?;
                lap(t, &mut ws.meters.times.solve);
            }
        }
    }
    redraw_noise(p, s, ws, 0);
    lap(t, &mut ws.meters.times.brownian);
    Ok(())
}

/// The unit deviates of attempt `rejected` (0 for the first) of this step, keyed by the step
/// and the attempt. A rejected attempt is retried with fresh deviates rather than the same
/// ones rescaled: a rejection depends on the noise that caused it, and retrying that noise
/// at a shorter Δt would keep the rejected displacement's direction, biasing the sampled
/// distribution towards where rejections happen (docs/model.md §6.6). Steps below 2⁴⁸ keep
/// the key of their first attempt distinct from every retry.
fn redraw_noise(p: &Params, s: &State, ws: &mut Workspace, rejected: u32) {
    if p.brownian {
        let key = s.step ^ (u64::from(rejected) << 48);
        ws.stage0
            .pairs
            .brownian_forcing_unit(p.seed, key, &p.drag, &mut ws.noise_unit);
    }
}

/// F_B of this attempt: the unit deviates scaled by 1/√Δt (zero without noise).
fn scale_noise(p: &Params, ws: &mut Workspace, dt: f64) {
    let inv_sqrt_dt = 1.0 / dt.sqrt();
    for (f, fu) in ws.noise.iter_mut().zip(&ws.noise_unit) {
        *f = if p.brownian {
            scale(inv_sqrt_dt, *fu)
        } else {
            [0.0; 3]
        };
    }
}

/// Step 2: the stage-0 solve and the predictor X' = X₀ + Δt (U₀ + γ̇ y₀ e_x); returns the
/// strain at X' (the boundary's when the attempt lands on it).
fn predictor(
    p: &Params,
    s: &mut State,
    ws: &mut Workspace,
    attempt: &Attempt,
    plan: &StepPlan,
    splits: Splits,
    t: &mut Instant,
) -> Result<f64, SimError> {
    let (rate, dt) = (ws.rate, attempt.dt);
    let how = StageSolve::choose(splits.stage0, plan.sampling, deterministic_first(p));
    let warm = StageWarm {
        deterministic: &s.warm.unknowns,
        brownian: None,
    };
    let mut solver = solver_of!(p, ws, s);
    solver.solve_stage(STAGE0, &mut ws.stage0, &ws.noise, warm, how)?;
    lap(t, &mut ws.meters.times.solve);
    for k in 0..s.pos.len() {
        let x = s.pos[k];
        let v = add(ws.stage0.total(splits.stage0, k), [rate * x[1], 0.0, 0.0]);
        ws.x_pred[k] = add(x, scale(dt, v));
    }
    Ok(if attempt.lands && p.schedule.clock == Clock::Strain {
        plan.boundary
    } else {
        s.strain + rate * dt
    })
}

/// Steps 3–4: the stage-1 pairs at X' (in box `b1` at `strain1`), their solve, the
/// corrector X₁, and the checks that decide the attempt: overlaps at X' and X₁, and the
/// Verlet list's coverage of the attempt.
#[allow(clippy::too_many_arguments)]
fn corrector(
    p: &Params,
    s: &mut State,
    ws: &mut Workspace,
    b1: &LeesEdwardsBox,
    strain1: f64,
    attempt: &Attempt,
    plan: &StepPlan,
    splits: Splits,
    t: &mut Instant,
) -> Result<Verdict, SimError> {
    let (rate, dt, n) = (ws.rate, attempt.dt, s.pos.len());
    let min_gap = p.law.min_gap;
    let st1 = &mut ws.stage1;
    st1.pairs
        .update(&ws.neighbours.list, b1, &ws.x_pred, &s.radii, &p.law);
    if let Some(c) = st1.pairs.closest.filter(|c| c.gap <= min_gap) {
        return Ok(Verdict::Overlap(c));
    }
    st1.update_components(p.drag.is_on());
    st1.pairs.deterministic_forcing(rate, &mut st1.forcing);
    lap(t, &mut ws.meters.times.pairs);
    if p.brownian {
        let key = s.step ^ (u64::from(attempt.halvings) << 48);
        turned_noise(p, s, ws, b1, dt, key)?;
        lap(t, &mut ws.meters.times.brownian);
    }
    let how = StageSolve::choose(splits.stage1, plan.sampling, false);
    // each part warm from stage 0's: the noise differs only by the pairs' turning
    let st0 = &ws.stage0;
    let warm = StageWarm {
        deterministic: &st0.u,
        brownian: splits.stage0.then_some(&st0.u_brownian[..]),
    };
    let mut solver = solver_of!(p, ws, s);
    let noise = if p.brownian {
        &ws.noise_turned
    } else {
        &ws.noise
    };
    solver.solve_stage(STAGE1, &mut ws.stage1, noise, warm, how)?;
    lap(t, &mut ws.meters.times.solve);
    for k in 0..n {
        let u_mean = scale(
            0.5,
            add(
                ws.stage0.total(splits.stage0, k),
                ws.stage1.total(splits.stage1, k),
            ),
        );
        let y_mean = 0.5 * (s.pos[k][1] + ws.x_pred[k][1]);
        let d = scale(dt, add(u_mean, [rate * y_mean, 0.0, 0.0]));
        ws.x_new[k] = add(s.pos[k], d);
        // non-affine displacement (relative to γ̇ y₀ dt) for the list tracker
        ws.disp[k] = sub(d, [rate * dt * s.pos[k][1], 0.0, 0.0]);
    }
    let overlap =
        closest_gap(&ws.neighbours.list, b1, &ws.x_new, &s.radii).filter(|c| c.gap <= min_gap);
    // the Verlet list must still hold every pair that can be in range at X' and X1
    let step_max = (0..n)
        .map(|k| {
            let pred = sub(
                sub(ws.x_pred[k], s.pos[k]),
                [rate * dt * s.pos[k][1], 0.0, 0.0],
            );
            norm(pred).max(norm(ws.disp[k]))
        })
        .fold(0.0, f64::max);
    lap(t, &mut ws.meters.times.integrate);
    let tracker = &ws.neighbours.tracker;
    Ok(match overlap {
        Some(c) => Verdict::Overlap(c),
        None if 2.0 * step_max >= 0.5 * tracker.skin() => Verdict::TooLong,
        None if !tracker.covers_step(strain1, step_max) => Verdict::Uncovered,
        None => Verdict::Accepted,
    })
}

/// The corrector's Brownian forcing (docs/model.md §5.2): F_B with each stage-0 pair's
/// squeeze noise f_p along its axis n′ at X′ (in box `b1`) instead of n at X₀, minus 2K.
///
/// Held along n, the pair's large random force would meet, across the turned axis, the small
/// transverse resistance of the particles, and the sideways motion that gives lengthens
/// every pair: a spurious outward drift αΔt/(E⊥³r³). Turned with the axis it has none, and
/// for an isolated pair the step keeps its drift ∇·M exactly. In a network the pair's noise
/// turns its own axis too (its particles' other pairs deflect them), and turning the force
/// adds Δt M Σ_p α_p c_p to the mean step, c_p the force pair g_p on i, −g_p on j,
/// g_p = (I − nn)((M b_p)_j − (M b_p)_i)/r, b_p = (n on i, −n on j). K estimates
/// Σ_p α_p c_p without bias from one probe: G = Σ_p √(2α_p) η_p b_p with fresh deviates η,
/// d = R(X₀)⁻¹ G, K = Σ_p ½√(2α_p) η_p ĉ_p with ĝ_p = (I − nn)(d_j − d_i)/r, since
/// E[√(2α_p) η_p d] = 2α_p M b_p. −2K in the corrector's forcing moves the step by
/// −Δt M(X′)K = −Δt M(X₀)K to first order. For an isolated pair d_j − d_i lies along n and
/// K = 0. `key` is the attempt's noise key.
fn turned_noise(
    p: &Params,
    s: &mut State,
    ws: &mut Workspace,
    b1: &LeesEdwardsBox,
    dt: f64,
    key: u64,
) -> Result<(), SimError> {
    let n = s.pos.len();
    let tn = &mut ws.turning;
    let pairs = &ws.stage0.pairs;
    pairs.normal_noise_unit(p.seed, key, &mut tn.normals);
    let inv_sqrt_dt = 1.0 / dt.sqrt();
    let x_pred = &ws.x_pred;
    pairs
        .pairs
        .par_iter()
        .zip(&tn.normals)
        .with_min_len(1024)
        .map(|(q, f)| {
            let d = b1.minimum_image(sub(x_pred[q.j as usize], x_pred[q.i as usize]));
            let turned = scale(1.0 / norm(d), d);
            scale(f * inv_sqrt_dt, sub(turned, q.n))
        })
        .collect_into_vec(&mut tn.per_pair);
    pairs.gather_pair_vectors(&tn.per_pair, &mut ws.noise_turned);
    for (t, f) in ws.noise_turned.iter_mut().zip(&ws.noise) {
        *t = add(*t, *f);
    }
    if pairs.pairs.is_empty() {
        return Ok(());
    }
    // the probe and its response at X₀
    pairs.turning_probe_unit(p.seed, key, &mut tn.probe_amplitudes);
    tn.per_pair.clear();
    tn.per_pair.extend(
        pairs
            .pairs
            .iter()
            .zip(&tn.probe_amplitudes)
            .map(|(q, a)| scale(*a, q.n)),
    );
    tn.probe.resize(ws.noise.len(), [0.0; 3]);
    tn.response.resize(ws.noise.len(), [0.0; 3]);
    tn.correction.resize(ws.noise.len(), [0.0; 3]);
    pairs.gather_pair_vectors(&tn.per_pair, &mut tn.probe);
    let comps = ws.stage0.components.as_ref();
    let mut solver = solver_of!(p, ws, s);
    let rhs = Terms::One(&tn.probe);
    solver.solve(STAGE0, pairs, comps, rhs, &mut tn.response, None)?;
    let d = &tn.response[..n];
    pairs
        .pairs
        .par_iter()
        .zip(&tn.probe_amplitudes)
        .with_min_len(1024)
        .map(|(q, a)| {
            let rel = sub(d[q.j as usize], d[q.i as usize]);
            let across = sub(rel, scale(dot(rel, q.n), q.n));
            scale(0.5 * a / q.r, across)
        })
        .collect_into_vec(&mut tn.per_pair);
    pairs.gather_pair_vectors(&tn.per_pair, &mut tn.correction);
    for (t, k) in ws.noise_turned.iter_mut().zip(&tn.correction) {
        *t = sub(*t, scale(2.0, *k));
    }
    Ok(())
}

/// Takes the accepted attempt: the warm starts for the next step, X₁ wrapped into the box
/// `b1` of `strain1`, the strain and time at the step's end, the counters, the factor's
/// refresh rule and the Δt counts.
fn commit(
    p: &Params,
    s: &mut State,
    ws: &mut Workspace,
    b1: &LeesEdwardsBox,
    (strain1, time1): (f64, f64),
    attempt: &Attempt,
    splits: Splits,
) -> Result<(), SimError> {
    let mut t = Instant::now();
    let st1 = &ws.stage1;
    let finite = |k| st1.total(splits.stage1, k).iter().all(|c| c.is_finite());
    if !(0..s.warm.unknowns.len()).all(finite) {
        return Err(SimError::NonFinite {
            step: s.step,
            strain: s.strain,
            what: "velocity",
        });
    }
    // the next step's first solve: its deterministic part where that is solved first
    // (this step's at X₀), else the total (this step's at X')
    let deterministic = deterministic_first(p);
    for (k, u) in s.warm.unknowns.iter_mut().enumerate() {
        *u = if deterministic {
            ws.stage0.u[k]
        } else {
            st1.total(splits.stage1, k)
        };
    }
    if p.stress_controlled() {
        let parts = &ws.stress_control;
        s.warm.springs.copy_from_slice(&parts.u_springs);
        s.warm.unit_rate.copy_from_slice(&parts.u_unit_rate);
    }
    ws.neighbours.tracker.add(&ws.disp);
    for (x, x_new) in s.pos.iter_mut().zip(&ws.x_new) {
        *x = b1.wrap(*x_new);
    }
    s.strain = strain1;
    s.time = time1;
    s.step += 1;
    s.stats.steps = s.step;
    let tally = &mut ws.solver.tally;
    factor_policy::after_step(&mut s.factor, ws.solver.factor.is_some(), tally);
    *tally = Default::default();
    attempt.count(&mut ws.meters.dt_limits);
    lap(&mut t, &mut ws.meters.times.integrate);
    Ok(())
}

/// The closest list pair at positions `pos` (ties broken by list order).
fn closest_gap(
    list: &VerletList,
    b: &LeesEdwardsBox,
    pos: &[V3],
    radii: &[f64],
) -> Option<ClosestPair> {
    (0..list.len())
        .into_par_iter()
        .with_min_len(1024)
        .map(|k| {
            let (i, j) = (list.owner[k], list.partners[k]);
            let contact = radii[i as usize] + radii[j as usize];
            let gap = norm(b.minimum_image(sub(pos[j as usize], pos[i as usize]))) - contact;
            (gap, k)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .map(|(gap, k)| ClosestPair {
            i: list.owner[k],
            j: list.partners[k],
            gap,
        })
}

#[cfg(test)]
mod tests {
    use super::{redraw_noise, turned_noise};
    use crate::config::{DragFraction, RunConfig};
    use crate::resistance::Resistance;
    use crate::solve::{solve, CgWorkspace};
    use crate::vec3::{dot, scale, sub, V3};
    use crate::Simulation;

    /// The turning correction K is unbiased: three spheres in a bent chain (pairs (0, 1) along
    /// x and (0, 2) at 120° to it, gaps 0.05 and 0.08 d, background drag 0.1; at 90° the
    /// squeeze modes would not couple), X′ = X₀ and no other noise,
    /// so the corrector's forcing is −2K. Over 40 000 probes its mean matches
    /// Σ_p α_p c_p, c_p = (g_p on i, −g_p on j), g_p = (I − nn)((M b_p)_j − (M b_p)_i)/r, with
    /// M b_p solved for each pair (CG to 10⁻¹²), within 4σ in every component, and that sum
    /// is not small against the error (the bend couples the pairs: the response to one
    /// pair's squeeze turns the other's axis).
    #[test]
    fn the_turning_correction_has_the_mean_of_its_formula() {
        let mut cfg = RunConfig::default();
        cfg.flow.pe = Some(0.0);
        cfg.run.time = Some(1e-3);
        cfg.run.sample_every = 1e-4;
        cfg.model.background_drag = DragFraction::new(0.1).unwrap();
        // particle 2 at 120° from the x axis, centre distance 1.08
        let pos = vec![
            [2.0, 2.0, 2.0],
            [3.05, 2.0, 2.0],
            [1.46, 2.0 + 0.54 * 3f64.sqrt(), 2.0],
        ];
        let mut sim = Simulation::from_positions(&cfg, [5.0; 3], pos).unwrap();
        let (p, s, ws) = sim.parts_mut();
        let b = s.le_box(s.strain);
        ws.stage0
            .pairs
            .update(&ws.neighbours.list, &b, &s.pos, &s.radii, &p.law);
        assert_eq!(ws.stage0.pairs.pairs.len(), 2);
        ws.x_pred.copy_from_slice(&s.pos);
        ws.noise.iter_mut().for_each(|f| *f = [0.0; 3]);
        let draws = 40_000;
        let n = 3;
        let (mut sum, mut sum2) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
        for key in 0..draws {
            turned_noise(p, s, ws, &b, 1.0, key).unwrap();
            for k in 0..n {
                for c in 0..3 {
                    let x = -0.5 * ws.noise_turned[k][c];
                    sum[k][c] += x;
                    sum2[k][c] += x * x;
                }
            }
        }
        // Σ_p α_p c_p from one exact solve per pair
        let pairs = &ws.stage0.pairs;
        let op = Resistance {
            pairs,
            drag: &p.drag,
        };
        let mut want: Vec<V3> = vec![[0.0; 3]; n];
        for q in &pairs.pairs {
            let mut b_p = vec![[0.0; 3]; n];
            b_p[q.i as usize] = q.n;
            b_p[q.j as usize] = scale(-1.0, q.n);
            let mut m_b = vec![[0.0; 3]; n];
            solve(
                &op,
                None,
                &b_p,
                &mut m_b,
                1e-12,
                1000,
                &mut CgWorkspace::default(),
            )
            .unwrap();
            let rel = sub(m_b[q.j as usize], m_b[q.i as usize]);
            let g = scale(1.0 / q.r, sub(rel, scale(dot(rel, q.n), q.n)));
            let a = q.terms.alpha;
            for c in 0..3 {
                want[q.i as usize][c] += a * g[c];
                want[q.j as usize][c] -= a * g[c];
            }
        }
        let mut largest_ratio: f64 = 0.0;
        for k in 0..n {
            for c in 0..3 {
                let mean = sum[k][c] / draws as f64;
                let var = sum2[k][c] / draws as f64 - mean * mean;
                let err = (var / draws as f64).sqrt();
                assert!(
                    (mean - want[k][c]).abs() <= 4.0 * err + 1e-12,
                    "particle {k}, axis {c}: mean {mean} ± {err}, formula {}",
                    want[k][c]
                );
                if err > 0.0 {
                    largest_ratio = largest_ratio.max(want[k][c].abs() / err);
                }
            }
        }
        assert!(
            largest_ratio > 10.0,
            "the formula's K is lost in the noise: {largest_ratio}"
        );
    }

    /// A rejected attempt draws fresh deviates (keyed by the attempt), not the rejected ones
    /// rescaled: attempt 0 reproduces the step's own draw, attempts 1 and 2 differ from it and
    /// from each other in every component.
    #[test]
    fn a_rejected_attempt_draws_fresh_deviates() {
        let mut cfg = RunConfig::default();
        cfg.flow.pe = Some(0.0);
        cfg.run.time = Some(1e-3);
        cfg.run.sample_every = 1e-4;
        let pos = vec![[1.0, 1.5, 1.5], [2.05, 1.5, 1.5]];
        let mut sim = Simulation::from_positions(&cfg, [3.0; 3], pos).unwrap();
        let (p, s, ws) = sim.parts_mut();
        let b = s.le_box(s.strain);
        ws.stage0
            .pairs
            .update(&ws.neighbours.list, &b, &s.pos, &s.radii, &p.law);
        let mut draw = |rejected| {
            redraw_noise(p, s, ws, rejected);
            ws.noise_unit.clone()
        };
        let (first, again, second, third) = (draw(0), draw(0), draw(1), draw(2));
        assert_eq!(first, again);
        for other in [&second, &third] {
            for (a, b) in first.iter().flatten().zip(other.iter().flatten()) {
                assert_ne!(a, b);
            }
        }
        for (a, b) in second.iter().flatten().zip(third.iter().flatten()) {
            assert_ne!(a, b);
        }
    }
}
