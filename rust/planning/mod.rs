//! The planner: the problem and its validation ([`problem`]), the cost of Eq. 6 ([`objective`]), the exact
//! linear part of the terminal condition ([`subspace`]), forward sensitivities ([`sensitivity`]), the SQP
//! polish ([`polish`]), the search before it ([`search`]), a run end to end ([`plan`]) and the sampled
//! motion ([`trajectory`]).
//!
//! The top layer of the core: uses [`crate::controls`], [`crate::dynamics`], [`crate::optim`] and
//! [`crate::error`]; nothing below uses it.

pub mod curvature;
pub mod feasibility;
pub mod limits;
pub mod objective;
pub mod plan;
pub mod polish;
pub mod problem;
pub mod search;
pub mod sensitivity;
pub mod subspace;
pub mod trajectory;
