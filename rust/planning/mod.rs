//! The planner: the problem and its validation ([`problem`]), the cost of Eq. 6 ([`objective`]), the robot's
//! limits as exact linear inequalities ([`limits`]), the exact linear part of the terminal condition
//! ([`subspace`]), forward sensitivities ([`sensitivity`]) and the one-pass Hessian of `theta(T)`
//! ([`curvature`]), the SQP polish ([`polish`]), infeasible requests and continuations ([`feasibility`]), the
//! search before the polish ([`search`]), the flight's own time scale ([`scale`]), a run end to end
//! ([`plan`]), many rows of targets planned in parallel ([`batch`]) and the sampled motion ([`trajectory`]).
//!
//! The top layer of the core: uses [`crate::controls`], [`crate::dynamics`], [`crate::optim`] and
//! [`crate::error`]; nothing below uses it.

pub mod batch;
pub mod curvature;
pub mod feasibility;
pub mod limits;
pub mod objective;
pub mod plan;
pub mod polish;
pub mod problem;
pub mod reach;
pub mod scale;
pub mod search;
pub mod sensitivity;
pub mod subspace;
pub mod trajectory;
