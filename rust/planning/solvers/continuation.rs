//! The continuations: polishes whose problem moves step by step from one that a known motion solves to the
//! plan's own.
//!
//! `theta(T)` is the one nonlinear condition of a request, reached by continuation: polishes whose `theta`
//! target moves step by step from a motion within the limits ([`continuation`]). The limits themselves are
//! reached so from the optimum without them ([`tighten`]).

use std::time::Instant;

use crate::dynamics::limits::Limits;
use crate::error::Result;
use crate::planning::problem::definition::Problem;
use crate::planning::problem::limits::{Limit, LimitSet};
use crate::planning::problem::objective::Planner;
use crate::planning::solvers::polish::{polish_before, PolishSettings, Polished};

/// Most polishes of one continuation.
const MAX_CONTINUATION_STEPS: usize = 60;

/// The shortest step of a continuation, as a fraction of the whole way.
pub(crate) const MIN_STEP: f64 = 1e-4;

/// The shortest step of the continuations that only lead on to something else where they stall: [`tighten`]
/// (a stall falls back on [`reach_theta`]) and the first continuation of [`reach_theta`] (a stall goes on to
/// [`extreme`] from its last motion). Past a stall the halving steps close in on where it lies, some 30
/// polishes from a hundredth of the way to a ten-thousandth, and that spends most of a refusal's time for
/// nothing the verdict needs.
///
/// [`reach_theta`]: crate::planning::solvers::refusal::reach_theta
/// [`extreme`]: crate::planning::solvers::extreme::extreme
pub(crate) const LEAD_MIN_STEP: f64 = 1e-2;

/// How far a [`homotopy`] got.
#[derive(Debug, Clone, PartialEq)]
pub struct Homotopy {
    /// The polished motion of the problem itself, where the homotopy got there.
    pub reached: Option<Polished>,
    /// The last motion polished on the way (the start where none was).
    pub last: Vec<f64>,
    /// The SQP iterations of all its polishes.
    pub iterations: usize,
    /// True where it stopped for a deadline ([`tighten_before`]).
    pub due: bool,
}

/// The one continuation of the plan: polishes the problems `at(s)` for `s` rising from 0 (the problem `start`
/// solves) to 1 (`planner`'s own), each from the last one's motion. A step whose polish converges doubles the
/// next; one whose polish fails is halved (a step already past `s = 1` halved until it falls short of it, as
/// the same polish from the same motion would fail again), down to `min_step`.
pub fn homotopy(
    planner: &Planner,
    start: &[f64],
    settings: &PolishSettings,
    min_step: f64,
    at: impl Fn(f64) -> Problem,
) -> Result<Homotopy> {
    homotopy_before(planner, start, settings, (min_step, None, 0), at)
}

/// [`homotopy`], whose polishes stop at `deadline` ([`polish_before`]) once it has spent `floor` SQP
/// iterations: a polish stopped so ends it, `due`.
fn homotopy_before(
    planner: &Planner,
    start: &[f64],
    settings: &PolishSettings,
    (min_step, deadline, floor): (f64, Option<Instant>, usize),
    at: impl Fn(f64) -> Problem,
) -> Result<Homotopy> {
    let mut out = Homotopy {
        reached: None,
        last: start.to_vec(),
        iterations: 0,
        due: false,
    };
    let (mut done, mut step) = (0.0_f64, 1.0_f64);
    for _ in 0..MAX_CONTINUATION_STEPS {
        let next = (done + step).min(1.0);
        let problem = if next >= 1.0 {
            planner.problem().clone()
        } else {
            at(next)
        };
        let due_at = deadline.filter(|_| out.iterations >= floor);
        let (polished, due) = polish_before(&Planner::new(problem)?, &out.last, settings, due_at)?;
        out.iterations += polished.iterations;
        if due {
            out.due = true;
            break;
        }
        if polished.converged {
            if next >= 1.0 {
                out.reached = Some(polished);
                break;
            }
            out.last = polished.params;
            done = next;
            step *= 2.0;
        } else {
            step *= 0.5;
            while done + step >= 1.0 && next >= 1.0 && step >= min_step {
                step *= 0.5;
            }
            if step < min_step {
                break;
            }
        }
    }
    Ok(out)
}

/// The continuation in `theta_f`: from `start` (a motion within the limits) the target's `theta` moves from
/// the start's `theta(T)` to `goal`, in steps down to `min_step` of the way.
pub fn continuation(
    planner: &Planner,
    start: &[f64],
    goal: f64,
    settings: &PolishSettings,
    min_step: f64,
) -> Result<Homotopy> {
    let from = planner.final_state(start)?.z;
    let mut problem = planner.problem().clone();
    problem.target.z = goal;
    let toward = Planner::new(problem)?;
    homotopy(&toward, start, settings, min_step, |s| {
        let mut p = toward.problem().clone();
        p.target.z = from + s * (goal - from);
        p
    })
}

/// The limits `wide` moved a `fraction` of the way to `tight`, range by range.
fn between(wide: &Limits, tight: &Limits, fraction: f64) -> Limits {
    let mix = |w: Option<(f64, f64)>, t: Option<(f64, f64)>| {
        w.zip(t)
            .map(|(w, t)| (w.0 + fraction * (t.0 - w.0), w.1 + fraction * (t.1 - w.1)))
    };
    Limits {
        leg: mix(wide.leg, tight.leg),
        hip: mix(wide.hip, tight.hip),
        speed: mix(wide.speed, tight.speed),
        acceleration: mix(wide.acceleration, tight.acceleration),
        command_lead: tight.command_lead,
    }
}

/// The robot's limits widened just enough to hold the motion `lambda` (with a small margin); a servo's
/// command shares its joint's range, which widens to hold both.
fn holding(limits: &LimitSet, tight: &Limits, lambda: &[f64]) -> Limits {
    let mut wide = *tight;
    for e in limits.extents(lambda) {
        let margin = 1e-3 * (1.0 + e.bounded.high - e.bounded.low);
        let (low, high) = (
            e.bounded.low.min(e.lowest.0 - margin),
            e.bounded.high.max(e.highest.0 + margin),
        );
        let hold = |range: &mut Option<(f64, f64)>| {
            *range = Some(range.map_or((low, high), |(l, h)| (l.min(low), h.max(high))));
        };
        match e.bounded.limit {
            Limit::Hip => wide.hip = Some((low, high)),
            Limit::Leg => wide.leg = Some((low, high)),
            Limit::Command(0) => hold(&mut wide.hip),
            Limit::Command(_) => hold(&mut wide.leg),
            Limit::Speed(k) | Limit::Acceleration(k) => {
                let bounds = if matches!(e.bounded.limit, Limit::Speed(_)) {
                    &mut wide.speed
                } else {
                    &mut wide.acceleration
                };
                if let Some(b) = bounds.as_mut() {
                    let reach = (-low).max(high);
                    if k == 0 {
                        b.0 = reach;
                    } else {
                        b.1 = reach;
                    }
                }
            }
        }
    }
    wide
}

/// The continuation in the limits: from `free`, the optimum of the same problem without them, the limits
/// start widened to hold `free` and tighten to the robot's. The motion keeps the way `free` reaches the target
/// (how it swings and pumps the leg) while the limits close in, which a search within the limits may never
/// find. `None` where it stalls.
pub fn tighten(
    planner: &Planner,
    limits: &LimitSet,
    free: &[f64],
    settings: &PolishSettings,
) -> Result<Option<Polished>> {
    Ok(tighten_before(planner, limits, free, settings, (None, 0))?.reached)
}

/// [`tighten`] within a tick: its polishes stop at `deadline` ([`polish_before`]) once it has spent `floor`
/// SQP iterations (a floor of work that another process's slices cannot take away); how far it got.
pub fn tighten_before(
    planner: &Planner,
    limits: &LimitSet,
    free: &[f64],
    settings: &PolishSettings,
    (deadline, floor): (Option<Instant>, usize),
) -> Result<Homotopy> {
    let tight = planner.problem().robot.limits;
    let wide = holding(limits, &tight, free);
    homotopy_before(
        planner,
        free,
        settings,
        (LEAD_MIN_STEP, deadline, floor),
        |s| {
            let mut p = planner.problem().clone();
            p.robot.limits = between(&wide, &tight, s);
            p
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::solvers::polish::polish_before;

    #[test]
    fn a_continuation_past_its_deadline_still_spends_its_floor_of_iterations() {
        let settings = PolishSettings::default();
        let paper = Planner::new(Problem::default()).expect("the paper's problem");
        let guess = [0.1, -0.3, -0.3, -0.1, 0.05, 0.05, 0.05, 0.05];
        let (free, _) =
            polish_before(&paper, &guess, &settings, None).expect("the paper's problem");
        assert!(free.converged);
        // Both motors' speeds at 80% of the free optimum's: the continuation has a way to go.
        let mut problem = Problem::default();
        problem.robot.limits.speed = Some((100.0, 100.0));
        let extents = Planner::new(problem.clone())
            .expect("speed limits")
            .limit_set()
            .expect("speed limits")
            .extents(&free.params);
        let fastest = |k: usize| 0.8 * extents[k].lowest.0.abs().max(extents[k].highest.0.abs());
        problem.robot.limits.speed = Some((fastest(0), fastest(1)));
        let planner = Planner::new(problem).expect("speed limits");
        let limits = planner.limit_set().expect("speed limits");
        let unbounded =
            tighten_before(&planner, &limits, &free.params, &settings, (None, 0)).unwrap();
        let reached = unbounded
            .reached
            .clone()
            .expect("the continuation reaches the limits");
        // A deadline already past: with no floor the first polish stops at once; with a floor above what the
        // whole continuation spends, it runs as if there were none, to the bit.
        let past = Some(Instant::now());
        let stopped =
            tighten_before(&planner, &limits, &free.params, &settings, (past, 0)).unwrap();
        assert!(stopped.due && stopped.reached.is_none() && stopped.iterations == 0);
        let floor = unbounded.iterations + 1;
        let floored =
            tighten_before(&planner, &limits, &free.params, &settings, (past, floor)).unwrap();
        assert_eq!(floored.iterations, unbounded.iterations);
        assert_eq!(floored.reached.expect("reached").params, reached.params);
    }
}
