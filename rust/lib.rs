//! hoprs: minimum-energy attitude motions for a one-legged hopping robot in flight.
//!
//! The controls are natural cubic splines with zero ends ([`spline`], [`basis`]) or, for comparison, Fourier
//! series ([`fourier`]), behind one parametrisation ([`controls`]). The state equation is the
//! angular-momentum constraint ([`model`], Eq. 3) integrated by RK4 ([`ode`]; its vectorised hot loop in
//! [`flight`]), the cost is Eq. 6 ([`objective`]). A global-best particle swarm ([`pso`]), or the earlier
//! BFGS and genetic algorithm ([`optim`]), searches, over the knot values that meet the linear part of the
//! target exactly ([`subspace`]); SQP with forward sensitivities ([`sensitivity`]) polishes the answer into
//! the exact constrained optimum ([`polish`]). [`search`] and [`plan`] run it all.

pub mod basis;
pub mod controls;
pub mod error;
pub mod flight;
pub mod fourier;
pub mod model;
pub mod objective;
pub mod ode;
pub mod optim;
pub mod plan;
pub mod polish;
pub mod problem;
pub mod pso;
pub mod search;
pub mod sensitivity;
pub mod spline;
pub mod subspace;
pub mod trajectory;

#[cfg(test)]
mod testing;

#[cfg(feature = "python")]
mod python;

pub use basis::SplineBasis;
pub use controls::{BasisKind, Controls};
pub use error::{HoprsError, Result};
pub use fourier::FourierBasis;
pub use model::Robot;
pub use objective::Planner;
pub use plan::{optimize, search_dimension, Plan, RunOptions};
pub use polish::{PolishSettings, Polished};
pub use problem::{Accuracy, Problem};
pub use pso::{Objective, Stream, SwarmConfig, SwarmResult};
pub use search::Method;
pub use spline::Spline;
pub use subspace::Subspace;
pub use trajectory::Trajectory;
