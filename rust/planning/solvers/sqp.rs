//! What the two SQPs share, the polish ([`polish`](crate::planning::solvers::polish)) and the extremes of
//! `theta(T)` ([`extreme`](crate::planning::solvers::extreme)): the first-order conditions at a point and their
//! multipliers, the range and null spaces of the terminal rows, and the Newton step on a working set.

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use crate::optim::nnls::nnls;
use crate::planning::problem::limits::Constraint;

/// A limit counts as active at a margin this small; the iterates reach the bound to rounding.
pub(crate) const ACTIVE: f64 = 1e-9;

/// The multipliers at a point: `nu` free and `mu >= 0` on the active limits `rows`, minimising
/// `|g + A^T nu + G^T mu|`: non-negative least squares on the null space of `A`, then `nu` by least squares.
pub(crate) fn multipliers(
    a: &DMatrix<f64>,
    g: &DVector<f64>,
    rows: &[&Constraint],
) -> (DVector<f64>, DVector<f64>) {
    if rows.is_empty() {
        return (least_squares_multipliers(a, g), DVector::zeros(0));
    }
    let d = g.len();
    let normal = (a * a.transpose()).lu();
    let project = |v: &DVector<f64>| -> DVector<f64> {
        v - a.transpose()
            * normal
                .solve(&(a * v))
                .unwrap_or_else(|| DVector::zeros(a.nrows()))
    };
    let mut m = DMatrix::zeros(d, rows.len());
    for (k, r) in rows.iter().enumerate() {
        m.set_column(k, &project(&r.row));
    }
    let mu = nnls(&m, &(-project(g)));
    let mut pulled = g.clone();
    for (k, r) in rows.iter().enumerate() {
        pulled += &r.row * mu[k];
    }
    (least_squares_multipliers(a, &pulled), mu)
}

/// The first-order conditions at a point, as both SQPs (the polish and
/// [`extreme`](crate::planning::solvers::extreme::extreme)) check them.
pub(crate) struct FirstOrder<'a> {
    /// The largest amount by which a limit is broken (`0` where all hold).
    pub worst: f64,
    /// The limits at their bounds (margin within [`ACTIVE`]).
    pub active: Vec<&'a Constraint>,
    /// The multipliers of the terminal rows `A`.
    pub nu: DVector<f64>,
    /// The multipliers `mu >= 0` of `active`.
    pub mu: DVector<f64>,
    /// `g + A^T nu + sum_k mu_k row_k`.
    pub stationarity: DVector<f64>,
}

/// [`FirstOrder`] for the gradient `g`, the terminal rows `a` and the limits' `constraints` at a point.
pub(crate) fn first_order<'a>(
    a: &DMatrix<f64>,
    g: &DVector<f64>,
    constraints: &'a [Constraint],
) -> FirstOrder<'a> {
    let worst = constraints.iter().fold(0.0_f64, |w, r| w.max(-r.margin));
    let active: Vec<&Constraint> = constraints.iter().filter(|r| r.margin <= ACTIVE).collect();
    let (nu, mu) = multipliers(a, g, &active);
    let mut stationarity = g + a.transpose() * &nu;
    for (k, r) in active.iter().enumerate() {
        stationarity += &r.row * mu[k];
    }
    FirstOrder {
        worst,
        active,
        nu,
        mu,
        stationarity,
    }
}

/// `nu` minimising `|g + A^T nu|`.
fn least_squares_multipliers(a: &DMatrix<f64>, g: &DVector<f64>) -> DVector<f64> {
    let normal = a * a.transpose();
    normal
        .lu()
        .solve(&(-(a * g)))
        .unwrap_or_else(|| DVector::zeros(a.nrows()))
}

/// Orthonormal bases of the row space and the null space of `rows` (full row rank), from the eigenvectors of
/// `rows^T rows`: the first `rows.nrows()` by eigenvalue span the row space, the rest the null space.
pub(crate) fn range_and_null_space(rows: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
    let eigen = SymmetricEigen::new(rows.transpose() * rows);
    let d = rows.ncols();
    let mut order: Vec<usize> = (0..d).collect();
    order.sort_by(|&i, &j| eigen.eigenvalues[j].total_cmp(&eigen.eigenvalues[i]));
    let columns = |range: &[usize]| {
        DMatrix::from_columns(
            &range
                .iter()
                .map(|&i| eigen.eigenvectors.column(i))
                .collect::<Vec<_>>(),
        )
    };
    let m = rows.nrows();
    (columns(&order[..m]), columns(&order[m..]))
}

/// The limits of `active` whose multipliers in `mu` are positive: the working set of the Newton step.
pub(crate) fn working_set<'a>(active: &[&'a Constraint], mu: &DVector<f64>) -> Vec<&'a Constraint> {
    active
        .iter()
        .zip(mu.iter())
        .filter(|(_, &m)| m > 0.0)
        .map(|(r, _)| *r)
        .collect()
}

/// The Newton step of `min g^T p + p^T W p / 2` subject to `A p = -c` and `row . p = margin` for every
/// constraint in `working`, or `None` where those rows are dependent or `W` is not positive definite on
/// their null space.
pub(crate) fn working_set_step(
    a: &DMatrix<f64>,
    c: &DVector<f64>,
    w: &DMatrix<f64>,
    g: &DVector<f64>,
    working: &[&Constraint],
) -> Option<DVector<f64>> {
    let d = g.len();
    let m = a.nrows() + working.len();
    if m >= d {
        return None;
    }
    let mut rows = DMatrix::zeros(m, d);
    let mut rhs = DVector::zeros(m);
    rows.view_mut((0, 0), (a.nrows(), d)).copy_from(a);
    rhs.rows_mut(0, a.nrows()).copy_from(&(-c));
    for (k, r) in working.iter().enumerate() {
        rows.set_row(a.nrows() + k, &r.row.transpose());
        rhs[a.nrows() + k] = r.margin;
    }
    let (y, z) = range_and_null_space(&rows);
    let ry = &rows * &y;
    let singular = ry.clone().svd(false, false).singular_values;
    if singular.min() <= 1e-10 * singular.max() {
        return None;
    }
    let p_range = &y * ry.lu().solve(&rhs)?;
    let reduced = z.transpose() * w * &z;
    let cholesky = ((&reduced + reduced.transpose()) * 0.5).cholesky()?;
    let pz = cholesky.solve(&(-(z.transpose() * (g + w * &p_range))));
    Some(p_range + z * pz)
}
