//! A motion to plan for a planar tree (SPEC, "Any planar tree"): the tree, the flight, the start and the
//! target of every joint and of `theta`, the joints' ranges; and the problem's exact linear parts.
//!
//! With `u_j(t) = sum_m lambda_jm phi_m(t)` (the paper's cardinal splines, zero at both ends), joint `j`'s
//! position is `r_j(t) = r_j0 + sum_m lambda_jm Phi_m(t)`, `Phi_m(t) = integral_0^t phi_m`: its end `r_j(T)` is
//! the linear form `w^T lambda_j` (the end rows) and a range `low <= r_j(t) <= high` is a pair of linear
//! inequalities at each instant, held at every instant where they hold at the extremes of each piece (the
//! zeros of the cubic `u_j`) and at the knots. The energy is `sum_j lambda_j^T G lambda_j`.
//!
//! A motion from mid-flight starts at the joints' rates `s_j = u_j(t_0)` (`start_controls`), each control
//! affine in its knot values, `u_j = s_j phi_0 + sum_m lambda_jm phi_m` ([`SplineBasis`]): the end rows' right
//! side loses `s_j integral phi_0`, the positions gain `s_j Phi_0(t)`, and the energy gains the linear term
//! `2 s_j g_0^T lambda_j` and a constant. With every `s_j = 0` each is computed exactly as without them.
//!
//! A joint's speed `u_j(t)` and acceleration `du_j/dt` are linear in its knot values too: a bound on either is
//! a pair of linear inequalities at each instant ([`crate::planning::problem::tree_motors`]).

use nalgebra::{DMatrix, DVector};

use crate::controls::basis::SplineBasis;
use crate::controls::spline::piece_integral;
use crate::dynamics::tree::flight::TreeControls;
use crate::dynamics::tree::PlanarTree;
use crate::error::{finite, finite_slice, positive, HoprsError, Result};

/// A planar tree's motion to plan.
#[derive(Debug, Clone)]
pub struct TreeProblem {
    /// The tree.
    pub tree: PlanarTree,
    /// `T` in s.
    pub duration: f64,
    /// `N` equal knot intervals; each joint's rate has `N - 1` free values.
    pub intervals: usize,
    /// `(r_0, theta_0)`.
    pub start: Vec<f64>,
    /// `(r_f, theta_f)`.
    pub target: Vec<f64>,
    /// `u(t_0)`, one rate per joint (zeros: a motion from rest).
    pub start_controls: Vec<f64>,
    /// `L0` about the centre of mass, in kg m^2/s.
    pub momentum: f64,
    /// Per joint, its range `(low, high)` held at every instant, or `None`.
    pub ranges: Vec<Option<(f64, f64)>>,
    /// Per joint, its speed bound `s_j`: `|u_j(t)| <= s_j` at every instant, or `None`.
    pub speeds: Vec<Option<f64>>,
    /// Per joint, its acceleration bound `a_j`: `|du_j/dt| <= a_j` at every instant, or `None`.
    pub accelerations: Vec<Option<f64>>,
    /// RK4 steps of the flight.
    pub steps: usize,
}

impl TreeProblem {
    /// Checks the settings, naming the field and the allowed range.
    pub fn validate(&self) -> Result<()> {
        let k = self.tree.joints();
        positive("duration", self.duration)?;
        // Two intervals leave each joint one knot value, which its end fixes: nothing to plan.
        if !(3..=1000).contains(&self.intervals) {
            return Err(HoprsError::invalid(
                "intervals",
                "an integer in [3, 1000]",
                self.intervals,
            ));
        }
        finite_slice("start", &self.start, k + 1)?;
        finite_slice("target", &self.target, k + 1)?;
        finite_slice("start_controls", &self.start_controls, k)?;
        finite("momentum", self.momentum)?;
        if self.ranges.len() != k {
            return Err(HoprsError::Shape {
                field: "ranges".into(),
                expected: k,
                got: self.ranges.len(),
            });
        }
        for (j, range) in self.ranges.iter().enumerate() {
            let Some((low, high)) = *range else { continue };
            if !(low.is_finite() && high.is_finite() && low < high) {
                return Err(HoprsError::invalid(
                    &format!("ranges[{j}]"),
                    "finite (low, high) with low < high",
                    format!("({low}, {high})"),
                ));
            }
            for (what, value) in [("start", self.start[j]), ("target", self.target[j])] {
                if value < low || value > high {
                    return Err(HoprsError::Infeasible(format!(
                        "joint {j}'s {what} {value} is outside its range [{low}, {high}]"
                    )));
                }
            }
        }
        self.validate_motors()?;
        if self.steps == 0 || self.steps > 10_000_000 {
            return Err(HoprsError::invalid(
                "steps",
                "an integer in [1, 10000000]",
                self.steps,
            ));
        }
        Ok(())
    }

    /// Checks the speed and acceleration bounds: one entry per joint, each finite and `> 0`, and every joint's
    /// start rate within its speed bound (the control starts there: no motion from it holds the bound).
    fn validate_motors(&self) -> Result<()> {
        let k = self.tree.joints();
        for (field, bounds) in [
            ("speeds", &self.speeds),
            ("accelerations", &self.accelerations),
        ] {
            if bounds.len() != k {
                return Err(HoprsError::Shape {
                    field: field.into(),
                    expected: k,
                    got: bounds.len(),
                });
            }
            for (j, bound) in bounds.iter().enumerate() {
                if let Some(b) = *bound {
                    if !(b.is_finite() && b > 0.0) {
                        return Err(HoprsError::invalid(
                            &format!("{field}[{j}]"),
                            "finite and > 0",
                            b,
                        ));
                    }
                }
            }
        }
        for (j, speed) in self.speeds.iter().enumerate() {
            let rate = self.start_rate(j);
            if let Some(s) = *speed {
                if rate.abs() > s {
                    return Err(HoprsError::Infeasible(format!(
                        "start_controls[{j}] = {rate} is beyond joint {j}'s speed bound speeds[{j}] = {s}: \
                         the motion starts there"
                    )));
                }
            }
        }
        Ok(())
    }

    /// True where any joint has a range, a speed or an acceleration bound.
    pub fn limited(&self) -> bool {
        self.ranges.iter().any(Option::is_some)
            || self.speeds.iter().any(Option::is_some)
            || self.accelerations.iter().any(Option::is_some)
    }

    /// The controls' spline basis.
    pub fn basis(&self) -> Result<SplineBasis> {
        SplineBasis::uniform(self.duration, self.intervals)
    }

    /// The flight of `values` from the start.
    pub fn controls<'a>(&'a self, basis: &'a SplineBasis, values: &'a [f64]) -> TreeControls<'a> {
        TreeControls {
            tree: &self.tree,
            basis,
            values,
            start: &self.start,
            start_rates: &self.start_controls,
            momentum: self.momentum,
        }
    }

    /// `D = k (N - 1)`.
    pub fn dimension(&self) -> usize {
        self.tree.joints() * (self.intervals - 1)
    }

    /// The end rows `A lambda = b`: `r_j(T) - r_j0 = w^T lambda_j`, one per joint.
    pub fn end_rows(&self, basis: &SplineBasis) -> (DMatrix<f64>, DVector<f64>) {
        let (k, n) = (self.tree.joints(), basis.len());
        let mut a = DMatrix::zeros(k, k * n);
        for j in 0..k {
            for m in 0..n {
                a[(j, j * n + m)] = basis.weights()[m];
            }
        }
        let b = DVector::from_fn(k, |j, _| {
            self.target[j] - self.start[j] - self.start_rate(j) * basis.first_weight()
        });
        (a, b)
    }

    /// Joint `j`'s first knot value `u_j(t_0)`.
    pub fn start_rate(&self, j: usize) -> f64 {
        self.start_controls.get(j).copied().unwrap_or(0.0)
    }

    /// The energy's linear term `2 s_j g_0^T lambda_j` as a vector, `None` where every joint starts at rest.
    pub fn energy_linear(&self, basis: &SplineBasis) -> Option<DVector<f64>> {
        let (k, n) = (self.tree.joints(), basis.len());
        if (0..k).all(|j| self.start_rate(j) == 0.0) {
            return None;
        }
        let mut out = DVector::zeros(k * n);
        for j in 0..k {
            out.rows_mut(j * n, n)
                .copy_from(&(basis.first_gram() * (2.0 * self.start_rate(j))));
        }
        Some(out)
    }

    /// The energy's gradient at `x`: `2 G lambda_j` per joint, plus the linear term where there is one.
    pub fn energy_gradient(
        hessian: &DMatrix<f64>,
        linear: Option<&DVector<f64>>,
        x: &DVector<f64>,
    ) -> DVector<f64> {
        let g = hessian * x;
        match linear {
            Some(l) => g + l,
            None => g,
        }
    }

    /// The energy's Hessian `2 G` per joint, block diagonal.
    pub fn energy_hessian(&self, basis: &SplineBasis) -> DMatrix<f64> {
        let (k, n) = (self.tree.joints(), basis.len());
        let mut h = DMatrix::zeros(k * n, k * n);
        for j in 0..k {
            h.view_mut((j * n, j * n), (n, n))
                .copy_from(&(basis.gram() * 2.0));
        }
        h
    }

    /// The largest breach of a range, a speed or an acceleration bound at any instant (zero where every one
    /// holds): at the extremes of each joint's position, rate and rate's slope, where each is highest and
    /// lowest.
    pub fn breach(&self, basis: &SplineBasis, values: &[f64]) -> f64 {
        let mut worst = 0.0_f64;
        self.range_breaches(basis, values, |high, low| worst = worst.max(high).max(low));
        self.motor_breaches(basis, values, |high, low| worst = worst.max(high).max(low));
        worst
    }
}

/// `Phi_0(t) = integral_0^t phi_0`, `phi_0` the cardinal spline of `t_0`.
pub fn first_integral_at(basis: &SplineBasis, t: f64) -> f64 {
    let knots = basis.knots();
    let mut out = 0.0;
    for i in 0..knots.len() - 1 {
        if t <= knots[i] {
            break;
        }
        out += piece_integral(basis.first_piece(i), t.min(knots[i + 1]) - knots[i]);
    }
    out
}

/// `Phi_m(t) = integral_0^t phi_m` for every `m`.
pub fn integrals_at(basis: &SplineBasis, t: f64) -> Vec<f64> {
    let knots = basis.knots();
    let n = basis.len();
    let mut out = vec![0.0; n];
    for i in 0..knots.len() - 1 {
        if t <= knots[i] {
            break;
        }
        let span = (t.min(knots[i + 1])) - knots[i];
        for (m, o) in out.iter_mut().enumerate() {
            *o += piece_integral(basis.cardinal_piece(m, i), span);
        }
    }
    out
}
