//! A replan's work within a tick, each part stopped at the tick's deadline: the warm-started polish
//! ([`replanned`]), the continuation in the limits where it stalls ([`replanned_within`]) and the search from
//! scratch where both do ([`searched`]). None of them proves a request out of reach (a replan that finds
//! nothing keeps the plan in force, so a proof would cost a tick hundreds of milliseconds for nothing the loop
//! can use), and each says whether the deadline stopped it (the latter two, too, how many SQP iterations they spent).

use std::ops::ControlFlow;
use std::time::Instant;

use crate::dynamics::limits::Limits;
use crate::error::Result;
use crate::optim::pso::{Progress, Stream, SwarmConfig};
use crate::planning::problem::definition::Problem;
use crate::planning::problem::objective::Planner;
use crate::planning::run::escalation::search_on;
use crate::planning::run::options::RunOptions;
use crate::planning::run::rounds::{Found, Run};
use crate::planning::run::scale::TimeScale;
use crate::planning::solvers::continuation::tighten_before;
use crate::planning::solvers::polish::{polish_before, PolishSettings, Polished};

/// What one part of a replan found and what it cost.
#[derive(Debug, Clone)]
pub struct Attempt {
    /// The user's planner and the converged polish in its units, where one was found.
    pub found: Option<(Planner, Polished)>,
    /// The SQP iterations of all its polishes.
    pub iterations: usize,
    /// True where the deadline stopped it.
    pub due: bool,
}

impl Attempt {
    /// Nothing found, after `iterations`.
    fn none(iterations: usize, due: bool) -> Self {
        Self {
            found: None,
            iterations,
            due,
        }
    }
}

/// `problem` in the reference flight's time, and the change that took it there: none where that is the
/// problem itself, or where the scaled problem leaves the ranges a problem accepts (as
/// [`optimize`](crate::planning::run::optimize::optimize) plans it then).
fn scaled(problem: &Problem) -> (TimeScale, Problem) {
    let scale = TimeScale::of(problem);
    if !scale.is_identity() {
        let scaled = scale.problem(problem);
        if scaled.validate().is_ok() {
            return (scale, scaled);
        }
    }
    (TimeScale { factor: 1.0 }, problem.clone())
}

/// A polish of the reference flight as the user's `problem`'s, with its planner (as it is where the flight
/// is the reference one).
fn in_units(
    problem: &Problem,
    scale: TimeScale,
    polished: Polished,
) -> Result<(Planner, Polished)> {
    let user = Planner::new(problem.clone())?;
    if scale.is_identity() {
        return Ok((user, polished));
    }
    let violation = user
        .limit_set()
        .map_or(0.0, |l| l.violation(&scale.params_out(&polished.params)));
    Ok((user, scale.polished_out(polished, violation)))
}

/// A replan's polish: `problem` polished from the knot values `initial` in its own time scale, with no search
/// and no check first that a motion within the limits exists (a replan that fails keeps the plan in force,
/// so the check would cost every tick for the rare one it helps); `settings.max_iterations` bounds the SQP
/// iterations of one tick, and no iteration begins that would end after `deadline` ([`polish_before`]).
pub fn replanned(
    problem: &Problem,
    initial: &[f64],
    settings: &PolishSettings,
    deadline: Option<Instant>,
) -> Result<(Planner, Polished, bool)> {
    let (scale, reference) = scaled(problem);
    let planner = Planner::new(reference)?;
    let (polished, due) = polish_before(&planner, &scale.params_in(initial), settings, deadline)?;
    let (user, polished) = in_units(problem, scale, polished)?;
    Ok((user, polished, due))
}

/// A replan whose polish stalled against the limits, by the continuation in them
/// ([`tighten_before`](crate::planning::solvers::continuation::tighten_before)): `problem` polished from
/// `initial` without its limits, then the limits closed in from ones that hold that motion, every polish
/// stopped at `deadline` once the two have spent `floor` SQP iterations. Nothing found where `problem` has
/// no limit, where either stalls or where the deadline came first.
pub fn replanned_within(
    problem: &Problem,
    initial: &[f64],
    settings: &PolishSettings,
    (deadline, floor): (Option<Instant>, usize),
) -> Result<Attempt> {
    let (scale, reference) = scaled(problem);
    let planner = Planner::new(reference)?;
    let Some(limits) = planner.limit_set() else {
        return Ok(Attempt::none(0, false));
    };
    let mut free = planner.problem().clone();
    free.robot.limits = Limits::NONE;
    let (unlimited, due) = polish_before(
        &Planner::new(free)?,
        &scale.params_in(initial),
        settings,
        deadline.filter(|_| floor == 0),
    )?;
    if !unlimited.converged {
        return Ok(Attempt::none(unlimited.iterations, due));
    }
    let rest = floor.saturating_sub(unlimited.iterations);
    let tightened = tighten_before(
        &planner,
        &limits,
        &unlimited.params,
        settings,
        (deadline, rest),
    )?;
    let iterations = unlimited.iterations + tightened.iterations;
    let Some(polished) = tightened.reached else {
        return Ok(Attempt::none(iterations, tightened.due));
    };
    Ok(Attempt {
        found: Some(in_units(problem, scale, polished)?),
        iterations,
        due: false,
    })
}

/// A replan searched from scratch, for a basin the measured state has left: `swarm`'s swarms and their
/// polishes as [`optimize`](crate::planning::run::optimize::optimize) runs them (on one core, seed 0, in the
/// reference flight's time, the second round and the escalation included), with the swarms stopped at
/// `deadline`; a search so stopped is left, unpolished (its swarms' bests have not settled on a basin, and
/// their polishes would overrun the tick). Found: the converged polish of least energy, as `optimize` keeps
/// it. Where none converged, `optimize` would go on to the continuation and the proof of a refusal; a replan
/// does not.
pub fn searched(
    problem: &Problem,
    swarm: &SwarmConfig,
    deadline: Option<Instant>,
) -> Result<Attempt> {
    let (scale, reference) = scaled(problem);
    let options = RunOptions {
        parallel: false,
        ..RunOptions::default()
    };
    let settings = options.polish.unwrap_or_default();
    let run = Run::new(&reference, swarm, options)?;
    let mut root = Stream::new(options.seed);
    let first: Vec<Stream> = (0..options.starts).map(|_| root.split()).collect();
    let second: Vec<Stream> = (0..options.starts).map(|_| root.split()).collect();
    let mut observe = |_: Progress<'_>| {
        if deadline.is_some_and(|d| Instant::now() >= d) {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    };
    let (bests, runs) = run.search(swarm, first, &mut observe)?;
    let mut found = Found::default();
    if runs.iter().any(|r| r.stopped) {
        return Ok(Attempt::none(0, true));
    }
    let round = run.polish_all(&bests, &mut found.known, &settings)?;
    found.add(bests, runs, round);
    // The second round's swarms would stop at their first iteration, but its polishes of the free optimum
    // and of their bests would not: past the deadline it does not begin.
    if deadline.is_none_or(|d| Instant::now() < d) {
        search_on(&run, &mut found, second, &mut root, &settings, &mut observe)?;
    }
    let iterations = found.polished.iter().map(|p| p.iterations).sum();
    let kept =
        found
            .polished
            .iter()
            .filter(|p| p.converged)
            .fold(None, |kept: Option<&Polished>, p| match kept {
                Some(k) if k.energy <= p.energy => Some(k),
                _ => Some(p),
            });
    Ok(Attempt {
        found: kept
            .map(|k| in_units(problem, scale, k.clone()))
            .transpose()?,
        iterations,
        due: found.stopped() || deadline.is_some_and(|d| Instant::now() >= d),
    })
}
