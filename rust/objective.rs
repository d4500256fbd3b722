//! The planning problem (paper Sec. 3) as a cost of the knot values `lambda` (Eq. 6):
//! `J(lambda) = integral_0^T |u|^2 dt + mu || q(T; lambda) - q_f ||^2`.

use nalgebra::{Vector2, Vector3};

use crate::basis::SplineBasis;
use crate::controls::{BasisKind, Controls};
use crate::error::{finite_slice, positive, HoprsError, Result};
use crate::flight;
use crate::fourier::FourierBasis;
use crate::model::Robot;
use crate::ode::{self, Adaptive};
use crate::pso::Objective;

/// How `q(T)` is integrated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Accuracy {
    /// Fixed-step RK4 with this many steps over `[0, T]`, split over the knot intervals as evenly as whole
    /// numbers allow (see [`steps_in`]).
    Steps(usize),
    /// Adaptive RK4 (step doubling) with this local error tolerance per step.
    Tolerance(f64),
}

/// A motion to plan: the robot, the horizon, the boundary configurations, the penalty and the integrator.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// The robot.
    pub robot: Robot,
    /// The horizon `T` in s.
    pub duration: f64,
    /// Number of equal knot intervals `N`; each control has `N - 1` free values.
    pub intervals: usize,
    /// `q_0 = (psi, l, theta)` at `t = 0`.
    pub start: Vector3<f64>,
    /// `q_f`, the configuration to reach at `t = T`.
    pub target: Vector3<f64>,
    /// The penalty factor `mu` of Eq. 6.
    pub penalty: f64,
    /// How the state equation is integrated.
    pub accuracy: Accuracy,
    /// The control parametrisation: the paper's splines or the traditional Fourier series.
    pub basis: BasisKind,
}

impl Default for Problem {
    /// The experiment of the paper's Sec. 5.
    fn default() -> Self {
        Self {
            robot: Robot::default(),
            duration: 5.0,
            intervals: 5,
            start: Vector3::zeros(),
            target: Vector3::new(
                -std::f64::consts::FRAC_PI_4,
                0.25,
                std::f64::consts::PI / 12.0,
            ),
            penalty: 1e6,
            accuracy: Accuracy::Steps(200),
            basis: BasisKind::Spline,
        }
    }
}

/// The RK4 steps of interval `i` of `n` when `steps` are split over them: `steps / n`, one more for the first
/// `steps % n` intervals, so that no step straddles a knot.
#[inline]
pub fn steps_in(steps: usize, n: usize, i: usize) -> usize {
    steps / n + usize::from(i < steps % n)
}

/// Most RK4 steps of one integration.
pub const MAX_STEPS: usize = 10_000_000;

/// Most knot intervals a problem may have; the spline build is `O(N^2)` per evaluation.
pub const MAX_INTERVALS: usize = 1000;

impl Problem {
    /// Checks every setting; called before any work starts.
    pub fn validate(&self) -> Result<()> {
        Robot::new(
            self.robot.body_inertia,
            self.robot.leg_mass,
            self.robot.upper_leg,
            self.robot.momentum,
        )?;
        positive("Problem.duration", self.duration)?;
        // Far outside these the basis's Gram matrix and weights over- or underflow.
        if !(1e-6..=1e6).contains(&self.duration) {
            return Err(HoprsError::invalid(
                "Problem.duration",
                "in [1e-6, 1e6] s",
                self.duration,
            ));
        }
        if !(2..=MAX_INTERVALS).contains(&self.intervals) {
            return Err(HoprsError::invalid(
                "Problem.intervals",
                &format!("an integer in [2, {MAX_INTERVALS}]"),
                self.intervals,
            ));
        }
        finite_slice("Problem.start", self.start.as_slice(), 3)?;
        finite_slice("Problem.target", self.target.as_slice(), 3)?;
        for (name, q) in [
            ("Problem.start", &self.start),
            ("Problem.target", &self.target),
        ] {
            if let Some(i) = q.iter().position(|v| v.abs() > 1e6) {
                return Err(HoprsError::invalid(
                    &format!("{name}[{i}]"),
                    "in [-1e6, 1e6]",
                    q[i],
                ));
            }
        }
        positive("Problem.penalty", self.penalty)?;
        match self.accuracy {
            Accuracy::Steps(steps) if steps < self.intervals || steps > MAX_STEPS => {
                Err(HoprsError::invalid(
                    "Problem.rk4_steps",
                    &format!(
                        "an integer in [intervals = {}, {MAX_STEPS}]",
                        self.intervals
                    ),
                    steps,
                ))
            }
            Accuracy::Tolerance(tol) if !(tol.is_finite() && (1e-15..=1.0).contains(&tol)) => Err(
                HoprsError::invalid("Problem.rk4_tolerance", "in [1e-15, 1]", tol),
            ),
            _ => Ok(()),
        }?;
        if let BasisKind::Fourier { harmonics } = self.basis {
            FourierBasis::new(self.duration, harmonics)?;
        }
        Ok(())
    }
}

/// A sampled motion: times, configurations and controls.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trajectory {
    /// Sample times, `0` to `T`.
    pub t: Vec<f64>,
    /// `q(t)` at each sample.
    pub q: Vec<Vector3<f64>>,
    /// `u(t)` at each sample.
    pub u: Vec<Vector2<f64>>,
}

/// The planning problem prepared for evaluation: the problem and its control basis.
#[derive(Debug, Clone)]
pub struct Planner {
    problem: Problem,
    controls: Controls,
}

impl Planner {
    /// Validates `problem` and precomputes its basis.
    pub fn new(problem: Problem) -> Result<Self> {
        problem.validate()?;
        let controls = match problem.basis {
            BasisKind::Spline => {
                Controls::Spline(SplineBasis::uniform(problem.duration, problem.intervals)?)
            }
            BasisKind::Fourier { harmonics } => Controls::Fourier {
                basis: FourierBasis::new(problem.duration, harmonics)?,
                breakpoints: (0..=problem.intervals)
                    .map(|i| problem.duration * i as f64 / problem.intervals as f64)
                    .collect(),
            },
        };
        Ok(Self { problem, controls })
    }

    /// The problem.
    pub fn problem(&self) -> &Problem {
        &self.problem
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
        self.controls.energy(u1) + self.controls.energy(u2)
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
        let robot = self.problem.robot;
        let n = self.problem.intervals;
        let mut q = self.problem.start;
        observe(0.0, &q, self.controls.pair(v1, v2, 0).at(0.0));
        let mut adaptive = match self.problem.accuracy {
            Accuracy::Tolerance(tol) => Some(Adaptive::new(tol, self.problem.duration / n as f64)),
            Accuracy::Steps(_) => None,
        };
        for i in 0..n {
            let (t0, t1) = (knots[i], knots[i + 1]);
            let pair = self.controls.pair(v1, v2, i);
            let control = |t: f64| pair.at(t);
            let f = |t: f64, q: &Vector3<f64>| robot.velocity(q, &control(t));
            let mut step_observer = |t: f64, q: &Vector3<f64>| observe(t, q, control(t));
            q = match (&mut adaptive, self.problem.accuracy) {
                (Some(rk), _) => rk.integrate(&f, t0, t1, q, &mut step_observer)?,
                (None, Accuracy::Steps(steps)) => {
                    let here = steps_in(steps, n, i);
                    ode::fixed(&f, t0, t1, q, here, &mut step_observer)
                }
                (None, Accuracy::Tolerance(_)) => {
                    unreachable!("the adaptive integrator exists for a tolerance")
                }
            };
        }
        Ok(q)
    }

    /// `q(T; lambda)`. Fixed-step RK4 takes the hot loop of [`crate::flight`]; `psi` and `l` are then the
    /// exact integrals of the controls, as RK4 gives them up to rounding.
    #[inline]
    pub fn final_state(&self, lambda: &[f64]) -> Result<Vector3<f64>> {
        let (Accuracy::Steps(steps), Controls::Spline(basis)) =
            (self.problem.accuracy, &self.controls)
        else {
            return self.integrate(lambda, &mut |_, _, _| {});
        };
        let (v1, v2) = self.split(lambda);
        Ok(flight::final_state(
            &self.problem.robot,
            basis,
            v1,
            v2,
            self.problem.start,
            steps,
        ))
    }

    /// Eq. 6 from an energy and a final state.
    #[inline]
    pub fn cost_from(&self, energy: f64, final_state: &Vector3<f64>) -> f64 {
        energy + self.problem.penalty * (final_state - self.problem.target).norm_squared()
    }

    /// The motion sampled at `samples` equally spaced times in `[0, T]`. `q` between RK4 steps is the cubic
    /// Hermite interpolant of the steps' states and slopes (the RK4 dense output, accurate to the step's
    /// order); the last sample is [`Planner::final_state`], which the hot loop computes equal to the dense
    /// output's end to rounding, so that a trajectory and a cost always agree on `q(T)`. `u` is the spline.
    pub fn trajectory(&self, lambda: &[f64], samples: usize) -> Result<Trajectory> {
        if samples < 2 {
            return Err(HoprsError::invalid("samples", "an integer >= 2", samples));
        }
        let robot = self.problem.robot;
        let mut grid: Vec<(f64, Vector3<f64>, Vector3<f64>)> = Vec::new();
        self.integrate(lambda, &mut |t, q, u| {
            grid.push((t, *q, robot.velocity(q, &u)));
        })?;
        let (v1, v2) = self.split(lambda);
        let breakpoints = self.controls.breakpoints();
        let duration = self.problem.duration;
        let mut out = Trajectory::default();
        let mut k = 0;
        for j in 0..samples {
            let t = if j + 1 == samples {
                duration
            } else {
                duration * j as f64 / (samples - 1) as f64
            };
            while k + 2 < grid.len() && grid[k + 1].0 <= t {
                k += 1;
            }
            let (ta, qa, fa) = grid[k];
            let (tb, qb, fb) = grid[k + 1];
            let h = tb - ta;
            let x = ((t - ta) / h).clamp(0.0, 1.0);
            let (x2, x3) = (x * x, x * x * x);
            let q = qa * (2.0 * x3 - 3.0 * x2 + 1.0)
                + fa * (h * (x3 - 2.0 * x2 + x))
                + qb * (3.0 * x2 - 2.0 * x3)
                + fb * (h * (x3 - x2));
            out.t.push(t);
            out.q.push(q);
            let i = breakpoints[1..breakpoints.len() - 1].partition_point(|&b| b <= t);
            out.u.push(self.controls.pair(v1, v2, i).at(t));
        }
        if let Some(last) = out.q.last_mut() {
            *last = self.final_state(lambda)?;
        }
        Ok(out)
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
            crate::pso::rank(self.cost_from(self.energy(lambda), &q))
        })
    }
}
