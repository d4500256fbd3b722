//! The earlier optimisers of the paper's ref. \[8\], for comparison with the swarm on equal terms: a
//! quasi-Newton method ([`bfgs`]) and a real-coded genetic algorithm ([`ga`]), both over an [`Objective`].
//!
//! [`Objective`]: crate::pso::Objective

mod bfgs;
mod ga;

pub use bfgs::{bfgs, BfgsSettings, Gradient, Minimum};
pub use ga::{ga, GaConfig, MAX_GENERATIONS};

use crate::pso::rank;

/// The standard test functions with known minima, shared by both optimisers' tests.
#[cfg(test)]
mod functions {
    use std::f64::consts::TAU;
    use std::sync::atomic::{AtomicUsize, Ordering};

    use crate::pso::Objective;

    /// `sum (x_i - shift)^2`: minimum 0 at `(shift, ...)`.
    pub struct Sphere {
        pub dimension: usize,
        pub shift: f64,
    }
    impl Objective for Sphere {
        fn dimension(&self) -> usize {
            self.dimension
        }
        fn cost(&self, x: &[f64]) -> f64 {
            x.iter().map(|v| (v - self.shift).powi(2)).sum()
        }
    }

    /// The chained Rosenbrock function: minimum 0 at `(1, ..., 1)`.
    pub struct Rosenbrock(pub usize);
    impl Objective for Rosenbrock {
        fn dimension(&self) -> usize {
            self.0
        }
        fn cost(&self, x: &[f64]) -> f64 {
            x.windows(2)
                .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
                .sum()
        }
    }

    /// The exact gradient of [`Rosenbrock`], written into `g`; returns the cost.
    pub fn rosenbrock_gradient(x: &[f64], g: &mut [f64]) -> f64 {
        g.fill(0.0);
        for i in 0..x.len() - 1 {
            let r = x[i + 1] - x[i] * x[i];
            g[i] += -400.0 * x[i] * r - 2.0 * (1.0 - x[i]);
            g[i + 1] += 200.0 * r;
        }
        Rosenbrock(x.len()).cost(x)
    }

    /// `10 D + sum (x_i^2 - 10 cos(2 pi x_i))`: global minimum 0 at the origin, a local minimum near every
    /// other integer point.
    pub struct Rastrigin(pub usize);
    impl Objective for Rastrigin {
        fn dimension(&self) -> usize {
            self.0
        }
        fn cost(&self, x: &[f64]) -> f64 {
            x.iter()
                .map(|v| v * v - 10.0 * (TAU * v).cos() + 10.0)
                .sum()
        }
    }

    /// An objective that counts its cost calls.
    pub struct Counted<O> {
        pub inner: O,
        pub calls: AtomicUsize,
    }
    impl<O: Objective> Counted<O> {
        pub fn new(inner: O) -> Self {
            Self {
                inner,
                calls: AtomicUsize::new(0),
            }
        }
        pub fn calls(&self) -> usize {
            self.calls.load(Ordering::Relaxed)
        }
    }
    impl<O: Objective> Objective for Counted<O> {
        fn dimension(&self) -> usize {
            self.inner.dimension()
        }
        fn cost(&self, x: &[f64]) -> f64 {
            self.calls.fetch_add(1, Ordering::Relaxed);
            self.inner.cost(x)
        }
    }
}
