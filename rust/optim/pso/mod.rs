//! Global-best particle swarm optimisation (paper Sec. 4, Eqs. 7-8), generic over an [`Objective`].
//!
//! [`Objective`]: crate::optim::Objective

mod config;
mod random;
mod run;
mod swarm;

pub use config::SwarmConfig;
pub use random::Stream;
pub use run::{run, run_many, run_many_until, Progress, Settle, SwarmResult, MAX_SWARMS};
pub(crate) use swarm::{first_min, rank};
