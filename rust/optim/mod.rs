//! The optimisers, generic over an [`Objective`] and knowing nothing of robots: the paper's global-best
//! particle swarm ([`pso`]), and the earlier methods of its ref. \[8\] for comparison on equal terms, a
//! quasi-Newton method ([`bfgs`]) and a real-coded genetic algorithm ([`ga`]); and the
//! exact least distance programs that solve the polish's quadratic subproblems ([`nnls`]).
//!
//! Uses only [`crate::error`]; the planning layer above implements [`Objective`] for its problems.

mod bfgs;
mod ga;
pub mod nnls;
pub mod pso;
#[cfg(test)]
pub(crate) mod testing;

pub use bfgs::{bfgs, BfgsSettings, Gradient, Minimum};
pub use ga::{ga, GaConfig, MAX_GENERATIONS};

use crate::optim::pso::rank;

/// A cost to minimise over `R^D`; it must be pure, since the optimisers evaluate it from several threads at
/// once.
pub trait Objective: Sync {
    /// `D`, the length of the decision vector.
    fn dimension(&self) -> usize;
    /// The cost at `x`; `NaN` is treated as `+inf`.
    fn cost(&self, x: &[f64]) -> f64;
}
