//! hoprs: minimum-energy attitude motions for a one-legged hopping robot in flight.
//!
//! The core is five layers, each using only those listed before it (and [`error`]):
//! - [`controls`]: the controls as natural cubic splines with zero ends or, for comparison, Fourier series;
//! - [`dynamics`]: the robot and the angular-momentum constraint (Eq. 3), integrated by RK4 in a vectorised
//!   hot loop;
//! - [`optim`]: the optimisers over a generic [`Objective`]: the paper's particle swarm, BFGS and a genetic
//!   algorithm, which know nothing of robots;
//! - [`planning`]: the problem and its cost (Eq. 6), the search over the knot values that meet the linear
//!   part of the target exactly, and the SQP polish into the exact constrained optimum;
//! - [`closed_loop`]: the shrinking-horizon replanner of a flight in progress, every tick in the core.
//!
//! The Python binding (`python/`, behind the `python` feature) sits on top and is not part of the Rust API.

pub mod closed_loop;
pub mod controls;
pub mod dynamics;
pub mod error;
pub mod optim;
pub mod planning;

#[cfg(feature = "python")]
mod python;

pub use controls::basis::SplineBasis;
pub use controls::fourier::FourierBasis;
pub use controls::spline::Spline;
pub use controls::{BasisKind, Controls};
pub use dynamics::model::Robot;
pub use dynamics::ode::Accuracy;
pub use error::{HoprsError, Result};
pub use optim::pso::{Progress, Stream, SwarmConfig, SwarmResult};
pub use optim::Objective;
pub use planning::derivatives::sensitivity::jacobian;
pub use planning::problem::definition::Problem;
pub use planning::problem::objective::Planner;
pub use planning::problem::subspace::Subspace;
pub use planning::problem::trajectory::Trajectory;
pub use planning::run::optimize::{optimize, optimize_timed};
pub use planning::run::options::{search_dimension, RunOptions};
pub use planning::run::plan::{Phases, Plan};
pub use planning::solvers::polish::{PolishSettings, Polished};
pub use planning::solvers::search::Method;
