//! Objectives with known minima for the optimisers' tests: the standard test functions, and two that probe
//! the bounds and the NaN rule.

use std::f64::consts::TAU;
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::optim::Objective;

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

/// `-sum x_i`: its minimum over a box is the box's upper corner.
pub struct Slope(pub usize);
impl Objective for Slope {
    fn dimension(&self) -> usize {
        self.0
    }
    fn cost(&self, x: &[f64]) -> f64 {
        -x.iter().sum::<f64>()
    }
}

/// NaN for `x_0 > 0`, else `-x_0`: the best finite cost is at `x_0 = 0`.
pub struct NanRight;
impl Objective for NanRight {
    fn dimension(&self) -> usize {
        1
    }
    fn cost(&self, x: &[f64]) -> f64 {
        if x[0] > 0.0 {
            f64::NAN
        } else {
            -x[0]
        }
    }
}

/// An observer that counts its calls in `calls` and stops the run at iteration `at`.
pub fn stop_at(
    at: usize,
    calls: &mut usize,
) -> impl FnMut(crate::optim::pso::Progress<'_>) -> std::ops::ControlFlow<()> + '_ {
    move |p| {
        *calls += 1;
        if p.iteration == at {
            std::ops::ControlFlow::Break(())
        } else {
            std::ops::ControlFlow::Continue(())
        }
    }
}
