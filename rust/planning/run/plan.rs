//! What a run returns: the planned motion and where the run's time went.

use nalgebra::Vector3;

use crate::planning::solvers::polish::Polished;

/// A planned motion: the knot values and what they achieve.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// `lambda`, the knot values of `u1` then `u2`.
    pub params: Vec<f64>,
    /// `J(lambda)` (Eq. 6).
    pub cost: f64,
    /// `integral_0^T |u|^2 dt`.
    pub energy: f64,
    /// `q(T; lambda)`.
    pub final_state: Vector3<f64>,
    /// Best cost over all swarms after each iteration.
    pub history: Vec<f64>,
    /// Objective evaluations spent by the swarms.
    pub evaluations: usize,
    /// True when the observer stopped the swarms early.
    pub stopped: bool,
    /// Swarms whose bests were polished or compared: `starts`, or twice that where a second round ran.
    pub swarms: usize,
    /// The polish of the kept motion, when the run polished.
    pub polish: Option<Polished>,
}

/// Where a run's wall time went, in seconds, for the benches (`benches/cold_plan.py`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Phases {
    /// Before the search: the planners, the limits and the check that a motion within them exists.
    pub setup: f64,
    /// The first round of swarms.
    pub search: f64,
    /// The polishes of the first round's bests.
    pub polish: f64,
    /// The second round and the escalation's stages where they ran: their swarms and their polishes.
    pub second_round: f64,
    /// Where no polish converged: the continuations to a plan, or to the refusal.
    pub fallback: f64,
}
