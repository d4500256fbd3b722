//! The planner, in four layers, each using only those listed before it:
//! - [`problem`]: the problem and its exact parts: the problem and its validation, the robot's limits as
//!   exact linear inequalities, the cost of Eq. 6 (the [`Planner`](problem::objective::Planner)), the exact
//!   linear part of the terminal condition and the sampled motion;
//! - [`derivatives`]: the exact derivatives of RK4's final state, the forward sensitivities and the one-pass
//!   Hessian of `theta(T)`;
//! - [`solvers`]: what the SQPs share, the SQP polish, a motion within the limits or the proof that none
//!   exists, the continuations, the extremes of `theta(T)` within the limits and their reach, a request out
//!   of reach, and the search before the polish;
//! - [`run`]: a run end to end: its options, what it returns, the flight's own time scale, its rounds of
//!   swarms and polishes and their escalation, the run itself and many rows of targets planned in parallel.
//!
//! The top layer of the core: uses [`crate::controls`], [`crate::dynamics`], [`crate::optim`] and
//! [`crate::error`]; nothing below uses it.

pub mod derivatives;
pub mod problem;
pub mod run;
pub mod solvers;
