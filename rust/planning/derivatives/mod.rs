//! The exact derivatives of RK4's final state in the knot values: the forward sensitivities, the `3 x D`
//! matrix `dq(T) / dlambda` ([`sensitivity`]), and the one-pass Hessian of `theta(T)` with them
//! ([`curvature`]).
//!
//! Uses [`crate::planning::problem`] (the [`Planner`](crate::planning::problem::objective::Planner) whose
//! integration they differentiate), [`crate::dynamics`] and [`crate::error`].

pub mod curvature;
pub mod sensitivity;
