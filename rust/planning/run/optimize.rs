//! Planning a motion end to end: validate, search with one or several swarms, polish, report.

use std::ops::ControlFlow;
use std::time::Instant;

use nalgebra::DVector;

use crate::dynamics::limits::Limits;
use crate::dynamics::ode::Accuracy;
use crate::error::{finite_slice, HoprsError, Result};
use crate::optim::pso::{first_min, Progress, Stream, SwarmConfig, SwarmResult, MAX_SWARMS};
use crate::optim::Objective;
use crate::planning::problem::definition::Problem;
use crate::planning::problem::objective::Planner;
use crate::planning::problem::subspace::{ReducedObjective, Subspace};
use crate::planning::run::options::{validate, RunOptions};
use crate::planning::run::plan::{Phases, Plan};
use crate::planning::run::scale::TimeScale;
use crate::planning::solvers::continuation::tighten;
use crate::planning::solvers::feasibility::within_limits;
use crate::planning::solvers::polish::{polish, polish_until, Outcome, PolishSettings, Polished};
use crate::planning::solvers::reach::ReachSearch;
use crate::planning::solvers::refusal::reach_theta;
use crate::planning::solvers::search::{penalised_gradient, Search};

/// Polished motions of the coarse integrator this close (Euclidean, in the knot values of the reference
/// flight) are one optimum, polished once more on the problem's own: the optima of one basin agree to
/// about `1e-10`, distinct optima are apart by much more than this.
const SAME_OPTIMUM: f64 = 1e-6;

/// The polishes of one round of swarms' bests.
#[derive(Debug, Default)]
struct Round {
    /// Those run to their end on the problem's integrator, then the coarse ones that failed.
    polished: Vec<Polished>,
    /// Per best, the energy of the (coarse) optimum its polish led to; `None` where it failed.
    landed: Vec<Option<f64>>,
}

/// Stages of `2 x starts` swarms that search on where the best of a limited plan's first two rounds presses on
/// a limit: one, and more while the polishes disagree ([`disagree`]), at most 56 more swarms beside the first
/// 8 with the paper's swarm.
pub const ESCALATION_STAGES: usize = 7;

/// Swarms that must have reached the best optimum found before an escalated search stops ([`settled`]).
const SETTLED_HITS: usize = 4;

/// True where at least [`SETTLED_HITS`] swarms' polishes, among at least 16 swarms, led to the lowest energy
/// found (to [`SAME_ENERGY`]): a basin that one swarm in three reaches is then missed by all 16 about once
/// in 700 plans, and one that one in two reaches about once in 65,000.
fn settled(landed: &[Option<f64>]) -> bool {
    let energies: Vec<f64> = landed.iter().flatten().copied().collect();
    let Some(best) = energies.iter().copied().reduce(f64::min) else {
        return false;
    };
    let hits = energies
        .iter()
        .filter(|&&e| (e - best).abs() <= SAME_ENERGY * best.abs().max(1e-300))
        .count();
    landed.len() >= 16 && hits >= SETTLED_HITS
}

/// `swarm` on a box twice as wide, its velocity clamp with it: the search of every other escalation stage
/// (a box that would not be finite twice as wide stays as it is).
/// On ten stroke-active targets whose best optimum some seeds missed, 16 seeds each, the stages that alternate
/// the boxes missed it 11 times in 160 plans where stages on the swarm's own box missed it 12 times, in about
/// 15% less time.
fn wider(swarm: &SwarmConfig) -> SwarmConfig {
    let twice = |v: &[f64]| v.iter().map(|x| 2.0 * x).collect::<Vec<_>>();
    let wide = SwarmConfig {
        lower: twice(&swarm.lower),
        upper: twice(&swarm.upper),
        max_velocity: twice(&swarm.max_velocity),
        ..swarm.clone()
    };
    let finite = wide
        .lower
        .iter()
        .chain(&wide.upper)
        .chain(&wide.max_velocity)
        .all(|v| v.is_finite());
    if finite {
        wide
    } else {
        swarm.clone()
    }
}

/// How near (max-norm, relative to `1 + |optimum|`) an iterate of a coarse polish comes to a known optimum to
/// join it: within Newton's reach, and far less than what separates two optima. On the 100 stroke-active
/// targets of `benches/reliability.py`, 16 seeds each, `1e-2` left as many runs at the best as `1e-3` (1599
/// of 1600) in 14% less time (8.7 against 10.1 ms a run, two runs one after the other); `5e-2` saved no more.
const JOINS: f64 = 1e-2;

/// True where `x` is within `radius` of `optimum` (max-norm, relative to `1 + |optimum|`).
fn near(x: &[f64], optimum: &[f64], radius: f64) -> bool {
    let scale = 1.0 + optimum.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    x.iter()
        .zip(optimum)
        .all(|(a, b)| (a - b).abs() <= radius * scale)
}

/// The points worth polishing, in their order: each one farther than [`SAME_OPTIMUM`] from every one kept
/// before it and from every point of `known` (those of an earlier round).
fn distinct(points: &[Vec<f64>], known: &[Vec<f64>]) -> Vec<usize> {
    let far = |a: &[f64], b: &[f64]| {
        a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>() > SAME_OPTIMUM * SAME_OPTIMUM
    };
    let mut kept: Vec<usize> = Vec::new();
    for (k, point) in points.iter().enumerate() {
        if known.iter().all(|p| far(point, p)) && kept.iter().all(|&j| far(point, &points[j])) {
            kept.push(k);
        }
    }
    kept
}

/// Converged optima this close in energy (relative) are one.
const SAME_ENERGY: f64 = 1e-7;

/// True where the best converged polish presses on a limit (or none converged): the landscape may then hold
/// several optima, and a second round searches.
fn pressed(polished: &[Polished]) -> bool {
    polished
        .iter()
        .filter(|p| p.converged)
        .min_by(|a, b| a.energy.total_cmp(&b.energy))
        .is_none_or(|p| !p.active.is_empty())
}

/// True where the polishes do not all reach one optimum: one failed, or two converged to energies apart.
fn disagree(polished: &[Polished]) -> bool {
    let mut energies = polished.iter().map(|p| p.converged.then_some(p.energy));
    let Some(Some(first)) = energies.next() else {
        return true;
    };
    energies.any(|e| e.is_none_or(|e| (e - first).abs() > SAME_ENERGY * first.abs().max(1e-300)))
}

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
    let planner = Planner::new(problem.clone())?;
    if !(1..=MAX_SWARMS).contains(&options.starts) {
        return Err(HoprsError::invalid(
            "starts",
            &format!("an integer in [1, {MAX_SWARMS}]"),
            options.starts,
        ));
    }
    validate(&planner, swarm, &options)?;
    // With the polish the limits are enforced: a request no motion within them meets (but for theta(T)) is
    // refused before the search, and the search prefers motions within them.
    let limits = match options.polish {
        Some(_) => planner.limit_set(),
        None => None,
    };
    let within = limits
        .as_ref()
        .map(|l| within_limits(&planner, l))
        .transpose()?;
    let coarse = match options.search_steps {
        Some(per_interval) => Some(Planner::new(Problem {
            accuracy: Accuracy::Steps(per_interval.saturating_mul(problem.intervals)),
            ..problem.clone()
        })?),
        None => None,
    };
    let mut searcher = coarse.clone().unwrap_or_else(|| planner.clone());
    if limits.is_some() {
        searcher = searcher.with_limit_penalty(PENALTY_SAMPLES);
    }
    let mut observe = observe;
    let round_in = |swarm: &SwarmConfig,
                    streams: Vec<Stream>,
                    observe: &mut dyn FnMut(Progress<'_>) -> ControlFlow<()>|
     -> Result<(Vec<Vec<f64>>, Vec<SwarmResult>)> {
        let search = Search {
            method: options.method,
            swarm,
            settle: options.settle,
            streams,
            parallel: options.parallel,
        };
        if options.subspace {
            let subspace = Subspace::new(&planner)?;
            let reduced = ReducedObjective {
                planner: &searcher,
                subspace: &subspace,
            };
            let gradient = |y: &[f64], g: &mut [f64]| {
                let lambda = subspace.lift(y);
                let mut full = vec![0.0; lambda.len()];
                let cost = penalised_gradient(&searcher, &lambda, &mut full);
                subspace.pull_back(&full, g);
                cost
            };
            let runs = search.run(&reduced, &gradient, observe)?;
            Ok((runs.iter().map(|r| subspace.lift(&r.best)).collect(), runs))
        } else {
            let gradient = |x: &[f64], g: &mut [f64]| penalised_gradient(&searcher, x, g);
            let runs = search.run(&searcher, &gradient, observe)?;
            Ok((runs.iter().map(|r| r.best.clone()).collect(), runs))
        }
    };
    let round = |streams: Vec<Stream>, observe: &mut dyn FnMut(Progress<'_>) -> ControlFlow<()>| {
        round_in(swarm, streams, observe)
    };
    let polish_each = |planner: &Planner, starts: &[Vec<f64>], settings: &PolishSettings| {
        starts
            .iter()
            .map(|b| polish(planner, b, settings))
            .collect::<Result<Vec<_>>>()
    };
    // Each best is polished first on the search's coarse integrator, where an SQP iteration costs a fraction
    // of one on the problem's: the bests of one basin meet at its coarse optimum, so each optimum found (apart
    // from those of `optima`, found before) is polished once on the problem's own integrator, a step or two
    // away. A coarse polish stops once it comes within [`JOINS`] of an optimum found before it: it has then
    // told which optimum it leads to, and the slow last iterations of a polish whose active limits settle one
    // by one are spared. The polishes of a plan run on the calling thread, in order: a coarse one costs about
    // 0.1 ms, and four of them (a first round's) handed to the pool took longer on two threads than on one
    // (the paper's problem, 150 interleaved runs), which made the default `parallel` the slower. With limits
    // a coarse polish that fails is not repeated on the problem's integrator (it fails there too, after as
    // many iterations): it stays as a failed polish, and where none converges the fallback takes over.
    // Returns the polishes and, per best, the energy of the coarse optimum it led to (none where its polish
    // failed); `optima` gains the new coarse optima and their energies.
    let polish_all = |bests: &[Vec<f64>],
                      optima: &mut Vec<(Vec<f64>, f64)>,
                      settings: &PolishSettings|
     -> Result<Round> {
        let Some(coarse) = &coarse else {
            let polished = polish_each(&planner, bests, settings)?;
            let landed = polished
                .iter()
                .map(|p| p.converged.then_some(p.energy))
                .collect();
            return Ok(Round { polished, landed });
        };
        let known: Vec<Vec<f64>> = optima.iter().map(|(x, _)| x.clone()).collect();
        let mut failed = Vec::new();
        let mut starts = Vec::new();
        let mut landed = Vec::new();
        for b in bests {
            let joins = |x: &[f64]| optima.iter().position(|(k, _)| near(x, k, JOINS));
            match (polish_until(coarse, b, settings, joins)?, &limits) {
                (Outcome::Joined(k), _) => landed.push(Some(optima[k].1)),
                (Outcome::Polished(p), _) if p.converged => {
                    landed.push(Some(p.energy));
                    optima.push((p.params.clone(), p.energy));
                    starts.push(p.params);
                }
                (Outcome::Polished(p), Some(_)) => {
                    landed.push(None);
                    failed.push(p);
                }
                (Outcome::Polished(_), None) => {
                    landed.push(None);
                    starts.push(b.clone());
                }
            }
        }
        let kept: Vec<Vec<f64>> = distinct(&starts, &known)
            .into_iter()
            .map(|k| starts[k].clone())
            .collect();
        let mut polished = polish_each(&planner, &kept, settings)?;
        polished.extend(failed);
        Ok(Round { polished, landed })
    };
    let mut root = Stream::new(options.seed);
    let first: Vec<Stream> = (0..options.starts).map(|_| root.split()).collect();
    // A limit that shapes the optimum makes the landscape rougher (several local optima, far apart in
    // energy): where the first round's best motion presses on a limit, a second round of as many swarms, on
    // the next streams of the seed, searches again, after the first: run beside it on the thread pool it cost
    // the plans it was not needed for more than it saved the others (the paper's problem took 1.2x as long by
    // default as with `parallel=False`).
    let second: Option<Vec<Stream>> = (options.polish.is_some() && limits.is_some())
        .then(|| (0..options.starts).map(|_| root.split()).collect());
    phases.setup = lap();
    let (mut bests, mut runs) = round(first, &mut observe)?;
    phases.search = lap();
    let mut optima = Vec::new();
    let Round {
        mut polished,
        mut landed,
    } = match options.polish {
        Some(settings) => polish_all(&bests, &mut optima, &settings)?,
        None => Round::default(),
    };
    phases.polish = lap();
    if let (Some(settings), Some(second)) = (options.polish, second) {
        if pressed(&polished) && !runs.iter().any(|r| r.stopped) {
            let (mut b, r) = round(second, &mut observe)?;
            // Beside the second round's bests, the optimum without the limits: the limited polish from
            // there keeps the way the free motion reaches the target, a basin the swarms, searching within
            // the limits, may reach one time in fifty.
            let search_best = &bests[first_min(runs.iter().map(|r| r.best_cost))];
            b.extend(free_optimum(
                coarse.as_ref().unwrap_or(&planner),
                search_best,
                &settings,
            )?);
            let more = polish_all(&b, &mut optima, &settings)?;
            polished.extend(more.polished);
            landed.extend(more.landed);
            bests.extend(b);
            runs.extend(r);
            // A limit that shapes the optimum leaves several basins within the limits, and a swarm may land in
            // the best one time in ten: eight swarms that agree can all have missed it. Stages of as many swarms
            // again search on, one at least, and more while the polishes disagree, until the best optimum has
            // been reached by several swarms ([`settled`]) or [`ESCALATION_STAGES`] have run. Every other
            // stage searches a box twice as wide ([`wider`]): its swarms land in other basins than those of
            // the box that every earlier swarm searched.
            let stage = 2 * options.starts;
            let wide = wider(swarm);
            for k in 0..ESCALATION_STAGES {
                let done = !disagree(&polished) || settled(&landed);
                if (k > 0 && done) || runs.iter().any(|r| r.stopped) {
                    break;
                }
                let streams = (0..stage).map(|_| root.split()).collect();
                let box_of_stage = if k % 2 == 0 { &wide } else { swarm };
                let (b, r) = round_in(box_of_stage, streams, &mut observe)?;
                let more = polish_all(&b, &mut optima, &settings)?;
                polished.extend(more.polished);
                landed.extend(more.landed);
                bests.extend(b);
                runs.extend(r);
            }
        }
    }
    phases.second_round = lap();
    // Runs may differ in length (an observer that stops one GA start stops the later ones sooner): a run
    // that has ended keeps its last value.
    let longest = runs.iter().map(|r| r.history.len()).max().unwrap_or(0);
    let history = (0..longest)
        .map(|k| {
            runs.iter()
                .filter_map(|r| r.history.get(k).or(r.history.last()))
                .fold(f64::INFINITY, |a, &b| a.min(b))
        })
        .collect();
    let evaluations = runs.iter().map(|r| r.evaluations).sum();
    let stopped = runs.iter().any(|r| r.stopped);
    let (params, polished) = match options.polish {
        None => (
            bests[first_min(runs.iter().map(|r| r.best_cost))].clone(),
            None,
        ),
        Some(settings) => {
            // Converged polishes first, by energy; if none converged, the lowest Eq. 6. The first start wins
            // a tie.
            let k = if polished.iter().any(|p| p.converged) {
                first_min(
                    polished
                        .iter()
                        .map(|p| if p.converged { p.energy } else { f64::INFINITY }),
                )
            } else {
                first_min(polished.iter().map(|p| planner.cost(&p.params)))
            };
            let mut kept = polished[k].clone();
            if let (false, Some(limits), Some(within)) = (kept.converged, &limits, &within) {
                let reach = ReachSearch {
                    planner: &planner,
                    searcher: &searcher,
                    limits,
                    swarm,
                    settle: options.settle,
                    parallel: options.parallel,
                    settings: &settings,
                };
                kept = fallback(&planner, swarm, options, &reach, within, &bests, &mut root)?;
                phases.fallback = lap();
            }
            (kept.params.clone(), Some(kept))
        }
    };
    let final_state = planner.final_state(&params)?;
    let energy = planner.energy(&params);
    let plan = Plan {
        cost: planner.cost_from(energy, &final_state),
        energy,
        final_state,
        params,
        history,
        evaluations,
        stopped,
        swarms: runs.len(),
        polish: polished,
    };
    Ok((plan, phases))
}

/// The optimum of `planner`'s problem without its limits, polished from `start`; `None` where that polish
/// does not converge.
fn free_optimum(
    planner: &Planner,
    start: &[f64],
    settings: &PolishSettings,
) -> Result<Option<Vec<f64>>> {
    let mut free = planner.problem().clone();
    free.robot.limits = Limits::NONE;
    let polished = polish(&Planner::new(free)?, start, settings)?;
    Ok(polished.converged.then_some(polished.params))
}

/// Sample times per knot interval of the search's limit penalty: enough for the search to pick a basin
/// within the limits; the polish then holds them at every instant.
const PENALTY_SAMPLES: usize = 4;

/// Where no polish from the search converged: the continuation in the limits from the optimum without them
/// (planned with the same swarms), then the continuation in `theta_f` from a motion within the limits; where
/// both stall, [`HoprsError::Infeasible`] with the extremes of `theta(T)` within the limits that `reach` finds
/// from `within`, the search's `bests` and as many swarms each way as the search ran at its widest
/// ([`reach_theta`]).
fn fallback(
    planner: &Planner,
    swarm: &SwarmConfig,
    options: RunOptions,
    reach: &ReachSearch<'_>,
    within: &DVector<f64>,
    bests: &[Vec<f64>],
    root: &mut Stream,
) -> Result<Polished> {
    let (limits, settings) = (reach.limits, reach.settings);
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

    #[test]
    fn one_polish_per_optimum() {
        let points = vec![
            vec![0.3, 0.1],
            vec![0.3, 0.1 + 1e-9],
            vec![-0.2, 0.4],
            vec![0.3 + 1e-5, 0.1],
        ];
        assert_eq!(distinct(&points, &[]), vec![0, 2, 3]);
        // A point of an earlier round is not polished again.
        assert_eq!(distinct(&points, &[vec![-0.2, 0.4 + 1e-8]]), vec![0, 3]);
    }

    #[test]
    fn an_escalated_search_settles_once_enough_swarms_reach_its_best() {
        let mut landed = vec![
            Some(7.5),
            Some(7.3),
            None,
            Some(7.3 * (1.0 + 1e-9)),
            Some(8.2),
        ];
        landed.extend([Some(7.5); 11]);
        // 16 swarms, two at the best: not settled.
        assert_eq!(landed.len(), 16);
        assert!(!settled(&landed));
        landed.extend([Some(7.3), Some(7.3)]);
        assert!(settled(&landed));
        // Four hits among fewer than 16 swarms are not enough.
        assert!(!settled(&[Some(1.0); 8]));
        assert!(!settled(&[None; 20]));
    }

    #[test]
    fn polishes_disagree_where_one_fails_or_two_optima_differ() {
        let polished = |energy: f64, converged: bool| Polished {
            params: vec![0.0; 3],
            energy,
            final_state: nalgebra::Vector3::zeros(),
            multipliers: nalgebra::Vector3::zeros(),
            active: Vec::new(),
            kkt_residual: 0.0,
            violation: 0.0,
            iterations: 1,
            converged,
        };
        assert!(!disagree(&[
            polished(2.0, true),
            polished(2.0 + 1e-9, true)
        ]));
        assert!(disagree(&[polished(2.0, true), polished(2.1, true)]));
        assert!(disagree(&[polished(2.0, true), polished(2.0, false)]));
        assert!(disagree(&[]));
    }

    #[test]
    fn an_iterate_joins_an_optimum_within_its_radius() {
        assert!(near(&[1.0 + 1e-4, -2.0], &[1.0, -2.0], 1e-4));
        assert!(!near(&[1.0 + 4e-4, -2.0], &[1.0, -2.0], 1e-4));
    }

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
                Limit::Hip | Limit::Leg => s,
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
