//! The problem and its exact parts: the problem and its validation ([`definition`]), the robot's limits as
//! exact linear inequalities ([`limits`]), the cost of Eq. 6 ([`objective`]), the exact linear part of the
//! terminal condition ([`subspace`]) and the sampled motion ([`trajectory`]).
//!
//! The bottom layer of [`crate::planning`]: uses [`crate::controls`], [`crate::dynamics`], [`crate::optim`]
//! (the [`Objective`](crate::optim::Objective) it implements) and [`crate::error`]; nothing of planning's
//! other layers.

pub mod definition;
pub mod limits;
pub mod objective;
pub mod subspace;
pub mod trajectory;
pub mod tree;
pub mod tree_motors;
pub mod tree_ranges;
