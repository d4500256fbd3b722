//! The solvers of the planning problem: the SQP polish into the exact constrained optimum ([`polish`]),
//! infeasible requests and continuations ([`feasibility`]), the search before the polish ([`search`]) and the
//! search for how far `theta(T)` can go within the limits ([`reach`]).
//!
//! Uses [`crate::planning::derivatives`] and [`crate::planning::problem`], [`crate::optim`] (the optimisers
//! and least distance programs they run), [`crate::dynamics`] and [`crate::error`].

pub mod feasibility;
pub mod polish;
pub mod reach;
pub mod search;
