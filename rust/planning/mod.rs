//! The planner: the problem and its exact parts ([`problem`]: the problem, the robot's limits as exact linear
//! inequalities, the cost of Eq. 6, the exact linear part of the terminal condition and the sampled motion),
//! the exact derivatives ([`derivatives`]: forward sensitivities and the one-pass Hessian of `theta(T)`), the
//! solvers ([`solvers`]: the SQP polish, infeasible requests and continuations, the search before the polish
//! and the reach of `theta(T)`) and a run end to end ([`run`]: its options, the flight's own time scale, the
//! run itself and many rows of targets planned in parallel).
//!
//! The top layer of the core: uses [`crate::controls`], [`crate::dynamics`], [`crate::optim`] and
//! [`crate::error`]; nothing below uses it.

pub mod derivatives;
pub mod problem;
pub mod run;
pub mod solvers;
