//! A run end to end: its options and their checks ([`options`]), what it returns ([`plan`]), the flight's
//! own time scale ([`scale`]), its planners and its rounds of swarms and polishes (`rounds.rs`), the second
//! round and the escalation of a limited run ([`escalation`]), the run itself ([`optimize`]), a replan's
//! bounded work within a tick ([`replan`]) and many rows of targets planned in parallel ([`batch`]); a tree's
//! plan ([`tree_plan`]) and the continuation of its stalled replan ([`tree_replan`]).
//!
//! The top layer of [`crate::planning`]: uses [`crate::planning::solvers`], [`crate::planning::derivatives`]
//! and [`crate::planning::problem`], [`crate::optim`], [`crate::dynamics`] and [`crate::error`].

pub mod batch;
pub mod escalation;
pub mod optimize;
pub mod options;
pub mod plan;
pub mod replan;
mod rounds;
pub mod scale;
pub mod tree_plan;
pub mod tree_replan;
