//! The planning problem prepared for evaluation (paper Sec. 3): a cost of the knot values `lambda` (Eq. 6),
//! `J(lambda) = integral_0^T |u|^2 dt + mu || q(T; lambda) - q_f ||^2`.

use nalgebra::{DMatrix, DVector, Vector2, Vector3};

use crate::controls::Controls;
use crate::dynamics::flight;
use crate::dynamics::model::BodyRate;
use crate::dynamics::ode::{self, Adaptive};
use crate::dynamics::ode::{steps_in, Accuracy};
use crate::error::{finite_slice, Result};
use crate::optim::Objective;
use crate::planning::problem::definition::Problem;
use crate::planning::problem::limits::{LimitSet, SampledLimits};

/// The planning problem prepared for evaluation: the problem and its control basis.
#[derive(Debug, Clone)]
pub struct Planner {
    problem: Problem,
    controls: Controls,
    /// The robot's body rate: Eq. 3 or the whole robot's momentum map.
    rate: BodyRate,
    /// The limits at sample times, added to Eq. 6 as a penalty for a search that should prefer motions
    /// within them; `None` for Eq. 6 itself.
    limit_penalty: Option<SampledLimits>,
}

impl Planner {
    /// Validates `problem` and precomputes its basis.
    pub fn new(problem: Problem) -> Result<Self> {
        problem.validate()?;
        let controls = problem.controls()?;
        Ok(Self {
            rate: problem.robot.rate_model(),
            problem,
            controls,
            limit_penalty: None,
        })
    }

    /// This planner with the robot's limits, sampled at `per_interval` times of every knot interval, added to
    /// its cost as `mu sum max(0, violation)^2`, the same weight as the terminal condition's. Only a search
    /// uses it: the polish enforces the limits exactly, and the paper's pure PSO keeps Eq. 6 as it is.
    #[must_use]
    pub fn with_limit_penalty(mut self, per_interval: usize) -> Self {
        self.limit_penalty = self.limit_set().map(|l| l.sampled(per_interval));
        self
    }

    /// The robot's limits as exact inequalities over this planner's knot values; `None` where none is set.
    pub fn limit_set(&self) -> Option<LimitSet> {
        LimitSet::new(&self.problem, &self.controls)
    }

    /// The search's penalty on the sampled limits at `lambda` (0 without one), its gradient added into
    /// `gradient` when given.
    pub fn limit_penalty(&self, lambda: &[f64], gradient: Option<&mut [f64]>) -> f64 {
        self.limit_penalty
            .as_ref()
            .map_or(0.0, |p| p.penalty(lambda, self.problem.penalty, gradient))
    }

    /// The problem.
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// The robot's body rate `theta' = g(psi, l, u1, u2)`.
    pub fn body_rate(&self) -> &BodyRate {
        &self.rate
    }

    /// The control basis.
    pub fn basis(&self) -> &Controls {
        &self.controls
    }

    /// `D`: `2 (N - 1)` for splines, `2 (2 K + 1)` for Fourier series.
    pub fn dimension(&self) -> usize {
        2 * self.controls.len()
    }

    /// Refuses a `lambda` of the wrong length or with a non-finite entry.
    pub fn check_params(&self, lambda: &[f64]) -> Result<()> {
        finite_slice("params", lambda, self.dimension())
    }

    /// Splits `lambda` into the knot values of `u1` and `u2`.
    #[inline]
    pub fn split<'a>(&self, lambda: &'a [f64]) -> (&'a [f64], &'a [f64]) {
        lambda.split_at(self.controls.len())
    }

    /// The exact energy `integral_0^T |u|^2 dt` (Eq. 4).
    #[inline]
    pub fn energy(&self, lambda: &[f64]) -> f64 {
        let (u1, u2) = self.split(lambda);
        self.controls.energy(0, u1) + self.controls.energy(1, u2)
    }

    /// The energy's linear term `2 g_0 . lambda` where a control starts at a first knot value `s`: the
    /// vector `2 s_k g_0` in each control's half, `None` where both start at zero.
    pub fn energy_linear(&self) -> Option<DVector<f64>> {
        let b = self.controls.spline()?;
        if b.start(0) == 0.0 && b.start(1) == 0.0 {
            return None;
        }
        let n = b.len();
        let mut out = DVector::zeros(2 * n);
        for k in 0..2 {
            out.rows_mut(k * n, n)
                .copy_from(&(b.first_gram() * (2.0 * b.start(k))));
        }
        Some(out)
    }

    /// The block-diagonal Hessian half `H` of the energy `lambda^T H lambda`.
    pub fn energy_matrix(&self) -> DMatrix<f64> {
        let g = self.controls.gram();
        let n = g.nrows();
        let mut h = DMatrix::zeros(2 * n, 2 * n);
        h.view_mut((0, 0), (n, n)).copy_from(g);
        h.view_mut((n, n), (n, n)).copy_from(g);
        h
    }

    /// Integrates Eq. 3 from `q_0` and returns `q(T)`, calling `observe(t, q, u)` at `t = 0` and after every
    /// RK4 step. Each knot interval is integrated with its own two cubic pieces, so no step crosses a knot
    /// (for a Fourier basis the intervals only split the steps).
    pub fn integrate(
        &self,
        lambda: &[f64],
        observe: &mut impl FnMut(f64, &Vector3<f64>, Vector2<f64>),
    ) -> Result<Vector3<f64>> {
        let (v1, v2) = self.split(lambda);
        let knots = self.controls.breakpoints();
        let rate = self.rate;
        let n = self.problem.intervals;
        let mut q = self.problem.start;
        observe(0.0, &q, self.controls.pair(v1, v2, 0).at(0.0));
        // The adaptive integrator carries its step from one interval to the next.
        let (mut adaptive, steps) = match self.problem.accuracy {
            Accuracy::Tolerance(tol) => (
                Some(Adaptive::new(tol, self.problem.duration / n as f64)),
                0,
            ),
            Accuracy::Steps(steps) => (None, steps),
        };
        for i in 0..n {
            let (t0, t1) = (knots[i], knots[i + 1]);
            let pair = self.controls.pair(v1, v2, i);
            let control = |t: f64| pair.at(t);
            let f = |t: f64, q: &Vector3<f64>| rate.velocity(q, &control(t));
            let mut step_observer = |t: f64, q: &Vector3<f64>| observe(t, q, control(t));
            q = match &mut adaptive {
                Some(rk) => rk.integrate(&f, t0, t1, q, &mut step_observer)?,
                None => ode::fixed(&f, t0, t1, q, steps_in(steps, n, i), &mut step_observer),
            };
        }
        Ok(q)
    }

    /// `q(T; lambda)`. Fixed-step RK4 takes the hot loop of [`crate::dynamics::flight`]; `psi` and `l` are then the
    /// exact integrals of the controls, as RK4 gives them up to rounding.
    #[inline]
    pub fn final_state(&self, lambda: &[f64]) -> Result<Vector3<f64>> {
        let (Accuracy::Steps(steps), Controls::Spline(basis)) =
            (self.problem.accuracy, &self.controls)
        else {
            return self.integrate(lambda, &mut |_, _, _| {});
        };
        let (v1, v2) = self.split(lambda);
        let start = self.problem.start;
        Ok(match &self.rate {
            BodyRate::Eq3(robot) => flight::final_state(robot, basis, v1, v2, start, steps),
            BodyRate::Built(map) => flight::final_state_built(map, basis, v1, v2, start, steps),
        })
    }

    /// Eq. 6 from an energy and a final state.
    #[inline]
    pub fn cost_from(&self, energy: f64, final_state: &Vector3<f64>) -> f64 {
        energy + self.problem.penalty * (final_state - self.problem.target).norm_squared()
    }
}

impl Objective for Planner {
    fn dimension(&self) -> usize {
        Planner::dimension(self)
    }

    /// Eq. 6; a failed or non-finite integration costs `+inf` so that it never wins a comparison.
    #[inline]
    fn cost(&self, lambda: &[f64]) -> f64 {
        self.final_state(lambda).map_or(f64::INFINITY, |q| {
            crate::optim::pso::rank(
                self.cost_from(self.energy(lambda), &q) + self.limit_penalty(lambda, None),
            )
        })
    }
}
