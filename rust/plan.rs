//! Planning a motion end to end: validate, run the swarm on Eq. 6, report what was computed.

use std::ops::ControlFlow;

use nalgebra::Vector3;

use crate::error::Result;
use crate::objective::{Planner, Problem};
use crate::pso::{self, Progress, Stream, SwarmConfig};

/// How a run is carried out, beyond the problem and the swarm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunOptions {
    /// The seed of the swarm's random stream; the same seed gives the same result at any thread count.
    pub seed: u64,
    /// Evaluate the swarm's particles in parallel (rayon).
    pub parallel: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            seed: 0,
            parallel: true,
        }
    }
}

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
    /// Best cost after each swarm iteration.
    pub history: Vec<f64>,
    /// Objective evaluations spent.
    pub evaluations: usize,
    /// True when the observer stopped the swarm early.
    pub stopped: bool,
}

/// Plans `problem` with the swarm `swarm`; `observe` sees each iteration on the calling thread and may stop
/// the run.
pub fn optimize(
    problem: &Problem,
    swarm: &SwarmConfig,
    options: RunOptions,
    observe: impl FnMut(Progress<'_>) -> ControlFlow<()>,
) -> Result<Plan> {
    let planner = Planner::new(problem.clone())?;
    swarm.validate(planner.dimension())?;
    let found = pso::run(
        &planner,
        swarm,
        &Stream::new(options.seed),
        options.parallel,
        observe,
    )?;
    let final_state = planner.final_state(&found.best)?;
    let energy = planner.energy(&found.best);
    Ok(Plan {
        cost: planner.cost_from(energy, &final_state),
        energy,
        final_state,
        params: found.best,
        history: found.history,
        evaluations: found.evaluations,
        stopped: found.stopped,
    })
}
