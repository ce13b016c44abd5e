//! The sampling schedule (docs/model.md §7, §8.2): which steps sample, which carry a frame,
//! and where a step must stop so that samples fall every `run.sample_every` of strain (of
//! time in τ_a at Pe = 0: the run's clock, [`Params::progress`]).

use crate::error::SimError;
use crate::integrate::{step, StepPlan};
use crate::observe::Observer;
use crate::params::Params;
use crate::state::{RunStats, State};
use crate::workspace::Workspace;

/// What a call of [`advance`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Advanced {
    /// Took one step; it was not a sampling step.
    Stepped,
    /// Took one step and handed its sample to the observer (a checkpoint may be written
    /// now: the next sample starts a fresh interval).
    Sampled,
    /// Already at the strain asked for: no step taken.
    Reached,
}

/// The plan of the next step from clock value γ (strain, or time at Pe = 0) towards `until`, or `None` once there (within
/// 10⁻⁹ of a sample interval): it samples when γ has reached the next sample boundary (a
/// frame too when frames are due), and must not pass the boundary after that (or `until`).
pub fn plan_step(p: &Params, s: &State, until: f64) -> Option<StepPlan> {
    let every = p.schedule.sample_every;
    let tiny = 1e-9 * every;
    let now = p.progress(s);
    if now >= until - tiny {
        return None;
    }
    let next = &s.schedule;
    let sampling = now >= next.next_sample - tiny;
    let frame = sampling && p.schedule.frames_every > 0.0 && now >= next.next_frame - tiny;
    let boundary = if sampling {
        next.next_sample + every
    } else {
        next.next_sample
    }
    .min(until);
    Some(StepPlan {
        sampling,
        frame,
        boundary,
    })
}

/// Takes one step towards strain `until` (≤ `run.strain`), sampling on the way, and says
/// what happened. The state between two calls is a valid checkpoint.
pub fn advance(
    p: &Params,
    s: &mut State,
    ws: &mut Workspace,
    until: f64,
    observer: &mut dyn Observer,
) -> Result<Advanced, SimError> {
    let Some(plan) = plan_step(p, s, until) else {
        s.stats.strain = s.strain;
        return Ok(Advanced::Reached);
    };
    step(p, s, ws, plan, observer)?;
    if plan.sampling {
        s.stats.samples += 1;
        s.schedule.next_sample = s.stats.samples as f64 * p.schedule.sample_every;
    }
    if plan.frame {
        s.schedule.next_frame += p.schedule.frames_every;
    }
    s.stats.strain = s.strain;
    Ok(if plan.sampling {
        Advanced::Sampled
    } else {
        Advanced::Stepped
    })
}

/// Advances to strain `until` (≤ `run.strain`), sampling on the way.
pub fn run_until(
    p: &Params,
    s: &mut State,
    ws: &mut Workspace,
    until: f64,
    observer: &mut dyn Observer,
) -> Result<RunStats, SimError> {
    while advance(p, s, ws, until, observer)? != Advanced::Reached {}
    Ok(s.stats)
}
