//! The sample of a step just accepted (docs/model.md §7, §8.2): the stress split into its
//! parts, the bonds, the frame, handed to the observer.
//!
//! On sampling steps the deterministic and Brownian parts are solved separately at both
//! stages (by linearity): the reported bond forces use deterministic velocities, the
//! deterministic stress is the trapezoid average of the two stages, and the Brownian stress
//! is the half-difference ½[σ(X', U'_B) − σ(X₀, U_B,0)] (§7.2), plus −n kT I.

use crate::error::SimError;
use crate::observe::{Bond, BondClass, Frame, Observer, Sample, StressParts, StressTensor};
use crate::params::Params;
use crate::resistance::{ActivePair, BackgroundDrag};
use crate::state::State;
use crate::stress::{lubrication_stress, spring_stress};
use crate::vec3::{dot, V3};
use crate::workspace::Workspace;

/// Builds the sample of the step just accepted (the state is still at its start, X₀) with
/// time step `dt`, a frame when `frame`, and hands it to the observer.
pub fn emit(
    p: &Params,
    s: &mut State,
    ws: &mut Workspace,
    dt: f64,
    frame: bool,
    observer: &mut dyn Observer,
) -> Result<(), SimError> {
    let start = std::time::Instant::now();
    let volume = s.volume();
    let rate = ws.rate;
    let n = s.pos.len();
    let stress = stress_parts(p, ws, n, volume);
    if !stress.total().is_finite() {
        return Err(SimError::NonFinite {
            step: s.step,
            strain: s.strain,
            what: "stress",
        });
    }
    let u0 = &ws.stage0.u;
    fill_bonds(&mut ws.bonds, &ws.stage0.pairs.pairs, u0, n, rate);
    let frame_data = frame.then(|| Frame {
        lees_edwards_offset: s.le_box(s.strain).offset,
        positions: s.pos.clone(),
        velocities: u0[..n].to_vec(),
        radii: s.radii.clone(),
    });
    let since = &s.schedule;
    let solver_iterations = if since.solves_since_sample > 0 {
        since.iterations_since_sample as f64 / since.solves_since_sample as f64
    } else {
        0.0
    };
    let sample = Sample {
        index: s.stats.samples,
        strain: s.strain,
        time: s.time,
        progress: p.progress(s),
        dt,
        step: s.step,
        pe: rate,
        stress,
        solver_iterations,
        rejected_steps: s.stats.rejected_steps,
        background_drag_power: drag_power(&p.drag, u0, n) / volume,
        bonds: &ws.bonds,
        frame: frame_data.as_ref(),
    };
    let built = std::time::Instant::now();
    let result = observer.sample(&sample);
    ws.meters.times.stress += (built - start).as_secs_f64();
    ws.meters.times.output += built.elapsed().as_secs_f64();
    result.map_err(|source| SimError::Observer {
        step: s.step,
        source,
    })?;
    s.schedule.iterations_since_sample = 0;
    s.schedule.solves_since_sample = 0;
    Ok(())
}

/// The stress of the step from both stages' pairs and (split) unknowns: lubrication and
/// springs averaged over the stages, the Brownian half-difference minus n kT I.
fn stress_parts(p: &Params, ws: &Workspace, n: usize, volume: f64) -> StressParts {
    let contact = p.law.contact_range;
    let rate = ws.rate;
    let (st0, st1) = (&ws.stage0, &ws.stage1);
    let (c0, o0) = lubrication_stress(&st0.pairs.pairs, &st0.u, n, rate, volume, contact);
    let (c1, o1) = lubrication_stress(&st1.pairs.pairs, &st1.u, n, rate, volume, contact);
    let spring = spring_stress(&st0.pairs.pairs, volume)
        .plus(&spring_stress(&st1.pairs.pairs, volume))
        .scaled(0.5);
    let mut brownian = StressTensor::default();
    if p.brownian {
        let (bc0, bo0) =
            lubrication_stress(&st0.pairs.pairs, &st0.u_brownian, n, 0.0, volume, contact);
        let (bc1, bo1) =
            lubrication_stress(&st1.pairs.pairs, &st1.u_brownian, n, 0.0, volume, contact);
        brownian = bc1
            .plus(&bo1)
            .plus(&bc0.plus(&bo0).scaled(-1.0))
            .scaled(0.5);
        let kinetic = n as f64 / volume;
        brownian.xx -= kinetic;
        brownian.yy -= kinetic;
        brownian.zz -= kinetic;
    }
    StressParts {
        coat_lubrication: c0.plus(&c1).scaled(0.5),
        outer_lubrication: o0.plus(&o1).scaled(0.5),
        spring,
        brownian,
    }
}

/// The bonds of the stage-0 pairs with the deterministic unknowns `u0` at `rate`: normal
/// forces, and each bond's share r f n_x n_y of σxy and of N₁ (with its tangential force).
fn fill_bonds(bonds: &mut Vec<Bond>, pairs: &[ActivePair], u0: &[V3], n: usize, rate: f64) {
    bonds.clear();
    bonds.extend(pairs.iter().map(|p| {
        let f_lub = p.lubrication_force(u0, rate);
        let f_spring = p.terms.spring.force;
        let f = f_lub + f_spring;
        let mut sxy = -p.r * f * p.n[0] * p.n[1];
        let mut n1 = -p.r * f * (p.n[0] * p.n[0] - p.n[1] * p.n[1]);
        let ft = p.tangential_force(u0, n, rate);
        if ft != [0.0; 3] {
            // r sym(n ⊗ f_t): the tangential force on i is f_t
            sxy += 0.5 * p.r * (p.n[0] * ft[1] + p.n[1] * ft[0]);
            n1 += p.r * (p.n[0] * ft[0] - p.n[1] * ft[1]);
        }
        Bond {
            i: p.i,
            j: p.j,
            gap: p.h,
            n: p.n,
            f_lub,
            f_spring,
            in_contact: p.terms.contact,
            class: if f_lub > 0.0 {
                BondClass::Compression
            } else {
                BondClass::Extension
            },
            sxy,
            n1,
        }
    }));
}

/// Σ ζ_k|u_k|² (+ Σ ζ_r,k|w_k|²); with one ζ for all, ζ Σ|u_k|² as it always was.
fn drag_power(drag: &BackgroundDrag, u0: &[V3], n: usize) -> f64 {
    let zeta = &drag.translational;
    let mut power = if zeta.iter().all(|&z| z == zeta[0]) {
        zeta[0] * u0[..n].iter().map(|u| dot(*u, *u)).sum::<f64>()
    } else {
        (0..n).map(|k| zeta[k] * dot(u0[k], u0[k])).sum::<f64>()
    };
    if !drag.rotational.is_empty() {
        power += (0..n)
            .map(|k| drag.rotational[k] * dot(u0[n + k], u0[n + k]))
            .sum::<f64>();
    }
    power
}
