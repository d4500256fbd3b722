//! Fourth-order Runge-Kutta for `q' = f(t, q)`: fixed step and adaptive (step doubling), without allocation per
//! step.
//!
//! Both integrate over one smooth span `[t0, t1]`; the caller splits the horizon at the spline knots so that a step
//! never straddles two polynomial pieces, which keeps RK4's fourth order (the controls are only C^2 at a knot).

use std::ops::{Add, Mul};

use crate::error::{HoprsError, Result};

/// How `q(T)` is integrated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Accuracy {
    /// Fixed-step RK4 with this many steps over `[0, T]`, split over the knot intervals as evenly as whole
    /// numbers allow (see [`steps_in`]).
    Steps(usize),
    /// Adaptive RK4 (step doubling) with this local error tolerance per step.
    Tolerance(f64),
}

/// The RK4 steps of interval `i` of `n` when `steps` are split over them: `steps / n`, one more for the first
/// `steps % n` intervals, so that no step straddles a knot.
#[inline]
pub fn steps_in(steps: usize, n: usize, i: usize) -> usize {
    steps / n + usize::from(i < steps % n)
}

/// A state RK4 can advance: a vector space over `f64`.
pub trait State: Copy + Add<Output = Self> + Mul<f64, Output = Self> {
    /// The max-norm, for the adaptive error estimate.
    fn max_abs(&self) -> f64;
}

impl<const R: usize> State for nalgebra::SVector<f64, R> {
    #[inline]
    fn max_abs(&self) -> f64 {
        self.amax()
    }
}

/// One classical RK4 step of size `h` from `(t, q)`.
#[inline]
pub fn rk4_step<S: State>(f: &impl Fn(f64, &S) -> S, t: f64, q: S, h: f64) -> S {
    let half = 0.5 * h;
    let k1 = f(t, &q);
    let k2 = f(t + half, &(q + k1 * half));
    let k3 = f(t + half, &(q + k2 * half));
    let k4 = f(t + h, &(q + k3 * h));
    q + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0)
}

/// Integrates from `t0` to `t1` with `steps` equal RK4 steps, calling `observe(t, q)` after each step.
#[inline]
pub fn fixed<S: State>(
    f: &impl Fn(f64, &S) -> S,
    t0: f64,
    t1: f64,
    mut q: S,
    steps: usize,
    observe: &mut impl FnMut(f64, &S),
) -> S {
    let h = (t1 - t0) / steps as f64;
    for i in 0..steps {
        let t = t0 + i as f64 * h;
        q = rk4_step(f, t, q, h);
        observe(if i + 1 == steps { t1 } else { t + h }, &q);
    }
    q
}

/// Settings and bookkeeping of the adaptive integrator.
#[derive(Debug, Clone, Copy)]
pub struct Adaptive {
    /// Largest accepted local error per step, in the max-norm of the state.
    pub tolerance: f64,
    /// The next trial step; carried from one span to the next.
    pub step: f64,
    /// Accepted steps so far.
    pub accepted: usize,
    /// Rejected trial steps so far.
    pub rejected: usize,
}

/// A hard cap on the steps of one adaptive integration, so that a pathological input cannot hang a run.
const MAX_ADAPTIVE_STEPS: usize = 1_000_000;

impl Adaptive {
    /// A fresh integrator with the given local error tolerance and first trial step.
    pub fn new(tolerance: f64, step: f64) -> Self {
        Self {
            tolerance,
            step,
            accepted: 0,
            rejected: 0,
        }
    }

    /// Integrates from `t0` to `t1` by step doubling: each step is taken once with `h` and twice with `h/2`;
    /// their difference over 15 estimates the local error of the two half steps, and the accepted state is the
    /// Richardson extrapolation `q2 + (q2 - q1) / 15` (fifth-order locally). Calls `observe` after each step.
    pub fn integrate<S: State>(
        &mut self,
        f: &impl Fn(f64, &S) -> S,
        t0: f64,
        t1: f64,
        mut q: S,
        observe: &mut impl FnMut(f64, &S),
    ) -> Result<S> {
        let mut t = t0;
        let span = t1 - t0;
        let min_step = span * 1e-12;
        while t < t1 {
            if self.accepted + self.rejected >= MAX_ADAPTIVE_STEPS {
                return Err(HoprsError::Numerical(format!(
                    "adaptive RK4 needed more than {MAX_ADAPTIVE_STEPS} steps; loosen Problem.rk4_tolerance"
                )));
            }
            let last = t + self.step >= t1 - min_step;
            let h = if last { t1 - t } else { self.step };
            let one = rk4_step(f, t, q, h);
            let half = rk4_step(f, t, q, 0.5 * h);
            let two = rk4_step(f, t + 0.5 * h, half, 0.5 * h);
            let error = (two + one * -1.0).max_abs() / 15.0;
            if !error.is_finite() {
                return Err(HoprsError::Numerical(
                    "adaptive RK4 met a non-finite state".into(),
                ));
            }
            // Standard controller for a fourth-order local error: h_new = h (tol / err)^(1/5), safety 0.9.
            let factor = if error == 0.0 {
                4.0
            } else {
                (0.9 * (self.tolerance / error).powf(0.2)).clamp(0.2, 4.0)
            };
            if error <= self.tolerance {
                q = two + (two + one * -1.0) * (1.0 / 15.0);
                t = if last { t1 } else { t + h };
                self.accepted += 1;
                observe(t, &q);
                if !last {
                    self.step = h * factor;
                }
            } else {
                self.rejected += 1;
                self.step = h * factor;
                if self.step < min_step {
                    return Err(HoprsError::Numerical(
                        "adaptive RK4 step underflow; the trajectory is not smooth enough for Problem.rk4_tolerance".into(),
                    ));
                }
            }
        }
        Ok(q)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    /// Harmonic oscillator x'' = -x: the exact solution is a rotation.
    fn oscillator(_t: f64, q: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new(q.y, -q.x)
    }

    #[test]
    fn fixed_step_is_fourth_order() {
        let q0 = Vector2::new(1.0, 0.0);
        let exact = Vector2::new(3f64.cos(), -3f64.sin());
        let error = |n| (fixed(&oscillator, 0.0, 3.0, q0, n, &mut |_, _| {}) - exact).norm();
        let ratio = error(40) / error(80);
        assert!((ratio - 16.0).abs() < 1.0, "ratio {ratio}");
    }

    #[test]
    #[allow(clippy::float_cmp)] // the last step must land on the end time exactly
    fn adaptive_meets_its_tolerance() {
        let q0 = Vector2::new(1.0, 0.0);
        let exact = Vector2::new(10f64.cos(), -10f64.sin());
        for tolerance in [1e-6, 1e-9, 1e-12] {
            let mut rk = Adaptive::new(tolerance, 1.0);
            let mut last = 0.0;
            let q = rk
                .integrate(&oscillator, 0.0, 10.0, q0, &mut |t, _| last = t)
                .unwrap();
            assert_eq!(last, 10.0);
            // The global error is bounded by the sum of the local errors.
            assert!(
                (q - exact).norm() < tolerance * rk.accepted as f64,
                "tol {tolerance}"
            );
        }
    }

    #[test]
    fn adaptive_refuses_a_blow_up() {
        let blow_up = |_t: f64, q: &Vector2<f64>| Vector2::new(q.x * q.x, 0.0);
        let mut rk = Adaptive::new(1e-8, 0.1);
        assert!(rk
            .integrate(&blow_up, 0.0, 2.0, Vector2::new(1.0, 0.0), &mut |_, _| {})
            .is_err());
    }
}
