//! The earlier optimisers of the paper's ref. \[8\], for comparison with the swarm on equal terms: a
//! quasi-Newton method ([`bfgs`]) and a real-coded genetic algorithm ([`ga`]), both over an [`Objective`].
//!
//! [`Objective`]: crate::pso::Objective

mod bfgs;
mod ga;

pub use bfgs::{bfgs, BfgsSettings, Gradient, Minimum};
pub use ga::{ga, GaConfig, MAX_GENERATIONS};

use crate::pso::rank;
