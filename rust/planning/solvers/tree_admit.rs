//! The proof that a joint's limits leave it no motion to its target (SPEC, "Any planar tree"): each joint's
//! end, range, speed and acceleration bound involve its own knot values alone, so a joint is refused where
//! no knot values meet its end and its bounds at fixed sample times (a relaxation of the bounds at every
//! instant: where it has no solution, neither have they).

use nalgebra::{DMatrix, DVector};

use crate::controls::basis::SplineBasis;
use crate::error::{HoprsError, Result};
use crate::planning::problem::tree::{first_integral_at, integrals_at, TreeProblem};
use crate::planning::problem::tree_motors::{motor_row, motor_samples};
use crate::planning::problem::tree_ranges::Quantity;
use crate::planning::solvers::tree_program::program;

/// Sample times per knot interval of the rows.
const SAMPLES: usize = 16;

/// The rows `row . lambda_j <= bound` of joint `j`'s range, speed and acceleration bounds at the sample
/// times, both sides of each, and what they are in words.
fn joint_rows(
    problem: &TreeProblem,
    basis: &SplineBasis,
    j: usize,
) -> (Vec<(Vec<f64>, f64)>, Vec<String>) {
    let (rate, knots) = (problem.start_rate(j), basis.knots());
    let mut rows = Vec::new();
    let mut both = |row: Vec<f64>, offset: f64, (low, high): (f64, f64)| {
        rows.push((row.iter().map(|v| -v).collect(), offset - low));
        rows.push((row, high - offset));
    };
    let mut named = Vec::new();
    if let Some(range) = problem.ranges[j] {
        named.push(format!("range [{}, {}]", range.0, range.1));
        for (i, s) in motor_samples(basis, Quantity::Speed, SAMPLES) {
            let t = knots[i] + s;
            let offset = problem.start[j] + rate * first_integral_at(basis, t);
            both(integrals_at(basis, t), offset, range);
        }
    }
    for (joint, quantity, bound) in problem.motors() {
        if joint != j {
            continue;
        }
        named.push(match quantity {
            Quantity::Speed => format!("speed bound speeds[{j}] = {bound}"),
            _ => format!("acceleration bound accelerations[{j}] = {bound}"),
        });
        for (i, s) in motor_samples(basis, quantity, SAMPLES) {
            let (row, first) = motor_row(basis, quantity, i, s);
            both(row, rate * first, (-bound, bound));
        }
    }
    (rows, named)
}

/// `Ok` where every joint with a speed or acceleration bound has knot values that meet its end and its
/// bounds at the sample times; [`HoprsError::Infeasible`] naming the first joint that has none.
pub fn joints_admit(problem: &TreeProblem) -> Result<()> {
    let basis = problem.basis()?;
    let n = basis.len();
    let (ends, b) = problem.end_rows(&basis);
    let metric = basis.gram() * 2.0;
    for j in 0..problem.tree.joints() {
        if problem.speeds[j].is_none() && problem.accelerations[j].is_none() {
            continue;
        }
        let (rows, named) = joint_rows(problem, &basis, j);
        let e = DMatrix::from_fn(rows.len(), n, |r, m| rows[r].0[m]);
        let f = DVector::from_fn(rows.len(), |r, _| rows[r].1);
        let end = ends.view((j, j * n), (1, n)).into_owned();
        let residual = DVector::from_element(1, -b[j]);
        if program(
            &metric,
            &metric,
            &DVector::zeros(n),
            (&end, &residual),
            (&e, &f),
        )
        .is_none()
        {
            return Err(HoprsError::Infeasible(format!(
                "joint {j} cannot move from {} to its target {} in {} s within its {}: no motion of its \
                 spline meets them at {SAMPLES} times per knot interval",
                problem.start[j],
                problem.target[j],
                problem.duration,
                named.join(", ")
            )));
        }
    }
    Ok(())
}
