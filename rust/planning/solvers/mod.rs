//! The solvers of the planning problem: what the two SQPs share ([`sqp`]), the SQP polish into the exact
//! constrained optimum ([`polish`], the step of its iterations in `polish_step`), a motion within the limits or
//! the proof that none exists ([`feasibility`]), the continuations ([`continuation`]; a tree's in its ranges,
//! [`tree_continuation`]), the extremes of `theta(T)` within the limits from one start ([`extreme`]) and from as
//! many as the swarms give ([`reach`]), a request out of reach ([`refusal`]) and the search before the polish
//! ([`search`]).
//!
//! Uses [`crate::planning::derivatives`] and [`crate::planning::problem`], [`crate::optim`] (the optimisers
//! and least distance programs they run), [`crate::dynamics`] and [`crate::error`].

pub mod continuation;
pub mod extreme;
pub mod feasibility;
pub mod polish;
mod polish_step;
pub mod reach;
pub mod refusal;
pub mod search;
pub mod sqp;
pub mod tree_admit;
pub mod tree_continuation;
pub mod tree_polish;
pub mod tree_program;
pub mod tree_reach;
