//! Planning a motion end to end: validate, search with one or several swarms, polish, report.

use std::ops::ControlFlow;

use nalgebra::{DVector, Vector3};
use rayon::prelude::*;

use crate::error::{HoprsError, Result};
use crate::objective::{Accuracy, Planner, Problem, MAX_STEPS};
use crate::optim::{self, BfgsSettings, GaConfig, Gradient};
use crate::polish::{energy_matrix, polish, PolishSettings, Polished};
use crate::pso::{self, Objective, Progress, Stream, SwarmConfig, SwarmResult, MAX_SWARMS};
use crate::sensitivity::linearize;
use crate::subspace::{ReducedObjective, Subspace};

/// The optimiser of the search.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Global-best particle swarm optimisation (paper Sec. 4).
    Pso,
    /// Quasi-Newton BFGS from a random start in the swarm's box, with exact gradients from the sensitivities.
    Bfgs,
    /// A real-coded genetic algorithm on the swarm's box with about the swarm's evaluation budget.
    Ga,
}

/// How a run is carried out, beyond the problem and the swarm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// The seed of the random streams; the same seed gives the same result at any thread count.
    pub seed: u64,
    /// Evaluate the swarms' particles in parallel (rayon).
    pub parallel: bool,
    /// What searches before the polish: the paper's swarm, or an earlier optimiser of its ref. [8].
    pub method: Method,
    /// Independent swarms, each on its own stream split from the seed; the best is kept.
    pub starts: usize,
    /// Search only the knot values that meet `psi(T)` and `l(T)` exactly ([`Subspace`]); `false` searches
    /// all of `lambda` against the full penalty of Eq. 6, as the paper does.
    pub subspace: bool,
    /// Polish each swarm's best into the exact constrained optimum; `None` keeps the swarm's answer.
    pub polish: Option<PolishSettings>,
    /// Fixed RK4 steps per knot interval for the swarms' evaluations, when they may be coarser than the
    /// problem's own integrator: the swarms only pick a basin, and the polish and the reported motion use the
    /// problem's accuracy. `None` searches at the problem's accuracy.
    pub search_steps: Option<usize>,
}

impl Default for RunOptions {
    /// hoprs's defaults: four polished swarms over the exact subspace.
    fn default() -> Self {
        Self {
            seed: 0,
            parallel: true,
            method: Method::Pso,
            starts: 4,
            subspace: true,
            polish: Some(PolishSettings::default()),
            search_steps: Some(SEARCH_STEPS_PER_INTERVAL),
        }
    }
}

impl RunOptions {
    /// The paper's method: one swarm over all of `lambda`, no polish.
    pub fn paper(seed: u64) -> Self {
        Self {
            seed,
            parallel: true,
            method: Method::Pso,
            starts: 1,
            subspace: false,
            polish: None,
            search_steps: None,
        }
    }
}

/// The default coarse search: RK4 steps per knot interval for the swarms of a polished run. At 5 per
/// interval the error in `q(T)` is about `1e-7` (SPEC), far below what separates two basins.
pub const SEARCH_STEPS_PER_INTERVAL: usize = 5;

/// A planned motion: the knot values and what they achieve.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// `lambda`, the knot values of `u1` then `u2`.
    pub params: Vec<f64>,
    /// `J(lambda)` (Eq. 6).
    pub cost: f64,
    /// `integral_0^T |u|^2 dt`.
    pub energy: f64,
    /// `q(T; lambda)`.
    pub final_state: Vector3<f64>,
    /// Best cost over all swarms after each iteration.
    pub history: Vec<f64>,
    /// Objective evaluations spent by the swarms.
    pub evaluations: usize,
    /// True when the observer stopped the swarms early.
    pub stopped: bool,
    /// The polish of the kept motion, when the run polished.
    pub polish: Option<Polished>,
}

/// The length of the vector the swarm searches: `D`, or `D - 2` over the subspace.
pub fn search_dimension(planner: &Planner, options: &RunOptions) -> usize {
    planner.dimension() - if options.subspace { 2 } else { 0 }
}

/// Plans `problem`; `swarm` must have [`search_dimension`] dimensions. `observe` sees each iteration on the
/// calling thread and may stop the swarms; the polish still runs on what they found.
pub fn optimize(
    problem: &Problem,
    swarm: &SwarmConfig,
    options: RunOptions,
    observe: impl FnMut(Progress<'_>) -> ControlFlow<()>,
) -> Result<Plan> {
    let planner = Planner::new(problem.clone())?;
    if !(1..=MAX_SWARMS).contains(&options.starts) {
        return Err(HoprsError::invalid(
            "starts",
            &format!("an integer in [1, {MAX_SWARMS}]"),
            options.starts,
        ));
    }
    validate(&planner, swarm, &options)?;
    let searcher = match options.search_steps {
        Some(per_interval) => Planner::new(Problem {
            accuracy: Accuracy::Steps(per_interval.saturating_mul(problem.intervals)),
            ..problem.clone()
        })?,
        None => planner.clone(),
    };
    let mut root = Stream::new(options.seed);
    let streams: Vec<Stream> = (0..options.starts).map(|_| root.split()).collect();
    let search = Search {
        method: options.method,
        swarm,
        streams,
        parallel: options.parallel,
    };
    let (bests, runs) = if options.subspace {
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
        (
            runs.iter()
                .map(|r| subspace.lift(&r.best))
                .collect::<Vec<_>>(),
            runs,
        )
    } else {
        let gradient = |x: &[f64], g: &mut [f64]| penalised_gradient(&searcher, x, g);
        let runs = search.run(&searcher, &gradient, observe)?;
        (runs.iter().map(|r| r.best.clone()).collect(), runs)
    };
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
        None => {
            let costs: Vec<f64> = runs.iter().map(|r| r.best_cost).collect();
            (bests[first_min(&costs)].clone(), None)
        }
        Some(settings) => {
            let polished: Vec<Polished> = if options.parallel {
                bests
                    .par_iter()
                    .map(|b| polish(&planner, b, &settings))
                    .collect::<Result<_>>()?
            } else {
                bests
                    .iter()
                    .map(|b| polish(&planner, b, &settings))
                    .collect::<Result<_>>()?
            };
            // Converged polishes first, then the lowest energy; the first start wins a tie.
            let rank: Vec<f64> = polished
                .iter()
                .map(|p| if p.converged { p.energy } else { f64::INFINITY })
                .collect();
            let k = if rank.iter().all(|r| r.is_infinite()) {
                first_min(
                    &polished
                        .iter()
                        .map(|p| planner.cost(&p.params))
                        .collect::<Vec<_>>(),
                )
            } else {
                first_min(&rank)
            };
            (polished[k].params.clone(), Some(polished[k].clone()))
        }
    };
    let final_state = planner.final_state(&params)?;
    let energy = planner.energy(&params);
    Ok(Plan {
        cost: planner.cost_from(energy, &final_state),
        energy,
        final_state,
        params,
        history,
        evaluations,
        stopped,
        polish: polished,
    })
}

/// The search before the polish: one run of `method` per stream.
struct Search<'a> {
    method: Method,
    swarm: &'a SwarmConfig,
    streams: Vec<Stream>,
    parallel: bool,
}

impl Search<'_> {
    fn run(
        self,
        objective: &impl Objective,
        gradient: &Gradient<'_>,
        mut observe: impl FnMut(Progress<'_>) -> ControlFlow<()>,
    ) -> Result<Vec<SwarmResult>> {
        let swarm = self.swarm;
        match self.method {
            Method::Pso => pso::run_many(objective, swarm, self.streams, self.parallel, observe),
            Method::Ga => {
                // The swarm's box, and about its evaluation budget: particles x (iterations + 1).
                let mut config = GaConfig {
                    lower: swarm.lower.clone(),
                    upper: swarm.upper.clone(),
                    ..GaConfig::new(swarm.dimension(), 1.0)
                };
                let budget = swarm.particles * (swarm.iterations + 1);
                config.generations = (budget.saturating_sub(config.population)
                    / (config.population - config.elites))
                    .max(1);
                if config.generations > optim::MAX_GENERATIONS {
                    return Err(HoprsError::invalid(
                        "Swarm.iterations",
                        &format!(
                            "with method \"ga\", such that the budget gives <= {} generations",
                            optim::MAX_GENERATIONS
                        ),
                        swarm.iterations,
                    ));
                }
                self.streams
                    .iter()
                    .map(|s| optim::ga(objective, &config, s, self.parallel, &mut observe))
                    .collect()
            }
            Method::Bfgs => self
                .streams
                .into_iter()
                .enumerate()
                .map(|(k, mut stream)| {
                    // A start drawn uniformly in the swarm's box, as a swarm's particle would be.
                    let x0: Vec<f64> = swarm
                        .lower
                        .iter()
                        .zip(&swarm.upper)
                        .map(|(&lo, &hi)| stream.between(lo, hi))
                        .collect();
                    let found = optim::bfgs(
                        objective,
                        &x0,
                        Some(gradient),
                        &BfgsSettings::default(),
                        self.parallel,
                    )?;
                    // The observer sees each finished start as an iteration, so Ctrl-C and a callback
                    // can stop a long multi-start between starts.
                    let stop = observe(Progress {
                        iteration: k + 1,
                        best_cost: found.cost,
                        best: &found.x,
                    });
                    Ok((
                        SwarmResult {
                            best_cost: found.cost,
                            history: vec![found.cost],
                            evaluations: found.evaluations,
                            stopped: stop.is_break(),
                            best: found.x,
                        },
                        stop,
                    ))
                })
                // A start that stopped is the last one run.
                .scan(false, |done, r| {
                    if *done {
                        return None;
                    }
                    *done = r.as_ref().map_or(true, |(_, stop)| stop.is_break());
                    Some(r.map(|(run, _)| run))
                })
                .collect(),
        }
    }
}

/// Settings that only make sense together, checked before any work starts.
fn validate(planner: &Planner, swarm: &SwarmConfig, options: &RunOptions) -> Result<()> {
    let dimension = search_dimension(planner, options);
    if dimension == 0 || (options.polish.is_some() && planner.dimension() < 3) {
        return Err(HoprsError::invalid(
            "Problem.intervals",
            "at least 3 with polish or subspace (the terminal condition has 3 components)",
            planner.problem().intervals,
        ));
    }
    swarm.validate(dimension)?;
    // Memory for the positions, velocities and bests of every swarm: refuse what cannot be allocated.
    let size = options
        .starts
        .saturating_mul(swarm.particles)
        .saturating_mul(dimension);
    if size > MAX_SWARM_SIZE {
        return Err(HoprsError::invalid(
            "Swarm.particles",
            &format!("such that starts x particles x D <= {MAX_SWARM_SIZE}"),
            format!("{} x {} x {dimension}", options.starts, swarm.particles),
        ));
    }
    if let Some(per_interval) = options.search_steps {
        let total = per_interval.saturating_mul(planner.problem().intervals);
        if per_interval == 0 || total > MAX_STEPS {
            return Err(HoprsError::invalid(
                "search_steps",
                &format!("an integer >= 1 with search_steps x intervals <= {MAX_STEPS}"),
                per_interval,
            ));
        }
    }
    Ok(())
}

/// Largest `starts x particles x D` accepted: three such arrays of `f64` take 2.4 GB.
pub const MAX_SWARM_SIZE: usize = 100_000_000;

/// Eq. 6 and its gradient `2 H lambda + 2 mu A^T (q(T) - q_f)` from the forward sensitivities `A`; a failed
/// integration costs `+inf`.
fn penalised_gradient(planner: &Planner, lambda: &[f64], gradient: &mut [f64]) -> f64 {
    let Ok((q, a)) = linearize(planner, lambda) else {
        gradient.fill(0.0);
        return f64::INFINITY;
    };
    let residual = q - planner.problem().target;
    let mu = planner.problem().penalty;
    let x = DVector::from_column_slice(lambda);
    let g = energy_matrix(planner) * &x * 2.0
        + a.transpose() * DVector::from_column_slice(residual.as_slice()) * (2.0 * mu);
    gradient.copy_from_slice(g.as_slice());
    planner.cost_from(planner.energy(lambda), &q)
}

/// The index of the smallest value, the first on ties; NaN never wins.
fn first_min(values: &[f64]) -> usize {
    let mut best = 0;
    for (i, &v) in values.iter().enumerate() {
        if v < values[best] || values[best].is_nan() {
            best = i;
        }
    }
    best
}
