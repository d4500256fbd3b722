//! The step of one iteration of the [`polish`](crate::planning::solvers::polish): modified Newton on the null
//! space of the terminal rows, the quadratic program with the linearised limits solved exactly as a least
//! distance program, and near the solution the Newton step on the working set of active limits.

use nalgebra::{DMatrix, DVector, Dyn, SymmetricEigen};

use crate::optim::nnls::least_distance;
use crate::planning::problem::limits::Constraint;
use crate::planning::solvers::sqp::{
    range_and_null_space, working_set, working_set_step, FirstOrder, ACTIVE,
};

/// The step of one iteration from a point where the terminal rows are `a`, the residual `c`, the gradient `g`
/// and the Lagrangian's Hessian `w`, with the limits' rows `constraints`, and the largest multiplier of its
/// least distance program (0 where none ran); `None` where there is none and the polish stops.
pub(crate) fn step(
    a: &DMatrix<f64>,
    c: &DVector<f64>,
    g: &DVector<f64>,
    w: &DMatrix<f64>,
    first: &FirstOrder<'_>,
    constraints: &[Constraint],
) -> Option<(DVector<f64>, f64)> {
    let (y, z) = range_and_null_space(a);
    let ay = (a * &y).lu();
    // Where the terminal condition's Jacobian is rank deficient (theta(T)'s gradient a combination of the
    // linear rows) there is no Newton step: the polish stops there, not converged, and the plan moves on.
    let range_step = |c: &DVector<f64>| ay.solve(&(-c)).map(|py| &y * py);
    let p_range = range_step(c)?;
    let newton = Newton::new(z, w, g);
    let mut p = newton.step(&p_range);
    let mut step_mu = 0.0_f64;
    if !constraints.is_empty() {
        (p, step_mu) = limited_step(&newton, &range_step, c, constraints)?;
    }
    // Near the solution the limits with positive multipliers are the active set: the Newton step with them
    // as equalities, on the true Hessian over their common null space, converges quadratically where the
    // least distance program's step, on a Hessian made convex over the larger null space of A alone, only
    // converges linearly. It is taken where that Hessian is positive definite and the step keeps every
    // other linearised limit.
    // Each row of the working set at unit length: the step's bases come from the rows' Gram matrix, which
    // squares their spread of sizes, and an extreme beside a start on its bound has a row a millionth the
    // size of the terminal rows' (issue 25), whose direction it would leave to a part in 1e4.
    let working: Vec<Constraint> = working_set(&first.active, &first.mu)
        .into_iter()
        .map(unit_row)
        .collect();
    let working: Vec<&Constraint> = working.iter().collect();
    if !working.is_empty() {
        if let Some(step) = working_set_step(a, c, w, g, &working) {
            if constraints
                .iter()
                .all(|r| r.row.dot(&step) <= r.margin + ACTIVE)
            {
                p = step;
            }
        }
    }
    Some((p, step_mu))
}

/// The constraint `r` with its row and its margin divided by the row's length: the same inequality.
fn unit_row(r: &Constraint) -> Constraint {
    let size = r.row.norm();
    if size == 0.0 {
        return r.clone();
    }
    Constraint {
        row: &r.row / size,
        rhs: r.rhs / size,
        margin: r.margin / size,
        turn: None,
        ..*r
    }
}

/// Modified Newton on the null space `z` of the terminal rows, for the Lagrangian's Hessian `w` and the
/// gradient `g`.
struct Newton<'a> {
    z: DMatrix<f64>,
    w: &'a DMatrix<f64>,
    g: &'a DVector<f64>,
    reduced: SymmetricEigen<f64, Dyn>,
    clamped: DVector<f64>,
}

impl<'a> Newton<'a> {
    fn new(z: DMatrix<f64>, w: &'a DMatrix<f64>, g: &'a DVector<f64>) -> Self {
        let zwz = z.transpose() * w * &z;
        // Modified Newton on the null space: the reduced Hessian's eigenvalues are floored at a small positive
        // value, so the step is a descent direction even away from a minimum.
        let reduced = SymmetricEigen::new((&zwz + zwz.transpose()) * 0.5);
        let floor = 1e-8 * reduced.eigenvalues.amax().max(1.0);
        let clamped = reduced.eigenvalues.map(|e| e.abs().max(floor));
        Self {
            z,
            w,
            g,
            reduced,
            clamped,
        }
    }

    /// The Newton step from the range step `p_range`.
    fn step(&self, p_range: &DVector<f64>) -> DVector<f64> {
        let rhs = -(self.z.transpose() * (self.g + self.w * p_range));
        let pz = &self.reduced.eigenvectors
            * DMatrix::from_diagonal(&self.clamped.map(|e| 1.0 / e))
            * self.reduced.eigenvectors.transpose()
            * rhs;
        p_range + &self.z * pz
    }
}

/// The step with the linearised limits `constraints` at a point whose terminal residual is `c`, and the
/// largest multiplier of its least distance program; `None` where even the shortened steps have none.
fn limited_step(
    newton: &Newton<'_>,
    range_step: &impl Fn(&DVector<f64>) -> Option<DVector<f64>>,
    c: &DVector<f64>,
    constraints: &[Constraint],
) -> Option<(DVector<f64>, f64)> {
    // The quadratic program with the linearised limits, exactly: with p = p_eq + Z R^-1 z, where
    // Z^T W Z = R^T R, it is the least distance program min |z| s.t. G Z R^-1 z <= margin - G p_eq.
    // Where even that has no solution the theta part of the terminal step is shortened until it does.
    let inverse_root = &newton.reduced.eigenvectors
        * DMatrix::from_diagonal(&newton.clamped.map(|e| 1.0 / e.sqrt()));
    let lift = &newton.z * &inverse_root;
    let rows = DMatrix::from_rows(
        &constraints
            .iter()
            .map(|r| r.row.transpose())
            .collect::<Vec<_>>(),
    );
    let margins = DVector::from_iterator(constraints.len(), constraints.iter().map(|r| r.margin));
    let e = &rows * &lift;
    let mut shortened = c.clone();
    let mut solved = None;
    for _ in 0..30 {
        let Some(p_range) = range_step(&shortened) else {
            break;
        };
        let p_eq = newton.step(&p_range);
        if let Some(ld) = least_distance(&e, &(&margins - &rows * &p_eq)) {
            solved = Some((p_eq + &lift * ld.z, ld.multipliers.amax()));
            break;
        }
        shortened[2] *= 0.5;
    }
    solved
}
