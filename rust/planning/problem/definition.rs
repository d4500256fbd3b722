//! The planning problem (paper Secs. 3 and 5): the robot, the horizon, the boundary configurations, the
//! penalty, the integrator and the control basis, with their validation.

use nalgebra::{Vector2, Vector3};

use crate::controls::basis::SplineBasis;
use crate::controls::fourier::FourierBasis;
use crate::controls::{BasisKind, Controls};
use crate::dynamics::model::Robot;
use crate::dynamics::ode::Accuracy;
use crate::error::{finite_slice, positive, HoprsError, Result};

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
    /// `(u1(0), u2(0))`: the controls' first knot values, where the motors are when the plan starts (zero
    /// for a plan from rest; a replan from mid-flight goes on from the current control).
    pub start_controls: Vector2<f64>,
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
            start_controls: Vector2::zeros(),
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

/// Most RK4 steps of one integration.
pub const MAX_STEPS: usize = 10_000_000;

/// Largest magnitude of a start or target component.
pub const MAX_TARGET: f64 = 1e6;

/// Most knot intervals a problem may have; the spline build is `O(N^2)` per evaluation.
pub const MAX_INTERVALS: usize = 1000;

impl Problem {
    /// Refuses a start or target whose leg angle or extension is outside the robot's limits: no motion
    /// within them begins or ends there.
    fn check_within_limits(&self) -> Result<()> {
        let limits = &self.robot.limits;
        for (name, q) in [
            ("Problem.start", &self.start),
            ("Problem.target", &self.target),
        ] {
            for (i, limit, range, unit) in
                [(0, "hip", limits.hip, "rad"), (1, "leg", limits.leg, "m")]
            {
                if let Some((low, high)) = range {
                    if !(low..=high).contains(&q[i]) {
                        return Err(HoprsError::invalid(
                            &format!("{name}[{i}]"),
                            &format!("within Robot.limits.{limit} = [{low}, {high}] {unit}"),
                            q[i],
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// Refuses first knot values that are not finite, above a speed limit, pointing out of a hip or leg
    /// bound the start sits on, or given to a Fourier basis (which has no knots).
    fn check_start_controls(&self) -> Result<()> {
        let name = "Problem.start_controls";
        finite_slice(name, self.start_controls.as_slice(), 2)?;
        if self.start_controls == Vector2::zeros() {
            return Ok(());
        }
        if let BasisKind::Fourier { .. } = self.basis {
            return Err(HoprsError::invalid(
                name,
                "(0, 0) for basis \"fourier\" (a Fourier series has no first knot value)",
                format!("{:?}", self.start_controls.as_slice()),
            ));
        }
        let limits = &self.robot.limits;
        for (k, position, unit) in [(0, limits.hip, "rad"), (1, limits.leg, "m")] {
            let u = self.start_controls[k];
            if let Some(max) = limits.speed.map(|s| [s.0, s.1][k]) {
                if u.abs() > max {
                    return Err(HoprsError::invalid(
                        &format!("{name}[{k}]"),
                        &format!("within Robot.limits.speed[{k}] = {max} {unit}/s in magnitude"),
                        u,
                    ));
                }
            }
            if let Some((low, high)) = position {
                let q = self.start[k];
                if (q >= high && u > 0.0) || (q <= low && u < 0.0) {
                    return Err(HoprsError::invalid(
                        &format!("{name}[{k}]"),
                        &format!(
                            "pointing into [{low}, {high}] {unit} from Problem.start[{k}] = {q} on its bound"
                        ),
                        u,
                    ));
                }
            }
        }
        Ok(())
    }

    /// Refuses a servo's command `r + tau u` (`Robot.limits.command_lead`) that starts outside its joint's
    /// range, or a target on a bound of a range a command must keep within: behind a first-order lag, whose
    /// output is a running average of its command, the joint reaches that bound only as `t -> infinity` (with
    /// `e = r - high` the joint's distance from it, the command `r + tau r' <= high` is `tau e' + e <= 0`,
    /// which from `e(T) = 0` back in time gives `e >= 0`: the joint stays on the bound). A lead of zero for
    /// that joint sends the plan itself.
    fn check_command_lead(&self) -> Result<()> {
        let limits = &self.robot.limits;
        let leads = limits.leads();
        for (k, (name, range, unit)) in [("hip", limits.hip, "rad"), ("leg", limits.leg, "m")]
            .into_iter()
            .enumerate()
        {
            let Some((low, high)) = range.filter(|_| leads[k] > 0.0) else {
                continue;
            };
            let target = self.target[k];
            if target <= low || target >= high {
                return Err(HoprsError::invalid(
                    &format!("Problem.target[{k}]"),
                    &format!(
                        "inside Robot.limits.{name} = [{low}, {high}] {unit}, not on a bound, for \
                         Robot.limits.command_lead[{k}] = {} s (a servo whose command keeps within the \
                         range reaches its bound only as t -> infinity; a lead of 0 sends the plan itself)",
                        leads[k]
                    ),
                    target,
                ));
            }
            let command = self.start[k] + leads[k] * self.start_controls[k];
            if !(low..=high).contains(&command) {
                return Err(HoprsError::invalid(
                    &format!("Problem.start_controls[{k}]"),
                    &format!(
                        "a servo command Problem.start[{k}] + Robot.limits.command_lead[{k}] * \
                         start_controls[{k}] within Robot.limits.{name} = [{low}, {high}] {unit}"
                    ),
                    self.start_controls[k],
                ));
            }
        }
        Ok(())
    }

    /// Checks every setting; called before any work starts.
    pub fn validate(&self) -> Result<()> {
        self.robot.validate()?;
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
            if let Some(i) = q.iter().position(|v| v.abs() > MAX_TARGET) {
                return Err(HoprsError::invalid(
                    &format!("{name}[{i}]"),
                    "in [-1e6, 1e6]",
                    q[i],
                ));
            }
        }
        self.robot.limits.validate()?;
        self.check_within_limits()?;
        self.check_start_controls()?;
        self.check_command_lead()?;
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

    /// The control basis of a validated problem: its splines (from the first knot values) or its Fourier
    /// series (with the knot intervals as the integrator's breakpoints).
    pub fn controls(&self) -> Result<Controls> {
        Ok(match self.basis {
            BasisKind::Spline => Controls::Spline(
                SplineBasis::uniform(self.duration, self.intervals)?
                    .with_start(self.start_controls.into()),
            ),
            BasisKind::Fourier { harmonics } => Controls::Fourier {
                basis: FourierBasis::new(self.duration, harmonics)?,
                breakpoints: (0..=self.intervals)
                    .map(|i| self.duration * i as f64 / self.intervals as f64)
                    .collect(),
            },
        })
    }
}
