//! Stress control: the shear rate of a step solved for a target σxy (docs/model.md §5.2 with
//! `flow.shear_stress`). Physics at a fixed configuration is linear in γ̇, so two solves at
//! X₀ give the deterministic stress at any rate; the whole step then runs at the solved one.

use crate::error::{SimError, STAGE0};
use crate::solve::Components;
use crate::stage_solve::{Solver, Terms};
use crate::state::WarmStarts;
use crate::stress::{lubrication_stress, spring_stress};
use crate::timestep::DtLimitCounts;
use crate::vec3::{add, scale};
use crate::workspace::{StageBuffers, StressControlBuffers};

/// Solves R U_C = F_C (springs) and R U_E = F_E(γ̇ = 1) at X₀, so that the deterministic
/// velocity is U_C + γ̇ U_E and the deterministic stress σxy(γ̇) = A + γ̇ B with
/// A = σxy^spring + σxy^lub(U_C, 0) and B = σxy^lub(U_E, 1) > 0 (dissipation). The step's
/// rate is γ̇ = (σ* − A)/B, floored at `min_rate` (counted in `counts.rate_floor`); the
/// Brownian stress is not part of the target (its stage-0 estimate has zero mean; it is
/// reported separately). Leaves F_C + γ̇F_E in `stage0.forcing` and U_C + γ̇U_E in
/// `stage0.u`; the warm starts are the previous step's U_C and U_E. `n` particles in a box
/// of `volume`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve_rate(
    solver: &mut Solver,
    stage0: &mut StageBuffers,
    parts: &mut StressControlBuffers,
    warm: &WarmStarts,
    target: f64,
    min_rate: f64,
    (n, volume): (usize, f64),
    counts: &mut DtLimitCounts,
) -> Result<f64, SimError> {
    stage0.pairs.forcing(0.0, true, &mut stage0.forcing);
    stage0
        .pairs
        .forcing(1.0, false, &mut parts.unit_rate_forcing);
    let comps: Option<&Components> = stage0.components.as_ref();
    let (pairs, u_c, u_e) = (&stage0.pairs, &mut parts.u_springs, &mut parts.u_unit_rate);
    let rhs = Terms::One(&stage0.forcing);
    solver.solve(
        STAGE0,
        pairs,
        comps,
        rhs,
        u_c,
        Some(Terms::One(&warm.springs)),
    )?;
    let rhs = Terms::One(&parts.unit_rate_forcing);
    solver.solve(
        STAGE0,
        pairs,
        comps,
        rhs,
        u_e,
        Some(Terms::One(&warm.unit_rate)),
    )?;
    let contact = solver.p.law.contact_range;
    let pairs = &pairs.pairs;
    let (c, o) = lubrication_stress(pairs, u_c, n, 0.0, volume, contact);
    let a = c.xy + o.xy + spring_stress(pairs, volume).xy;
    let (c, o) = lubrication_stress(pairs, u_e, n, 1.0, volume, contact);
    let slope = c.xy + o.xy;
    if !(slope > 0.0 && slope.is_finite()) {
        return Err(SimError::StressControl {
            step: solver.step,
            strain: solver.strain,
            slope,
        });
    }
    let mut rate = (target - a) / slope;
    if rate < min_rate {
        rate = min_rate;
        counts.rate_floor += 1;
    }
    for k in 0..stage0.u.len() {
        stage0.u[k] = add(u_c[k], scale(rate, u_e[k]));
        stage0.forcing[k] = add(stage0.forcing[k], scale(rate, parts.unit_rate_forcing[k]));
    }
    Ok(rate)
}

#[cfg(test)]
mod tests {
    use crate::config::RunConfig;
    use crate::error::STAGE0;
    use crate::resistance::ActivePair;
    use crate::stage_solve::{solver_of, Terms};
    use crate::stress::{lubrication_stress, spring_stress};
    use crate::vec3::V3;
    use crate::Simulation;

    /// At a fixed configuration the solved rate gives the target deterministic σxy (spring +
    /// lubrication at stage 0) to solver tolerance, and a plain rate-controlled solve at that
    /// rate gives the same stress (linearity in γ̇).
    #[test]
    fn stress_control_reproduces_the_target_at_fixed_configuration() {
        for shear_modes in [false, true] {
            let mut cfg = RunConfig::default();
            cfg.system.n = 80;
            cfg.flow.pe = None;
            cfg.flow.shear_stress = Some(3000.0);
            cfg.model.shear_modes = shear_modes;
            cfg.run.cg_tolerance = 1e-11;
            let mut sim = Simulation::new(&cfg).unwrap();
            // let some structure develop first
            sim.run_until(0.05, &mut ()).unwrap();
            let (p, s, ws) = sim.parts_mut();
            let b0 = s.le_box(s.strain);
            let st0 = &mut ws.stage0;
            st0.pairs
                .update(&ws.neighbours.list, &b0, &s.pos, &s.radii, &p.law);
            st0.update_components(p.drag.is_on());
            let (n, v, c) = (s.pos.len(), s.volume(), 0.02);
            let mut solver = solver_of!(p, ws, s);
            let mut counts = Default::default();
            let rate = super::solve_rate(
                &mut solver,
                &mut ws.stage0,
                &mut ws.stress_control,
                &s.warm,
                3000.0,
                cfg.flow.min_rate,
                (n, v),
                &mut counts,
            )
            .unwrap();
            assert!(rate > 1.0, "{rate}");
            let sigma = |pairs: &[ActivePair], u: &[V3]| {
                let (a, b) = lubrication_stress(pairs, u, n, rate, v, c);
                a.xy + b.xy + spring_stress(pairs, v).xy
            };
            let st0 = &mut ws.stage0;
            let got = sigma(&st0.pairs.pairs, &st0.u);
            assert!((got - 3000.0).abs() < 1e-7 * 3000.0, "σxy = {got}");
            // the same rate imposed directly
            st0.pairs.deterministic_forcing(rate, &mut st0.forcing);
            let comps = st0.components.as_ref();
            let rhs = Terms::One(&st0.forcing);
            solver
                .solve(STAGE0, &st0.pairs, comps, rhs, &mut st0.u, None)
                .unwrap();
            let direct = sigma(&st0.pairs.pairs, &st0.u);
            assert!(
                (direct - 3000.0).abs() < 1e-7 * 3000.0,
                "direct σxy = {direct}"
            );
        }
    }

    /// A step that would need γ̇ ≤ 0 runs at flow.min_rate and is counted.
    #[test]
    fn stress_control_floors_the_rate() {
        let mut cfg = RunConfig::default();
        cfg.system.n = 80;
        cfg.flow.pe = None;
        cfg.flow.shear_stress = Some(1e-9);
        cfg.model.brownian = false;
        let mut sim = Simulation::new(&cfg).unwrap();
        let mut floored = 0;
        for _ in 0..20 {
            sim.advance(1.0, &mut ()).unwrap();
            if sim.shear_rate() == cfg.flow.min_rate {
                floored += 1;
            } else {
                assert!(sim.shear_rate() > cfg.flow.min_rate);
            }
        }
        // the initial springs (gaps from 0.005 d) carry far more than the 1e-9 kT/d³ target:
        // for this seed their σxy is positive, so the rate would be negative
        assert!(floored > 0);
        assert_eq!(sim.dt_limit_counts().rate_floor, floored);
    }
}
