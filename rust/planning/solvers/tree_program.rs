//! One quadratic program of a tree's SQP (the polish and the reach of `theta(T)`): `min g^T d + d^T H d / 2`
//! subject to linear equalities, by the null-space method, and the joints' limit rows (ranges, speeds,
//! accelerations) as inequalities, as a least distance program ([`least_distance`]); and the least change of a
//! motion into the limits ([`restored`]).

use nalgebra::{DMatrix, DVector, Dyn, LU};

use crate::controls::basis::SplineBasis;
use crate::optim::nnls::least_distance;
use crate::planning::problem::tree::TreeProblem;
use crate::planning::problem::tree_ranges::{Quantity, RangeRow};

/// One quadratic program's solution: the step, the equalities' and the range rows' multipliers.
pub struct Step {
    /// The step.
    pub d: DVector<f64>,
    /// The equalities' multipliers.
    pub nu: DVector<f64>,
    /// The inequalities' multipliers (`>= 0`).
    pub mu: DVector<f64>,
}

/// The null space of `c`'s rows (`m x d`), `gram` their `c c^T`. Where they are independent (no eigenvalue of the small `c c^T`
/// within `1e-10` of the largest, the rank test of [`eigen_null_space`]), the last `d - m` columns of `Q` of
/// `c^T = Q R` by Householder reflections: an orthonormal complement of `c`'s rows at a small share of the
/// `d x d` eigen-decomposition's cost (which was a tenth of a cold plan); that decomposition where not.
fn null_space(c: &DMatrix<f64>, gram: &DMatrix<f64>) -> DMatrix<f64> {
    let (m, d) = c.shape();
    if m == 0 || m >= d {
        return eigen_null_space(c);
    }
    let small = gram.clone().symmetric_eigenvalues();
    if small.min() <= 1e-10 * small.amax().max(1e-300) {
        return eigen_null_space(c);
    }
    // Householder reflections `H_j = I - 2 v_j v_j^T` that take `c^T` to upper triangular: `Q = H_0 ... H_{m-1}`,
    // whose first `m` columns span `c`'s rows (independent) and whose last `d - m` their complement.
    let mut a = c.transpose();
    let mut reflections: Vec<DVector<f64>> = Vec::with_capacity(m);
    for j in 0..m {
        let mut v = DVector::zeros(d);
        v.rows_mut(j, d - j).copy_from(&a.view((j, j), (d - j, 1)));
        let norm = v.norm();
        v[j] += if v[j] >= 0.0 { norm } else { -norm };
        let length = v.norm();
        if length > 0.0 {
            v /= length;
        }
        for col in j..m {
            let along = 2.0 * v.dot(&a.column(col));
            a.column_mut(col).axpy(-along, &v, 1.0);
        }
        reflections.push(v);
    }
    let mut z = DMatrix::zeros(d, d - m);
    for (i, mut column) in z.column_iter_mut().enumerate() {
        column[m + i] = 1.0;
        for v in reflections.iter().rev() {
            let along = 2.0 * v.dot(&column);
            column.axpy(-along, v, 1.0);
        }
    }
    z
}

/// The null space of `c`'s rows (`c` of full row rank): the eigenvectors of `c^T c` of eigenvalue zero.
fn eigen_null_space(c: &DMatrix<f64>) -> DMatrix<f64> {
    let eigen = (c.transpose() * c).symmetric_eigen();
    let top = eigen.eigenvalues.amax().max(1e-300);
    let columns: Vec<DVector<f64>> = (0..c.ncols())
        .filter(|&i| eigen.eigenvalues[i] <= 1e-10 * top)
        .map(|i| eigen.eigenvectors.column(i).into_owned())
        .collect();
    if columns.is_empty() {
        // The rows fix every value: nothing is left free.
        return DMatrix::zeros(c.ncols(), 0);
    }
    DMatrix::from_columns(&columns)
}

/// `min g^T d + d^T H d / 2` subject to `C d = -c` and `E d <= f`, on `hessian` (or `fallback` where that is
/// not positive on `C`'s null space), or `None` where no step meets the rows.
pub fn program(
    hessian: &DMatrix<f64>,
    fallback: &DMatrix<f64>,
    gradient: &DVector<f64>,
    equalities: (&DMatrix<f64>, &DVector<f64>),
    inequalities: (&DMatrix<f64>, &DVector<f64>),
) -> Option<Step> {
    let (c, residual) = equalities;
    let rows = ProgramRows::new(c, inequalities)?;
    Program::new(&rows, hessian, fallback, gradient)?.solve(residual)
}

/// What the quadratic programs of [`program`] on the same rows share, whatever their Hessian and right side:
/// `C C^T`'s factors, `C`'s null space `z` and `E z`.
pub struct ProgramRows<'a> {
    c: &'a DMatrix<f64>,
    inequalities: (&'a DMatrix<f64>, &'a DVector<f64>),
    gram: LU<f64, Dyn, Dyn>,
    z: DMatrix<f64>,
    /// `z^T`, and `E z` (empty where `z` has no columns).
    zt: DMatrix<f64>,
    ez: DMatrix<f64>,
}

impl<'a> ProgramRows<'a> {
    /// The rows' factors, or `None` where `C C^T` is singular.
    pub fn new(
        c: &'a DMatrix<f64>,
        inequalities: (&'a DMatrix<f64>, &'a DVector<f64>),
    ) -> Option<Self> {
        let small = c * c.transpose();
        let z = null_space(c, &small);
        let gram = small.lu();
        if !gram.is_invertible() {
            return None;
        }
        let ez = if z.ncols() == 0 {
            DMatrix::zeros(0, 0)
        } else {
            inequalities.0 * &z
        };
        Some(Self {
            c,
            inequalities,
            gram,
            zt: z.transpose(),
            z,
            ez,
        })
    }
}

/// The quadratic program of [`program`] factored for any right side `-c` of its equalities: what depends on
/// the rows and the Hessian alone (besides [`ProgramRows`], the reduced Hessian's Cholesky factor and the
/// least distance program's rows) is computed once, so a caller that tries several right sides (a share of
/// the residual after another) pays for the factors once. Each solve is [`program`]'s arithmetic, to the bit.
pub struct Program<'a> {
    rows: &'a ProgramRows<'a>,
    gradient: &'a DVector<f64>,
    /// `hessian`, where the equalities fix the step.
    hessian: &'a DMatrix<f64>,
    /// `None` where the equalities fix the step.
    reduced: Option<Reduced<'a>>,
}

/// The program on `C`'s null space `z`: the Hessian `h` used (the caller's or its fallback), `map = L^-T` of
/// `z^T h z = L L^T`, and the least distance program's rows `E z L^-T`.
struct Reduced<'a> {
    h: &'a DMatrix<f64>,
    l: DMatrix<f64>,
    map: DMatrix<f64>,
    ez: DMatrix<f64>,
}

impl<'a> Program<'a> {
    /// The factors on `rows`, or `None` where neither Hessian is positive on `C`'s null space.
    pub fn new(
        rows: &'a ProgramRows<'a>,
        hessian: &'a DMatrix<f64>,
        fallback: &'a DMatrix<f64>,
        gradient: &'a DVector<f64>,
    ) -> Option<Self> {
        let (z, zt) = (&rows.z, &rows.zt);
        let reduced = if z.ncols() == 0 {
            None
        } else {
            let cholesky = |h: &DMatrix<f64>| (zt * h * z).cholesky();
            let (h, chol) = match cholesky(hessian) {
                Some(chol) => (hessian, chol),
                None => (fallback, cholesky(fallback)?),
            };
            let l = chol.l();
            let map = l
                .transpose()
                .solve_upper_triangular(&DMatrix::identity(z.ncols(), z.ncols()))?;
            let ez = &rows.ez * &map;
            Some(Reduced { h, l, map, ez })
        };
        Some(Self {
            rows,
            gradient,
            hessian,
            reduced,
        })
    }

    /// The step where the equalities' right side is `-residual`, or `None` where no step meets the rows.
    pub fn solve(&self, residual: &DVector<f64>) -> Option<Step> {
        let (c, gradient, gram) = (self.rows.c, self.gradient, &self.rows.gram);
        let (e, f) = self.rows.inequalities;
        let particular = c.transpose() * gram.solve(&(-residual))?;
        let Some(reduced) = &self.reduced else {
            // The equalities fix the step: it is the program's solution where it meets the inequalities.
            if (e * &particular - f)
                .iter()
                .any(|&v| v > 1e-12 * (1.0 + f.amax()))
            {
                return None;
            }
            let stationary = gradient + self.hessian * &particular;
            let nu = gram.solve(&(-(c * stationary)))?;
            return Some(Step {
                d: particular,
                nu,
                mu: DVector::zeros(e.nrows()),
            });
        };
        let Reduced { h, l, map, ez } = reduced;
        let (z, zt) = (&self.rows.z, &self.rows.zt);
        let q = zt * (gradient + *h * &particular);
        // With y = L^-T (x - L^-1 q) the program in x is a least distance one.
        let l_inv_q = l.solve_lower_triangular(&q)?;
        let ldp = least_distance(ez, &(f - e * &particular + ez * &l_inv_q))?;
        let d = &particular + z * (map * (&ldp.z - &l_inv_q));
        // The equalities' multipliers from the Lagrangian's stationarity, by least squares.
        let stationary = gradient + *h * &d + e.transpose() * &ldp.multipliers;
        let nu = gram.solve(&(-(c * stationary)))?;
        Some(Step {
            d,
            nu,
            mu: ldp.multipliers,
        })
    }
}

/// `x` moved within every limit by the least change in the energy's `metric` that keeps the end rows `ends`
/// (at most `rounds` programs on the rows at each point reached, [`TreeProblem::limit_rows`] with `samples` per
/// interval: the rows at the extremes move), or `None` where no motion meets the rows from there or `rounds`
/// do not bring the breach within `held`.
pub fn restored(
    problem: &TreeProblem,
    basis: &SplineBasis,
    (ends, metric): (&DMatrix<f64>, &DMatrix<f64>),
    mut x: DVector<f64>,
    (rounds, samples, held): (usize, usize, f64),
) -> Option<DVector<f64>> {
    let (d, n) = (problem.dimension(), basis.len());
    for _ in 0..rounds {
        if problem.breach(basis, x.as_slice()) <= held {
            return Some(x);
        }
        let rows = problem.limit_rows(basis, x.as_slice(), samples);
        let (e, f) = range_matrix(&rows, n, d);
        let keep = DVector::zeros(ends.nrows());
        let step = program(metric, metric, &DVector::zeros(d), (ends, &keep), (&e, &f))?;
        x += step.d;
    }
    (problem.breach(basis, x.as_slice()) <= held).then_some(x)
}

/// The range rows as `E d <= f`.
pub fn range_matrix(rows: &[RangeRow], n: usize, d: usize) -> (DMatrix<f64>, DVector<f64>) {
    let mut e = DMatrix::zeros(rows.len(), d);
    let mut f = DVector::zeros(rows.len());
    for (i, row) in rows.iter().enumerate() {
        for (m, v) in row.row.iter().enumerate() {
            e[(i, row.joint * n + m)] = row.sign * v;
        }
        f[i] = -row.breach;
    }
    (e, f)
}

/// A bound pressed at a moving extreme: `(joint, quantity, sign, time, multiplier)`.
pub type Pressed = (usize, Quantity, f64, f64, f64);

/// The bounds a program's solution presses at moving extremes (a positive multiplier), for [`carried`].
pub fn pressed(rows: &[RangeRow], mu: &DVector<f64>) -> Vec<Pressed> {
    rows.iter()
        .zip(mu.iter())
        .filter(|(row, &mu)| row.envelope.is_some() && mu > 0.0)
        .map(|(row, &mu)| (row.joint, row.quantity, row.sign, row.time, mu))
        .collect()
}

/// A bound's multiplier at a moving extreme, carried over from the last iteration's at the same joint's
/// same bound of the same quantity within `spacing` (the extreme moves with the step): the weight of its
/// envelope's curvature.
pub fn carried(rows: &[RangeRow], last: &[Pressed], spacing: f64) -> Vec<f64> {
    rows.iter()
        .map(|row| {
            last.iter()
                .filter(|&&(joint, quantity, sign, time, _)| {
                    row.envelope.is_some()
                        && joint == row.joint
                        && quantity == row.quantity
                        && sign.total_cmp(&row.sign).is_eq()
                        && (time - row.time).abs() < spacing
                })
                .map(|&(.., mu)| mu)
                .fold(0.0, f64::max)
        })
        .collect()
}

/// `sum_i mu_i w_i phi_i phi_i^T`, each in its joint's block.
pub fn envelope_hessian(rows: &[RangeRow], mu: &[f64], n: usize, d: usize) -> DMatrix<f64> {
    let mut h = DMatrix::zeros(d, d);
    for (row, &mu) in rows.iter().zip(mu) {
        let Some(envelope) = &row.envelope else {
            continue;
        };
        let block = row.joint * n;
        for p in 0..n {
            for q in 0..n {
                h[(block + p, block + q)] +=
                    mu * envelope.weight * envelope.phi[p] * envelope.phi[q];
            }
        }
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `m` rows of `d` values in `[-1, 1)` from a fixed pseudo-random sequence (independent, almost surely).
    fn rows(m: usize, d: usize) -> DMatrix<f64> {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        DMatrix::from_fn(m, d, |_, _| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        })
    }

    #[test]
    fn the_reflections_give_the_eigen_decompositions_null_space() {
        let c = rows(5, 16);
        let z = null_space(&c, &(&c * c.transpose()));
        assert_eq!(z.shape(), (16, 11));
        // Orthonormal, orthogonal to every row, and the same space (the same projector) as the eigenvectors'.
        assert!((z.transpose() * &z - DMatrix::identity(11, 11)).amax() < 1e-14);
        assert!((&c * &z).amax() < 1e-13 * c.amax());
        let eigen = eigen_null_space(&c);
        assert!((&z * z.transpose() - &eigen * eigen.transpose()).amax() < 1e-12);
    }

    #[test]
    fn dependent_rows_leave_the_eigen_decompositions_null_space() {
        let mut c = rows(4, 9);
        let sum = c.row(0) + c.row(1);
        c.row_mut(3).copy_from(&sum);
        let z = null_space(&c, &(&c * c.transpose()));
        assert_eq!(z.ncols(), 6, "rank 3 of 9 columns");
        assert!((&c * &z).amax() < 1e-12 * c.amax());
    }
}
