//! Planning a motion end to end: validate, search with one or several swarms, polish, report.

use std::ops::ControlFlow;
use std::time::Instant;

use nalgebra::DVector;

use crate::dynamics::limits::Limits;
use crate::error::{finite_slice, Result};
use crate::optim::pso::{first_min, Progress, Stream, SwarmConfig, SwarmResult};
use crate::optim::Objective;
use crate::planning::problem::definition::Problem;
use crate::planning::problem::limits::LimitSet;
use crate::planning::problem::objective::Planner;
use crate::planning::run::escalation::{search_on, ESCALATION_STAGES};
use crate::planning::run::options::RunOptions;
use crate::planning::run::plan::{Phases, Plan};
use crate::planning::run::rounds::{Found, Round, Run};
use crate::planning::run::scale::TimeScale;
use crate::planning::solvers::continuation::tighten;
use crate::planning::solvers::feasibility::within_limits;
use crate::planning::solvers::polish::{polish, PolishSettings, Polished};
use crate::planning::solvers::reach::ReachSearch;
use crate::planning::solvers::refusal::reach_theta;

/// Plans `problem`; `swarm` must have [`search_dimension`](crate::planning::run::options::search_dimension)
/// dimensions. `observe` sees each iteration on the calling thread and may stop the swarms; the polish still
/// runs on what they found.
///
/// The search and the polish see the flight in its own time scale ([`TimeScale`]): the problem stretched to
/// [`REFERENCE_DURATION`](crate::planning::run::scale::REFERENCE_DURATION), so the swarm's box, its velocity
/// clamp and the penalty are those of the reference flight. The plan is in the user's units: its knot
/// values, motion, energy, multipliers and active limits, and its history (the search's cost times `s`, as
/// `observe` sees it; `Progress::best` stays in the search's coordinates of the reference flight).
pub fn optimize(
    problem: &Problem,
    swarm: &SwarmConfig,
    options: RunOptions,
    observe: impl FnMut(Progress<'_>) -> ControlFlow<()>,
) -> Result<Plan> {
    optimize_timed(problem, swarm, options, observe).map(|(plan, _)| plan)
}

/// [`optimize`], with where its time went.
pub fn optimize_timed(
    problem: &Problem,
    swarm: &SwarmConfig,
    options: RunOptions,
    observe: impl FnMut(Progress<'_>) -> ControlFlow<()>,
) -> Result<(Plan, Phases)> {
    let Some((user, scale, scaled)) = rescaled(problem)? else {
        return planned(problem, swarm, options, observe);
    };
    let mut observe = observe;
    let (plan, phases) = planned(&scaled, swarm, options, |p| {
        observe(Progress {
            best_cost: scale.energy_out(p.best_cost),
            ..p
        })
    })
    .map_err(|e| scale.error_out(problem, e))?;
    Ok((in_units(&user, scale, plan)?, phases))
}

/// The user's planner, the time scale and the problem in the reference flight's time; `None` where that
/// is the problem itself (`T = T_ref`), or where the scaled problem leaves the ranges a problem accepts (a
/// speed limit of `1e6` over a flight of `1e6` s), which is then planned as it stands.
fn rescaled(problem: &Problem) -> Result<Option<(Planner, TimeScale, Problem)>> {
    let scale = TimeScale::of(problem);
    if scale.is_identity() {
        return Ok(None);
    }
    let user = Planner::new(problem.clone())?;
    let scaled = scale.problem(problem);
    Ok(scaled.validate().is_ok().then_some((user, scale, scaled)))
}

/// A plan of the reference flight in the user's units, its motion's figures recomputed on the user's
/// problem.
fn in_units(user: &Planner, scale: TimeScale, plan: Plan) -> Result<Plan> {
    let limits = user.limit_set();
    let polished = plan.polish.clone().map(|p| {
        let violation = limits
            .as_ref()
            .map_or(0.0, |l| l.violation(&scale.params_out(&p.params)));
        scale.polished_out(p, violation)
    });
    let mut plan = scale.plan_out(plan, polished);
    plan.final_state = user.final_state(&plan.params)?;
    plan.energy = user.energy(&plan.params);
    plan.cost = user.cost_from(plan.energy, &plan.final_state);
    Ok(plan)
}

/// [`optimize`] in the problem's own units.
fn planned(
    problem: &Problem,
    swarm: &SwarmConfig,
    options: RunOptions,
    observe: impl FnMut(Progress<'_>) -> ControlFlow<()>,
) -> Result<(Plan, Phases)> {
    let mut clock = Instant::now();
    let mut lap = || {
        let now = Instant::now();
        let seconds = (now - clock).as_secs_f64();
        clock = now;
        seconds
    };
    let mut phases = Phases::default();
    let run = Run::new(problem, swarm, options)?;
    let mut observe = observe;
    let mut root = Stream::new(options.seed);
    let first: Vec<Stream> = (0..options.starts).map(|_| root.split()).collect();
    // A limit that shapes the optimum makes the landscape rougher (several local optima, far apart in
    // energy): where the first round's best motion presses on a limit, a second round of as many swarms, on
    // the next streams of the seed, searches again, after the first: run beside it on the thread pool it cost
    // the plans it was not needed for more than it saved the others (the paper's problem took 1.2x as long by
    // default as with `parallel=False`).
    let second: Option<Vec<Stream>> = (options.polish.is_some() && run.limits.is_some())
        .then(|| (0..options.starts).map(|_| root.split()).collect());
    phases.setup = lap();
    let (bests, runs) = run.search(swarm, first, &mut observe)?;
    phases.search = lap();
    let mut found = Found::default();
    let round = match options.polish {
        Some(settings) => run.polish_all(&bests, &mut found.known, &settings)?,
        None => Round::default(),
    };
    found.add(bests, runs, round);
    phases.polish = lap();
    if let (Some(settings), Some(second)) = (options.polish, second) {
        search_on(&run, &mut found, second, &mut root, &settings, &mut observe)?;
    }
    phases.second_round = lap();
    let (params, polished) = match options.polish {
        None => (
            found.bests[first_min(found.runs.iter().map(|r| r.best_cost))].clone(),
            None,
        ),
        Some(settings) => {
            let best = &found.polished[kept_polish(&found.polished, &run.planner)];
            let kept = match (best.converged, &run.limits, &run.within) {
                (false, Some(limits), Some(within)) => {
                    let kept = fallback(&run, limits, within, &settings, &found.bests, &mut root)?;
                    phases.fallback = lap();
                    kept
                }
                _ => best.clone(),
            };
            (kept.params.clone(), Some(kept))
        }
    };
    Ok((reported(&run.planner, &found, params, polished)?, phases))
}

/// The index of the polish a run keeps: converged polishes first, by energy; if none converged, the lowest
/// Eq. 6. The first start wins a tie.
fn kept_polish(polished: &[Polished], planner: &Planner) -> usize {
    if polished.iter().any(|p| p.converged) {
        first_min(
            polished
                .iter()
                .map(|p| if p.converged { p.energy } else { f64::INFINITY }),
        )
    } else {
        first_min(polished.iter().map(|p| planner.cost(&p.params)))
    }
}

/// The plan of the kept motion `params` and its polish on `planner`'s problem, with the history, the
/// evaluations and the swarms of the rounds that `found` it.
fn reported(
    planner: &Planner,
    found: &Found,
    params: Vec<f64>,
    polished: Option<Polished>,
) -> Result<Plan> {
    let final_state = planner.final_state(&params)?;
    let energy = planner.energy(&params);
    Ok(Plan {
        cost: planner.cost_from(energy, &final_state),
        energy,
        final_state,
        params,
        history: history(&found.runs),
        evaluations: found.runs.iter().map(|r| r.evaluations).sum(),
        stopped: found.stopped(),
        swarms: found.runs.len(),
        polish: polished,
    })
}

/// The best cost over all swarms after each iteration.
fn history(runs: &[SwarmResult]) -> Vec<f64> {
    // Runs may differ in length (an observer that stops one GA start stops the later ones sooner): a run
    // that has ended keeps its last value.
    let longest = runs.iter().map(|r| r.history.len()).max().unwrap_or(0);
    (0..longest)
        .map(|k| {
            runs.iter()
                .filter_map(|r| r.history.get(k).or(r.history.last()))
                .fold(f64::INFINITY, |a, &b| a.min(b))
        })
        .collect()
}

/// Where no polish from the search converged: the continuation in the limits from the optimum without them
/// (planned with the same swarms), then the continuation in `theta_f` from a motion within the limits; where
/// both stall, [`HoprsError::Infeasible`] with the extremes of `theta(T)` within the limits that the reach
/// ([`ReachSearch`]) finds from `within`, the search's `bests` and as many swarms each way as the search ran at
/// its widest ([`reach_theta`]).
///
/// [`HoprsError::Infeasible`]: crate::error::HoprsError::Infeasible
fn fallback(
    run: &Run<'_>,
    limits: &LimitSet,
    within: &DVector<f64>,
    settings: &PolishSettings,
    bests: &[Vec<f64>],
    root: &mut Stream,
) -> Result<Polished> {
    let (planner, swarm, options) = (&run.planner, run.swarm, run.options);
    let reach = ReachSearch {
        planner,
        searcher: &run.searcher,
        limits,
        swarm,
        settle: options.settle,
        parallel: options.parallel,
        settings,
    };
    let mut free = planner.problem().clone();
    free.robot.limits = Limits::NONE;
    let (unlimited, _) = planned(&free, swarm, options, |_| ControlFlow::Continue(()))?;
    if unlimited.polish.as_ref().is_some_and(|p| p.converged) {
        if let Some(polished) = tighten(planner, limits, &unlimited.params, settings)? {
            return Ok(polished);
        }
    }
    // The reach searches as many swarms each way as the optimum's search at its widest.
    let swarms = 2 * (1 + ESCALATION_STAGES) * options.starts;
    reach_theta(planner, limits, within.as_slice(), settings, |highest| {
        let streams = (0..swarms).map(|_| root.split()).collect();
        reach.extreme(within.as_slice(), highest, streams, bests)
    })
}

/// Plans `problem` from the knot values `initial` (a warm start, e.g. the plan of a nearby target): the
/// polish alone, with no search. `None` where the polish from there does not converge (within the limits),
/// and the caller should search instead; a request no motion within the limits meets is refused as by
/// [`optimize`].
pub fn warm_start(
    problem: &Problem,
    initial: &[f64],
    settings: &PolishSettings,
) -> Result<Option<Plan>> {
    let Some((user, scale, scaled)) = rescaled(problem)? else {
        return warm_started(problem, initial, settings);
    };
    finite_slice("initial", initial, user.dimension())?;
    warm_started(&scaled, &scale.params_in(initial), settings)
        .map_err(|e| scale.error_out(problem, e))?
        .map(|plan| in_units(&user, scale, plan))
        .transpose()
}

/// [`warm_start`] in the problem's own units.
fn warm_started(
    problem: &Problem,
    initial: &[f64],
    settings: &PolishSettings,
) -> Result<Option<Plan>> {
    let planner = Planner::new(problem.clone())?;
    finite_slice("initial", initial, planner.dimension())?;
    if let Some(limits) = planner.limit_set() {
        within_limits(&planner, &limits)?;
    }
    let polished = polish(&planner, initial, settings)?;
    if !polished.converged {
        return Ok(None);
    }
    let final_state = planner.final_state(&polished.params)?;
    let energy = planner.energy(&polished.params);
    Ok(Some(Plan {
        cost: planner.cost_from(energy, &final_state),
        energy,
        final_state,
        params: polished.params.clone(),
        history: Vec::new(),
        evaluations: 0,
        stopped: false,
        swarms: 0,
        polish: Some(polished),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::problem::limits::Limit;
    use crate::planning::run::scale::REFERENCE_DURATION;
    use nalgebra::Vector3;

    fn plan(problem: &Problem) -> crate::error::Result<Plan> {
        optimize(
            problem,
            &SwarmConfig {
                iterations: 100,
                ..SwarmConfig::paper(6, 0.5, 0.1)
            },
            RunOptions {
                parallel: false,
                ..RunOptions::default()
            },
            |_| ControlFlow::Continue(()),
        )
    }

    /// A robot whose every limit shapes the motion at `T = 5`, with a momentum; `k = 5 / T` scales its
    /// motors' limits and its momentum to a flight of `T`.
    fn problem(duration: f64) -> Problem {
        let k = REFERENCE_DURATION / duration;
        let mut p = Problem {
            duration,
            target: Vector3::new(-0.6, 0.2, 0.2),
            ..Problem::default()
        };
        p.robot.momentum = 0.1 * k;
        p.robot.limits = Limits {
            leg: Some((0.0, 0.5)),
            hip: Some((-1.2, 1.2)),
            speed: Some((0.4 * k, 0.2 * k)),
            acceleration: Some((1.0 * k * k, 0.3 * k * k)),
            command_lead: None,
        };
        p
    }

    #[test]
    fn a_short_flight_is_the_reference_flight_sped_up() {
        let reference = plan(&problem(REFERENCE_DURATION)).unwrap();
        let duration = 0.204;
        let s = REFERENCE_DURATION / duration;
        let short = plan(&problem(duration)).unwrap();
        for (a, b) in short.params.iter().zip(&reference.params) {
            assert!((a - s * b).abs() < 1e-9 * s, "{a} against {}", s * b);
        }
        assert!((short.energy * duration / (reference.energy * 5.0) - 1.0).abs() < 1e-12);
        let (p, r) = (short.polish.unwrap(), reference.polish.unwrap());
        assert!(p.converged && r.converged && r.active.len() >= 2);
        assert!((p.multipliers - r.multipliers * s).norm() < 1e-8 * s * r.multipliers.norm());
        assert_eq!(p.active.len(), r.active.len());
        for (a, b) in p.active.iter().zip(&r.active) {
            let unit = match a.limit {
                Limit::Hip | Limit::Leg | Limit::Command(_) => s,
                Limit::Speed(_) => 1.0,
                Limit::Acceleration(_) => 1.0 / s,
            };
            assert_eq!(a.limit, b.limit);
            assert!((a.time - b.time / s).abs() < 1e-9);
            assert!(
                (a.multiplier - b.multiplier * unit).abs() < 1e-7 * (1.0 + b.multiplier * unit)
            );
        }
        assert_eq!(short.history.len(), reference.history.len());
    }

    #[test]
    fn a_refusal_names_the_users_limits_and_duration() {
        // At most 1 rad/s for 0.5 s: psi cannot travel 0.9 rad.
        let mut p = problem(0.5);
        p.robot.limits.speed = Some((1.0, 6.0));
        p.target.x = 0.9;
        let message = plan(&p).unwrap_err().to_string();
        assert!(message.contains("in 0.5 s:"), "{message}");
        assert!(message.contains("speed |u1| <= 1 rad/s"), "{message}");
    }
}
