//! The robot in flight and its motion: the robot and Eq. 3 ([`model`]), the robot as built, its whole mass
//! distribution ([`multibody`]), any planar tree of hinges and slides and its momentum map with exact
//! derivatives ([`tree`]), its limits ([`limits`]), RK4 with the integrator's settings
//! ([`ode`]), and the vectorised hot loop that integrates Eq. 3 under spline controls ([`flight`]), whose
//! SIMD build is chosen once per process ([`simd`]).
//!
//! Uses [`crate::controls`] (the controls it integrates) and [`crate::error`]; knows nothing of targets,
//! costs or optimisers.

pub mod flight;
pub mod limits;
pub mod model;
pub mod multibody;
pub mod ode;
pub mod simd;
pub mod sincos;
pub mod tree;
