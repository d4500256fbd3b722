//! How a run is carried out: its options beyond the problem and the swarm, hoprs's defaults for them, and the
//! check of the settings that only make sense together.

use crate::error::{HoprsError, Result};
use crate::optim::pso::{Settle, SwarmConfig, MAX_SWARMS};
use crate::planning::problem::definition::MAX_STEPS;
use crate::planning::problem::objective::Planner;
use crate::planning::solvers::polish::PolishSettings;
use crate::planning::solvers::search::Method;

/// How a run is carried out, beyond the problem and the swarm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// The seed of the random streams; the same seed gives the same result at any thread count.
    pub seed: u64,
    /// Evaluate the swarms' particles in parallel (rayon).
    pub parallel: bool,
    /// What searches before the polish: the paper's swarm, or an earlier optimiser of its ref. \[8\].
    pub method: Method,
    /// Independent swarms, each on its own stream split from the seed; the best is kept.
    pub starts: usize,
    /// Search only the knot values that meet `psi(T)` and `l(T)` exactly
    /// ([`Subspace`](crate::planning::problem::subspace::Subspace)); `false` searches all of `lambda` against
    /// the full penalty of Eq. 6, as the paper does.
    pub subspace: bool,
    /// Polish each swarm's best into the exact constrained optimum; `None` keeps the swarm's answer.
    pub polish: Option<PolishSettings>,
    /// Fixed RK4 steps per knot interval for the swarms' evaluations, when they may be coarser than the
    /// problem's own integrator: the swarms only pick a basin, and the polish and the reported motion use the
    /// problem's accuracy. `None` searches at the problem's accuracy.
    pub search_steps: Option<usize>,
    /// Stop each swarm once its best has settled, when the polish only needs the basin; `None` runs every
    /// iteration.
    pub settle: Option<Settle>,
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
            settle: Some(SETTLE),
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
            settle: None,
        }
    }
}

/// The default coarse search: RK4 steps per knot interval for the swarms of a polished run. At 5 per
/// interval the error in `q(T)` is about `1e-7` (SPEC), far below what separates two basins.
pub const SEARCH_STEPS_PER_INTERVAL: usize = 5;

/// When a swarm of a polished run has settled: its best fell by at most `1e-3` (relative) over 5 iterations.
/// The polish needs only the basin: on the random targets of `benches/reliability.py` at 5, 0.5 and 0.2 s
/// every run still reaches the best motion found, with about a sixth of the evaluations of 100 iterations.
pub const SETTLE: Settle = Settle {
    patience: 5,
    tolerance: 1e-3,
};

/// The length of the vector the swarm searches: `D`, or `D - 2` over the subspace.
pub fn search_dimension(planner: &Planner, options: &RunOptions) -> usize {
    planner.dimension() - if options.subspace { 2 } else { 0 }
}

/// Settings that only make sense together, checked before any work starts.
pub(super) fn validate(planner: &Planner, swarm: &SwarmConfig, options: &RunOptions) -> Result<()> {
    if !(1..=MAX_SWARMS).contains(&options.starts) {
        return Err(HoprsError::invalid(
            "starts",
            &format!("an integer in [1, {MAX_SWARMS}]"),
            options.starts,
        ));
    }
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
