//! The search before the polish: the paper's swarm, or an earlier optimiser of its ref. \[8\], one run per
//! random stream.

use std::ops::ControlFlow;

use nalgebra::DVector;

use crate::error::{HoprsError, Result};
use crate::optim::pso::{self, Progress, Settle, Stream, SwarmConfig, SwarmResult};
use crate::optim::Objective;
use crate::optim::{self, BfgsSettings, GaConfig, Gradient};
use crate::planning::derivatives::sensitivity::linearize;
use crate::planning::problem::objective::Planner;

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

/// The search before the polish: one run of `method` per stream.
pub struct Search<'a> {
    /// The optimiser.
    pub method: Method,
    /// The swarm (and, for the others, the box and the budget).
    pub swarm: &'a SwarmConfig,
    /// When a swarm stops before its last iteration (the swarm only).
    pub settle: Option<Settle>,
    /// One stream per start.
    pub streams: Vec<Stream>,
    /// Evaluate in parallel where that pays.
    pub parallel: bool,
}

impl Search<'_> {
    /// Runs every start of the search on `objective`, with `gradient` for BFGS.
    pub fn run(
        self,
        objective: &impl Objective,
        gradient: &Gradient<'_>,
        observe: impl FnMut(Progress<'_>) -> ControlFlow<()>,
    ) -> Result<Vec<SwarmResult>> {
        match self.method {
            Method::Pso => pso::run_many_until(
                objective,
                self.swarm,
                self.streams,
                self.parallel,
                self.settle,
                observe,
            ),
            Method::Ga => self.run_ga(objective, observe),
            Method::Bfgs => self.run_bfgs(objective, gradient, observe),
        }
    }

    /// The genetic algorithm from every stream.
    fn run_ga(
        self,
        objective: &impl Objective,
        mut observe: impl FnMut(Progress<'_>) -> ControlFlow<()>,
    ) -> Result<Vec<SwarmResult>> {
        let swarm = self.swarm;
        // The swarm's box, and about its evaluation budget: particles x (iterations + 1).
        let mut config = GaConfig {
            lower: swarm.lower.clone(),
            upper: swarm.upper.clone(),
            ..GaConfig::new(swarm.dimension(), 1.0)
        };
        let budget = swarm.particles * (swarm.iterations + 1);
        config.generations =
            (budget.saturating_sub(config.population) / (config.population - config.elites)).max(1);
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

    /// BFGS from a random start per stream, until the observer stops it.
    fn run_bfgs(
        self,
        objective: &impl Objective,
        gradient: &Gradient<'_>,
        mut observe: impl FnMut(Progress<'_>) -> ControlFlow<()>,
    ) -> Result<Vec<SwarmResult>> {
        let swarm = self.swarm;
        self.streams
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
                )
                .map_err(|e| match e {
                    // The start is drawn in the swarm's box: that is what the user can change.
                    HoprsError::Numerical(_) => HoprsError::invalid(
                        "Swarm.bounds",
                        "a box where the cost of a random start is finite (method \"bfgs\")",
                        format!("({:e}, {:e})", swarm.lower[0], swarm.upper[0]),
                    ),
                    other => other,
                })?;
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
            .collect()
    }
}

/// Eq. 6 and its gradient `2 H lambda + 2 mu A^T (q(T) - q_f)` from the forward sensitivities `A`, plus the
/// planner's limit penalty and its gradient; a failed integration costs `+inf`.
pub fn penalised_gradient(planner: &Planner, lambda: &[f64], gradient: &mut [f64]) -> f64 {
    let Ok((q, a)) = linearize(planner, lambda) else {
        gradient.fill(0.0);
        return f64::INFINITY;
    };
    let residual = q - planner.problem().target;
    let mu = planner.problem().penalty;
    let x = DVector::from_column_slice(lambda);
    let mut g = planner.energy_matrix() * &x * 2.0
        + a.transpose() * DVector::from_column_slice(residual.as_slice()) * (2.0 * mu);
    if let Some(linear) = planner.energy_linear() {
        g += linear;
    }
    gradient.copy_from_slice(g.as_slice());
    planner.cost_from(planner.energy(lambda), &q) + planner.limit_penalty(lambda, Some(gradient))
}
