//! How the controls `u(t) = (u1, u2)` are parametrised (paper Sec. 3): the natural cubic spline
//! ([`spline`]), the cardinal spline basis with zero ends and its exact Gram matrix ([`basis`]), the
//! traditional Fourier series of the paper's ref. \[8\] ([`fourier`]), the choice between them
//! ([`parametrisation`]); [`roots`] finds where a piece changes sign, [`trigonometric`] where a Fourier series
//! does.
//!
//! The bottom layer: uses only [`crate::error`] and knows nothing of the robot.

pub mod basis;
pub mod fourier;
pub mod parametrisation;
pub mod roots;
pub mod spline;
pub mod trigonometric;

pub use parametrisation::{BasisKind, Controls, Local, LocalPair};
