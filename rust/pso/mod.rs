//! Global-best particle swarm optimisation (paper Sec. 4, Eqs. 7-8), generic over an [`Objective`].

mod config;
mod random;
mod run;
mod swarm;

pub use config::SwarmConfig;
pub use random::Stream;
pub use run::{run, run_many, Progress, SwarmResult, MAX_SWARMS};
pub(crate) use swarm::{first_min, rank};

/// A cost to minimise over `R^D`; it must be pure, since the swarm evaluates it from several threads at once.
pub trait Objective: Sync {
    /// `D`, the length of the decision vector.
    fn dimension(&self) -> usize;
    /// The cost at `x`; `NaN` is treated as `+inf`.
    fn cost(&self, x: &[f64]) -> f64;
}
