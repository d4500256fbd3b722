//! The rounds of a run: the planners it searches and polishes with, one round of swarms from its streams, and
//! the polishes of a round's bests into the optima they lead to.

use std::cell::RefCell;
use std::ops::ControlFlow;

use nalgebra::DVector;

use crate::dynamics::ode::Accuracy;
use crate::error::Result;
use crate::optim::pso::{Progress, Stream, SwarmConfig, SwarmResult};
use crate::planning::problem::definition::Problem;
use crate::planning::problem::limits::LimitSet;
use crate::planning::problem::objective::Planner;
use crate::planning::problem::subspace::{ReducedObjective, Subspace};
use crate::planning::run::options::{validate, RunOptions};
use crate::planning::solvers::feasibility::within_limits;
use crate::planning::solvers::polish::{polish, polish_until, Outcome, PolishSettings, Polished};
use crate::planning::solvers::search::{penalised_gradient, Search};

/// Sample times per knot interval of the search's limit penalty: enough for the search to pick a basin
/// within the limits; the polish then holds them at every instant.
const PENALTY_SAMPLES: usize = 4;

/// Polished motions of the coarse integrator this close (Euclidean, in the knot values of the reference
/// flight) are one optimum, polished once more on the problem's own: the optima of one basin agree to
/// about `1e-10`, distinct optima are apart by much more than this.
const SAME_OPTIMUM: f64 = 1e-6;

/// How near (max-norm, relative to `1 + |optimum|`) an iterate of a coarse polish comes to a known optimum to
/// join it: within Newton's reach, and far less than what separates two optima. On the 100 stroke-active
/// targets of `benches/reliability.py`, 16 seeds each, `1e-2` left as many runs at the best as `1e-3` (1599
/// of 1600) in 14% less time (8.7 against 10.1 ms a run, two runs one after the other); `5e-2` saved no more.
const JOINS: f64 = 1e-2;

/// How near (as [`JOINS`]) an iterate of a coarse polish comes to an iterate of an earlier polish of the run to
/// follow it to the optimum that polish led to: the polishes of one basin's bests often meet on their way, and
/// the iterations after the meeting only repeat the earlier polish's. On 60 stroke-active plans (20 targets
/// of `benches/cold_plan.py`, 3 seeds) this spared 42% of the coarse polishes' iterations, and 6 polishes of
/// 1,076 followed a path to another optimum than their own (1e-2: 31% and 3); on the 100 stroke-active
/// targets of `benches/reliability.py`, 16 seeds each, as many runs ended at the best as without it (1599 of
/// 1600), and one fewer with `1e-1`.
const FOLLOWS: f64 = 3e-2;

/// The coarse optima a run has found, and where the coarse polishes that led to them passed.
#[derive(Debug, Default)]
pub(super) struct Known {
    /// The coarse optima and their energies.
    pub optima: Vec<(Vec<f64>, f64)>,
    /// Every iterate of the coarse polishes that converged or joined, with the index of its optimum.
    pub passed: Vec<(Vec<f64>, usize)>,
}

impl Known {
    /// The optimum that an iterate at `x` leads to, where it is within [`JOINS`] of one or within
    /// [`FOLLOWS`] of an earlier polish's iterate.
    pub(super) fn joined(&self, x: &[f64]) -> Option<usize> {
        self.optima
            .iter()
            .position(|(k, _)| near(x, k, JOINS))
            .or_else(|| {
                self.passed
                    .iter()
                    .find(|(p, _)| near(x, p, FOLLOWS))
                    .map(|&(_, k)| k)
            })
    }
}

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

/// The polishes of one round of swarms' bests.
#[derive(Debug, Default)]
pub(super) struct Round {
    /// Those run to their end on the problem's integrator, then the coarse ones that failed.
    pub polished: Vec<Polished>,
    /// Per best, the energy of the (coarse) optimum its polish led to; `None` where it failed.
    pub landed: Vec<Option<f64>>,
}

/// What the rounds of a run have found so far, in the order they ran.
#[derive(Debug, Default)]
pub(super) struct Found {
    /// Each swarm's best as knot values, and the optimum without the limits beside a second round's.
    pub bests: Vec<Vec<f64>>,
    /// The swarms' runs.
    pub runs: Vec<SwarmResult>,
    /// The polishes of the bests ([`Round::polished`]).
    pub polished: Vec<Polished>,
    /// Per best, the energy of the optimum its polish led to ([`Round::landed`]).
    pub landed: Vec<Option<f64>>,
    /// The coarse optima found, and where their polishes passed.
    pub known: Known,
}

impl Found {
    /// Adds one round's bests, its swarms' runs and its polishes.
    pub fn add(&mut self, bests: Vec<Vec<f64>>, runs: Vec<SwarmResult>, round: Round) {
        self.polished.extend(round.polished);
        self.landed.extend(round.landed);
        self.bests.extend(bests);
        self.runs.extend(runs);
    }

    /// True where the observer stopped a swarm: no more rounds run.
    pub fn stopped(&self) -> bool {
        self.runs.iter().any(|r| r.stopped)
    }
}

/// A run's planners and settings, ready before its first round.
pub(super) struct Run<'a> {
    /// The problem's planner: the polish's, and the reported motion's.
    pub planner: Planner,
    /// The problem on the search's coarse integrator, where the options give one.
    pub coarse: Option<Planner>,
    /// The swarms' planner: the coarse one (or the problem's), with the limit penalty where the polish
    /// enforces the limits.
    pub searcher: Planner,
    /// The limits, where the polish enforces them.
    pub limits: Option<LimitSet>,
    /// A motion within the limits, where there are some.
    pub within: Option<DVector<f64>>,
    /// The swarm.
    pub swarm: &'a SwarmConfig,
    /// How the run is carried out.
    pub options: RunOptions,
}

impl<'a> Run<'a> {
    /// The planners of `problem`'s run, its settings checked.
    pub fn new(problem: &Problem, swarm: &'a SwarmConfig, options: RunOptions) -> Result<Self> {
        let planner = Planner::new(problem.clone())?;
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
        Ok(Self {
            planner,
            coarse,
            searcher,
            limits,
            within,
            swarm,
            options,
        })
    }

    /// One round of swarms on the box of `swarm`, one per stream: their bests as knot values and their runs.
    pub fn search(
        &self,
        swarm: &SwarmConfig,
        streams: Vec<Stream>,
        observe: &mut dyn FnMut(Progress<'_>) -> ControlFlow<()>,
    ) -> Result<(Vec<Vec<f64>>, Vec<SwarmResult>)> {
        let search = Search {
            method: self.options.method,
            swarm,
            settle: self.options.settle,
            streams,
            parallel: self.options.parallel,
        };
        if self.options.subspace {
            let subspace = Subspace::new(&self.planner)?;
            let reduced = ReducedObjective {
                planner: &self.searcher,
                subspace: &subspace,
            };
            let gradient = |y: &[f64], g: &mut [f64]| {
                let lambda = subspace.lift(y);
                let mut full = vec![0.0; lambda.len()];
                let cost = penalised_gradient(&self.searcher, &lambda, &mut full);
                subspace.pull_back(&full, g);
                cost
            };
            let runs = search.run(&reduced, &gradient, observe)?;
            Ok((runs.iter().map(|r| subspace.lift(&r.best)).collect(), runs))
        } else {
            let gradient = |x: &[f64], g: &mut [f64]| penalised_gradient(&self.searcher, x, g);
            let runs = search.run(&self.searcher, &gradient, observe)?;
            Ok((runs.iter().map(|r| r.best.clone()).collect(), runs))
        }
    }

    /// The polishes of a round's `bests`, with the optima they led to.
    ///
    /// Each best is polished first on the search's coarse integrator, where an SQP iteration costs a fraction
    /// of one on the problem's: the bests of one basin meet at its coarse optimum, so each optimum found (apart
    /// from those of `known`, found before) is polished once on the problem's own integrator, a step or two
    /// away. A coarse polish stops once it comes within [`JOINS`] of an optimum found before it, or within
    /// [`FOLLOWS`] of where an earlier polish passed on its way to one: it has then told which optimum it
    /// leads to, and the slow last iterations of a polish whose active limits settle one by one are spared.
    /// The polishes of a plan run on the calling thread, in order: a coarse one costs about 0.1 ms, and four
    /// of them (a first round's) handed to the pool took longer on two threads than on one
    /// (the paper's problem, 150 interleaved runs), which made the default `parallel` the slower. With limits
    /// a coarse polish that fails is not repeated on the problem's integrator (it fails there too, after as
    /// many iterations): it stays as a failed polish, and where none converges the fallback takes over.
    /// Returns the polishes and, per best, the energy of the coarse optimum it led to (none where its polish
    /// failed); `known` gains the new coarse optima, their energies and the iterates that led to them.
    pub fn polish_all(
        &self,
        bests: &[Vec<f64>],
        known: &mut Known,
        settings: &PolishSettings,
    ) -> Result<Round> {
        let Some(coarse) = &self.coarse else {
            let polished = polish_each(&self.planner, bests, settings)?;
            let landed = polished
                .iter()
                .map(|p| p.converged.then_some(p.energy))
                .collect();
            return Ok(Round { polished, landed });
        };
        let before: Vec<Vec<f64>> = known.optima.iter().map(|(x, _)| x.clone()).collect();
        let mut failed = Vec::new();
        let mut starts = Vec::new();
        let mut landed = Vec::new();
        for b in bests {
            let path = RefCell::new(Vec::new());
            let joins = |x: &[f64]| {
                path.borrow_mut().push(x.to_vec());
                known.joined(x)
            };
            let outcome = polish_until(coarse, b, settings, joins)?;
            let led_to = match &outcome {
                Outcome::Joined(k) => Some(*k),
                Outcome::Polished(p) if p.converged => Some(known.optima.len()),
                Outcome::Polished(_) => None,
            };
            if let Some(k) = led_to {
                known
                    .passed
                    .extend(path.into_inner().into_iter().map(|x| (x, k)));
            }
            match (outcome, &self.limits) {
                (Outcome::Joined(k), _) => landed.push(Some(known.optima[k].1)),
                (Outcome::Polished(p), _) if p.converged => {
                    landed.push(Some(p.energy));
                    known.optima.push((p.params.clone(), p.energy));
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
        let kept: Vec<Vec<f64>> = distinct(&starts, &before)
            .into_iter()
            .map(|k| starts[k].clone())
            .collect();
        let mut polished = polish_each(&self.planner, &kept, settings)?;
        polished.extend(failed);
        Ok(Round { polished, landed })
    }
}

/// Polishes every one of `starts` on `planner`'s problem, in order.
fn polish_each(
    planner: &Planner,
    starts: &[Vec<f64>],
    settings: &PolishSettings,
) -> Result<Vec<Polished>> {
    starts
        .iter()
        .map(|b| polish(planner, b, settings))
        .collect::<Result<Vec<_>>>()
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn an_iterate_follows_an_earlier_polish_where_it_passed() {
        let known = Known {
            optima: vec![(vec![1.0, -2.0], 3.0), (vec![-1.0, 0.5], 4.0)],
            passed: vec![(vec![0.2, 0.2], 1), (vec![0.6, -1.0], 0)],
        };
        assert_eq!(known.joined(&[1.0 + 1e-3, -2.0]), Some(0));
        assert_eq!(known.joined(&[0.2 + 1e-3, 0.2]), Some(1));
        assert_eq!(known.joined(&[0.6, -1.0 - 1e-2]), Some(0));
        assert_eq!(known.joined(&[0.4, -0.4]), None);
    }

    #[test]
    fn an_iterate_joins_an_optimum_within_its_radius() {
        assert!(near(&[1.0 + 1e-4, -2.0], &[1.0, -2.0], 1e-4));
        assert!(!near(&[1.0 + 4e-4, -2.0], &[1.0, -2.0], 1e-4));
    }
}
