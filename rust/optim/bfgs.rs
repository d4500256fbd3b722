//! Quasi-Newton minimisation from a start point: BFGS (Nocedal & Wright, *Numerical Optimization*, 2nd ed.,
//! Alg. 6.1) with a line search for the strong Wolfe conditions (Alg. 3.5, with `zoom`, Alg. 3.6).
//!
//! Gradients come from the caller (the forward sensitivities, where they exist) or else from central
//! differences of the cost. A trial point whose cost or gradient is not finite counts as a failed trial: the
//! line search shrinks the step and never accepts it.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use crate::error::{finite_slice, HoprsError, Result};
use crate::optim::Objective;

/// A gradient supplied by the caller: writes `grad f(x)` into its second argument and returns `f(x)`. Both
/// come from one call because sensitivities yield them together from one integration.
pub type Gradient<'a> = dyn Fn(&[f64], &mut [f64]) -> f64 + Sync + 'a;

/// Stopping rule of [`bfgs`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BfgsSettings {
    /// Most iterations (one line search each).
    pub max_iterations: usize,
    /// Stop, converged, once `max |g_i| <= gradient_tolerance`.
    pub gradient_tolerance: f64,
    /// Stop once a step moves no coordinate by more than `step_tolerance * max(1, max |x_i|)`: progress has
    /// stalled at the resolution of the cost, which is what bounds finite-difference gradients.
    pub step_tolerance: f64,
}

/// Largest iteration count accepted.
pub const MAX_ITERATIONS: usize = 100_000_000;

impl Default for BfgsSettings {
    /// A gradient tolerance above the ~`1e-8` relative accuracy of central differences, so that the default
    /// also converges without a caller's gradient.
    fn default() -> Self {
        Self {
            max_iterations: 1000,
            gradient_tolerance: 1e-6,
            step_tolerance: 1e-12,
        }
    }
}

impl BfgsSettings {
    /// Checks every setting.
    pub fn validate(&self) -> Result<()> {
        if !(1..=MAX_ITERATIONS).contains(&self.max_iterations) {
            return Err(HoprsError::invalid(
                "Bfgs.max_iterations",
                &format!("an integer in [1, {MAX_ITERATIONS}]"),
                self.max_iterations,
            ));
        }
        for (name, value) in [
            ("Bfgs.gradient_tolerance", self.gradient_tolerance),
            ("Bfgs.step_tolerance", self.step_tolerance),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(HoprsError::invalid(name, "finite and >= 0", value));
            }
        }
        Ok(())
    }
}

/// Where [`bfgs`] stopped.
#[derive(Debug, Clone, PartialEq)]
pub struct Minimum {
    /// The last accepted point.
    pub x: Vec<f64>,
    /// Its cost.
    pub cost: f64,
    /// `max |g_i|` there.
    pub gradient_norm: f64,
    /// Iterations taken.
    pub iterations: usize,
    /// Cost evaluations spent: one per cost call or call of the caller's gradient, `2 D` per
    /// finite-difference gradient.
    pub evaluations: usize,
    /// True when the gradient test passed; a stop on the step tolerance, the iteration limit or a failed line
    /// search leaves it false.
    pub converged: bool,
}

/// Sufficient-decrease constant `c1` of the Wolfe conditions (Nocedal & Wright's usual value).
const C1: f64 = 1e-4;
/// Curvature constant `c2`, the value Nocedal & Wright recommend for quasi-Newton methods.
const C2: f64 = 0.9;
/// Most trial steps in each phase of one line search.
const MAX_TRIALS: usize = 60;

/// Costs and gradients, with every cost call counted.
struct Oracle<'a, O> {
    objective: &'a O,
    gradient: Option<&'a Gradient<'a>>,
    parallel: bool,
    evaluations: usize,
    /// The caller's gradient at `cached_at`, kept from [`Oracle::cost`] so that asking for the gradient at
    /// the same point costs nothing more.
    cached: Vec<f64>,
    cached_at: Vec<f64>,
}

impl<'a, O: Objective> Oracle<'a, O> {
    fn new(objective: &'a O, gradient: Option<&'a Gradient<'a>>, parallel: bool) -> Self {
        let d = objective.dimension();
        Self {
            objective,
            gradient,
            parallel,
            evaluations: 0,
            cached: vec![0.0; d],
            cached_at: Vec::new(),
        }
    }

    /// The cost at `x`.
    fn cost(&mut self, x: &[f64]) -> f64 {
        self.evaluations += 1;
        match self.gradient {
            Some(gradient) => {
                self.cached_at.clear();
                self.cached_at.extend_from_slice(x);
                gradient(x, &mut self.cached)
            }
            None => self.objective.cost(x),
        }
    }

    /// The gradient at `x`, or `None` where it is not finite.
    fn gradient(&mut self, x: &[f64]) -> Option<DVector<f64>> {
        let g = match self.gradient {
            Some(_) if self.cached_at == x => self.cached.clone(),
            Some(gradient) => {
                self.evaluations += 1;
                let mut g = vec![0.0; x.len()];
                gradient(x, &mut g);
                g
            }
            None => self.central_differences(x),
        };
        g.iter()
            .all(|v| v.is_finite())
            .then(|| DVector::from_vec(g))
    }

    /// `(f(x + h e_i) - f(x - h e_i)) / 2h` with `h = cbrt(eps) max(1, |x_i|)`, the step that balances the
    /// `O(h^2)` truncation error against rounding (Nocedal & Wright Sec. 8.1). The `2 D` costs are pure, so
    /// they run in parallel when asked, each landing at its own index.
    fn central_differences(&mut self, x: &[f64]) -> Vec<f64> {
        let objective = self.objective;
        let steps: Vec<f64> = x
            .iter()
            .map(|v| f64::EPSILON.cbrt() * v.abs().max(1.0))
            .collect();
        let shifted = |j: usize| {
            let mut z = x.to_vec();
            let i = j / 2;
            z[i] += if j.is_multiple_of(2) {
                steps[i]
            } else {
                -steps[i]
            };
            objective.cost(&z)
        };
        let mut costs = vec![0.0; 2 * x.len()];
        if self.parallel {
            costs
                .par_iter_mut()
                .enumerate()
                .for_each(|(j, c)| *c = shifted(j));
        } else {
            costs
                .iter_mut()
                .enumerate()
                .for_each(|(j, c)| *c = shifted(j));
        }
        self.evaluations += costs.len();
        // The step actually taken, `(x + h) - (x - h)`, differs from `2 h` by rounding.
        (0..x.len())
            .map(|i| {
                let width = (x[i] + steps[i]) - (x[i] - steps[i]);
                (costs[2 * i] - costs[2 * i + 1]) / width
            })
            .collect()
    }
}

/// A point `x` on the search line, with its step length `alpha`, cost, gradient and slope `g^T p`.
#[derive(Clone)]
struct Point {
    alpha: f64,
    x: DVector<f64>,
    cost: f64,
    gradient: DVector<f64>,
    slope: f64,
}

/// The line `x + alpha p` from `start` along the descent direction `p`.
struct Line<'a> {
    start: &'a Point,
    direction: &'a DVector<f64>,
}

impl Line<'_> {
    /// The sufficient-decrease (Armijo) condition, Eq. 3.6a; a non-finite cost never passes.
    fn decreases(&self, alpha: f64, cost: f64) -> bool {
        cost.is_finite() && cost <= self.start.cost + C1 * alpha * self.start.slope
    }

    /// The strong curvature condition, Eq. 3.7b.
    fn flattens(&self, slope: f64) -> bool {
        slope.abs() <= -C2 * self.start.slope
    }

    /// The cost at step `alpha`, and the point itself when the cost passes `accept`, has a finite gradient,
    /// and so may be kept. Its gradient is only asked for then, which spares `2 D` costs per rejected trial
    /// with finite differences.
    fn probe<O: Objective>(
        &self,
        oracle: &mut Oracle<'_, O>,
        alpha: f64,
        accept: impl Fn(f64) -> bool,
    ) -> (f64, Option<Point>) {
        let x = &self.start.x + alpha * self.direction;
        let cost = oracle.cost(x.as_slice());
        if !accept(cost) {
            return (cost, None);
        }
        let Some(gradient) = oracle.gradient(x.as_slice()) else {
            return (f64::INFINITY, None);
        };
        let slope = gradient.dot(self.direction);
        (
            cost,
            Some(Point {
                alpha,
                x,
                cost,
                gradient,
                slope,
            }),
        )
    }

    /// Alg. 3.5: grows the step from `alpha` until it satisfies the strong Wolfe conditions or brackets an
    /// interval that holds such steps, then hands the bracket to [`Line::zoom`]. `None` if no step with
    /// sufficient decrease was found.
    fn search<O: Objective>(&self, oracle: &mut Oracle<'_, O>, mut alpha: f64) -> Option<Point> {
        let mut previous = self.start.clone();
        for _ in 0..MAX_TRIALS {
            let first = previous.alpha == 0.0;
            let (cost, point) = self.probe(oracle, alpha, |cost| {
                self.decreases(alpha, cost) && (first || cost < previous.cost)
            });
            let Some(point) = point else {
                return self.zoom(oracle, previous, (alpha, cost));
            };
            if self.flattens(point.slope) {
                return Some(point);
            }
            if point.slope >= 0.0 {
                let hi = (previous.alpha, previous.cost);
                return self.zoom(oracle, point, hi);
            }
            previous = point;
            alpha *= 2.0;
        }
        (previous.alpha > 0.0).then_some(previous)
    }

    /// Alg. 3.6: shrinks the bracket between `lo` (sufficient decrease, the lowest cost so far, slope toward
    /// `hi`) and `hi = (alpha, cost)` until a step satisfies the strong Wolfe conditions. Trial steps come
    /// from the quadratic through `lo`'s cost and slope and `hi`'s cost, kept within the middle 80% of the
    /// bracket; where `hi`'s cost is not finite there is nothing to fit and the step is bisected. If the
    /// bracket collapses first, `lo` is returned when it is a step at all.
    fn zoom<O: Objective>(
        &self,
        oracle: &mut Oracle<'_, O>,
        mut lo: Point,
        mut hi: (f64, f64),
    ) -> Option<Point> {
        for _ in 0..MAX_TRIALS {
            let width = hi.0 - lo.alpha;
            if width.abs() <= f64::EPSILON * lo.alpha.abs().max(hi.0.abs()) {
                break;
            }
            let bend = hi.1 - lo.cost - lo.slope * width;
            let fraction = -lo.slope * width / (2.0 * bend);
            let fraction = if hi.1.is_finite() && bend > 0.0 && fraction.is_finite() {
                fraction.clamp(0.1, 0.9)
            } else {
                0.5
            };
            let alpha = lo.alpha + fraction * width;
            let (cost, point) = self.probe(oracle, alpha, |cost| {
                self.decreases(alpha, cost) && cost < lo.cost
            });
            let Some(point) = point else {
                hi = (alpha, cost);
                continue;
            };
            if self.flattens(point.slope) {
                return Some(point);
            }
            if point.slope * width >= 0.0 {
                hi = (lo.alpha, lo.cost);
            }
            lo = point;
        }
        (lo.alpha > 0.0).then_some(lo)
    }
}

/// Minimises `objective` from `x0` by BFGS (Nocedal & Wright Alg. 6.1): the direction `p = -H g` from the
/// inverse-Hessian approximation `H`, a strong-Wolfe line search along it (`Line::search`), and the update
/// Eq. 6.17 of `H` from the step `s` and gradient change `y`. `H` starts as the identity, with a first trial
/// step no longer than 1, and is rescaled by `s^T y / y^T y` (Eq. 6.20) just before its first update. The
/// update is skipped when `s^T y` is not positive, which keeps `H` positive definite; should `p` nonetheless
/// fail to descend, `H` is reset to the identity.
///
/// `gradient` is the caller's gradient (see [`Gradient`]); `None` takes central differences of
/// `objective.cost`, evaluated in parallel when `parallel`. The result is the same at any thread count.
pub fn bfgs(
    objective: &impl Objective,
    x0: &[f64],
    gradient: Option<&Gradient<'_>>,
    settings: &BfgsSettings,
    parallel: bool,
) -> Result<Minimum> {
    let d = objective.dimension();
    settings.validate()?;
    finite_slice("Bfgs.x0", x0, d)?;
    let mut oracle = Oracle::new(objective, gradient, parallel);
    let cost = oracle.cost(x0);
    let gradient = if cost.is_finite() {
        oracle.gradient(x0)
    } else {
        None
    };
    let Some(gradient) = gradient else {
        return Err(HoprsError::Numerical(format!(
            "the cost or its gradient at Bfgs.x0 is not finite (cost {cost})"
        )));
    };
    let mut here = Point {
        alpha: 0.0,
        x: DVector::from_column_slice(x0),
        cost,
        gradient,
        slope: 0.0,
    };
    let mut h = DMatrix::identity(d, d);
    let mut updated = false;
    let mut iterations = 0;
    while iterations < settings.max_iterations && here.gradient.amax() > settings.gradient_tolerance
    {
        let mut p = -(&h * &here.gradient);
        here.slope = here.gradient.dot(&p);
        if here.slope >= 0.0 || here.slope.is_nan() {
            h.fill_with_identity();
            p = -&here.gradient;
            here.slope = -here.gradient.norm_squared();
        }
        let first = if iterations == 0 {
            (1.0 / here.gradient.norm()).min(1.0)
        } else {
            1.0
        };
        let line = Line {
            start: &here,
            direction: &p,
        };
        let Some(mut next) = line.search(&mut oracle, first) else {
            break;
        };
        let s = &next.x - &here.x;
        let y = &next.gradient - &here.gradient;
        let sy = s.dot(&y);
        if sy > f64::EPSILON * s.norm() * y.norm() {
            if !updated {
                h *= sy / y.norm_squared();
                updated = true;
            }
            let rho = 1.0 / sy;
            let hy = &h * &y;
            h += (rho + rho * rho * y.dot(&hy)) * &s * s.transpose()
                - rho * (&hy * s.transpose() + &s * hy.transpose());
        }
        iterations += 1;
        next.alpha = 0.0;
        here = next;
        if s.amax() <= settings.step_tolerance * here.x.amax().max(1.0) {
            break;
        }
    }
    let gradient_norm = here.gradient.amax();
    Ok(Minimum {
        x: here.x.as_slice().to_vec(),
        cost: here.cost,
        gradient_norm,
        iterations,
        evaluations: oracle.evaluations,
        converged: gradient_norm <= settings.gradient_tolerance,
    })
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::{AtomicUsize, Ordering};

    use super::*;
    use crate::optim::testing::{rosenbrock_gradient, Counted, Rastrigin, Rosenbrock, Sphere};

    fn settings(gradient_tolerance: f64) -> BfgsSettings {
        BfgsSettings {
            gradient_tolerance,
            ..BfgsSettings::default()
        }
    }

    fn distance(x: &[f64], to: f64) -> f64 {
        x.iter().map(|v| (v - to).abs()).fold(0.0, f64::max)
    }

    #[test]
    fn finds_the_minimum_of_the_sphere() {
        let sphere = Sphere {
            dimension: 5,
            shift: 0.7,
        };
        let m = bfgs(
            &sphere,
            &[-3.0, 2.0, 0.0, 10.0, -1.0],
            None,
            &settings(1e-8),
            false,
        )
        .unwrap();
        assert!(m.converged && m.cost < 1e-16, "{m:?}");
        assert!(distance(&m.x, 0.7) < 1e-8, "{m:?}");
    }

    #[test]
    fn finds_the_minimum_of_rosenbrock() {
        for (x0, tolerance) in [(vec![-1.2, 1.0], 1e-6), (vec![0.0; 4], 1e-6)] {
            let f = Rosenbrock(x0.len());
            let m = bfgs(&f, &x0, None, &settings(tolerance), false).unwrap();
            assert!(m.converged && m.cost < 1e-12, "{m:?}");
            assert!(distance(&m.x, 1.0) < 1e-5, "{m:?}");
        }
    }

    #[test]
    fn analytic_and_finite_difference_gradients_agree_on_rosenbrock() {
        let f = Rosenbrock(4);
        let x0 = [0.0, 0.5, -0.5, 0.0];
        let exact = bfgs(&f, &x0, Some(&rosenbrock_gradient), &settings(1e-10), false).unwrap();
        let differenced = bfgs(&f, &x0, None, &settings(1e-6), true).unwrap();
        assert!(exact.converged && differenced.converged);
        assert!(
            exact.cost < 1e-20 && distance(&exact.x, 1.0) < 1e-10,
            "{exact:?}"
        );
        let apart = exact
            .x
            .iter()
            .zip(&differenced.x)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(apart < 1e-5, "{exact:?} {differenced:?}");
        // Each call of the caller's gradient is one evaluation; each differenced gradient is 2 D.
        assert!(exact.evaluations < differenced.evaluations);
    }

    #[test]
    fn finds_the_global_minimum_of_rastrigin_from_its_basin() {
        let m = bfgs(&Rastrigin(2), &[0.3, -0.2], None, &settings(1e-7), false).unwrap();
        assert!(m.converged && m.cost < 1e-12, "{m:?}");
        assert!(distance(&m.x, 0.0) < 1e-7, "{m:?}");
    }

    #[test]
    fn stops_at_a_local_minimum_of_rastrigin_from_afar() {
        let m = bfgs(&Rastrigin(2), &[2.7, -3.4], None, &settings(1e-6), false).unwrap();
        assert!(m.converged && m.gradient_norm <= 1e-6, "{m:?}");
        // A local minimum, not the global one: Rastrigin's sit near the integer points, with cost >= 0
        // (here near (3, -3), cost about 18).
        assert!(m.cost > 1.0, "{m:?}");
        assert!(m.x.iter().all(|v| (v - v.round()).abs() < 0.05), "{m:?}");
    }

    #[test]
    fn evaluations_count_every_cost_call() {
        let f = Counted::new(Rosenbrock(3));
        let m = bfgs(&f, &[-1.0, 0.5, 2.0], None, &settings(1e-6), true).unwrap();
        assert_eq!(m.evaluations, f.calls());
        let exact = |x: &[f64], g: &mut [f64]| {
            f.cost(x);
            rosenbrock_gradient(x, g)
        };
        let before = f.calls();
        let m = bfgs(
            &Rosenbrock(3),
            &[-1.0, 0.5, 2.0],
            Some(&exact),
            &settings(1e-9),
            false,
        )
        .unwrap();
        assert!(m.converged);
        assert_eq!(m.evaluations, f.calls() - before);
    }

    #[test]
    fn nan_costs_are_never_accepted() {
        // The cost saturates far from the minimum, so the secant Hessian is tiny and the quasi-Newton step
        // overshoots far into the region where the cost is NaN.
        struct Walled(AtomicUsize);
        impl Objective for Walled {
            fn dimension(&self) -> usize {
                2
            }
            fn cost(&self, x: &[f64]) -> f64 {
                if x.iter().any(|&v| v >= 1.0) {
                    self.0.fetch_add(1, Ordering::Relaxed);
                    f64::NAN
                } else {
                    (1.0 + x.iter().map(|v| (v - 0.5).powi(2)).sum::<f64>()).sqrt()
                }
            }
        }
        let walled = Walled(AtomicUsize::new(0));
        let m = bfgs(&walled, &[-10.0, -8.0], None, &settings(1e-7), false).unwrap();
        assert!(
            walled.0.load(Ordering::Relaxed) > 0,
            "the NaN region was never probed"
        );
        assert!(m.converged && m.cost.is_finite(), "{m:?}");
        assert!(distance(&m.x, 0.5) < 1e-6, "{m:?}");
        let at_nan = bfgs(&walled, &[2.0, 0.0], None, &settings(1e-7), false).unwrap_err();
        assert!(at_nan.to_string().contains("Bfgs.x0"), "{at_nan}");
    }

    #[test]
    fn refuses_bad_settings() {
        let f = Rosenbrock(2);
        let cases = [
            (
                BfgsSettings {
                    max_iterations: 0,
                    ..BfgsSettings::default()
                },
                "Bfgs.max_iterations",
            ),
            (settings(f64::NAN), "Bfgs.gradient_tolerance"),
            (
                BfgsSettings {
                    step_tolerance: -1.0,
                    ..BfgsSettings::default()
                },
                "Bfgs.step_tolerance",
            ),
        ];
        for (s, field) in cases {
            let e = bfgs(&f, &[0.0, 0.0], None, &s, false).unwrap_err();
            assert!(e.to_string().contains(field), "{e}");
        }
        let e = bfgs(&f, &[0.0], None, &settings(1e-6), false).unwrap_err();
        assert!(e.to_string().contains("Bfgs.x0"), "{e}");
        let e = bfgs(&f, &[0.0, f64::INFINITY], None, &settings(1e-6), false).unwrap_err();
        assert!(e.to_string().contains("Bfgs.x0[1]"), "{e}");
    }
}
