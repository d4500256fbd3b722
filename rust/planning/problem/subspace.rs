//! The exact linear part of the terminal condition (SPEC "Structure worth exploiting").
//!
//! `psi(T) - psi_0 = w^T lambda_1` and `l(T) - l_0 = w^T lambda_2` are linear in the knot values, and for
//! spline controls RK4 reproduces them exactly (on `psi' = u1` it is Simpson's rule, exact for the cubic
//! pieces). For a Fourier basis they hold for the exact integrals, and RK4 meets them to its own accuracy. The affine set
//! `{lambda : both hold}` is `lambda_p + Z y` with `lambda_p` its point nearest the origin and `Z` an
//! orthonormal basis of the null space, so a swarm over `y` (`D - 2` dimensions) meets them by construction and
//! only `theta(T)` is left to the penalty.

use std::cell::RefCell;

use nalgebra::{DMatrix, DVector};

use crate::error::Result;
use crate::optim::Objective;
use crate::planning::problem::objective::Planner;

/// `lambda = origin + basis * y`, meeting the linear terminal conditions for every `y`.
#[derive(Debug, Clone)]
pub struct Subspace {
    origin: DVector<f64>,
    basis: DMatrix<f64>,
}

impl Subspace {
    /// The affine set of `planner`'s knot values that reach `psi_f` and `l_f` exactly.
    pub fn new(planner: &Planner) -> Result<Self> {
        let w = planner.basis().weights();
        let n = w.len();
        let problem = planner.problem();
        let mut change = problem.target - problem.start;
        // A first knot value moves the integral by a fixed amount.
        if let Some(b) = planner.basis().spline() {
            for c in 0..2 {
                if b.start(c) != 0.0 {
                    change[c] -= b.start_integral(c);
                }
            }
        }
        let norm2 = w.norm_squared();
        // A Householder reflector `I - 2 v v^T / v^T v` maps `w` to a multiple of `e_1`; its other columns
        // are an orthonormal basis of `w`'s orthogonal complement.
        let mut v = w.clone();
        v[0] += w[0].signum() * norm2.sqrt();
        let reflector = DMatrix::identity(n, n) - (&v * v.transpose()) * (2.0 / v.norm_squared());
        let complement = reflector.columns(1, n - 1).into_owned();
        let mut origin = DVector::zeros(2 * n);
        let mut basis = DMatrix::zeros(2 * n, 2 * (n - 1));
        for c in 0..2 {
            origin
                .rows_mut(c * n, n)
                .copy_from(&(w * (change[c] / norm2)));
            basis
                .view_mut((c * n, c * (n - 1)), (n, n - 1))
                .copy_from(&complement);
        }
        Ok(Self { origin, basis })
    }

    /// `lambda_p`, the point of the affine set nearest the origin.
    pub fn origin(&self) -> &DVector<f64> {
        &self.origin
    }

    /// `Z`, the orthonormal basis of its directions (`D x (D - 2)`).
    pub fn basis(&self) -> &DMatrix<f64> {
        &self.basis
    }

    /// `D - 2`, the length of `y`.
    pub fn dimension(&self) -> usize {
        self.basis.ncols()
    }

    /// `lambda = origin + Z y`, written into `lambda`.
    #[inline]
    pub fn lift_into(&self, y: &[f64], lambda: &mut [f64]) {
        lambda.copy_from_slice(self.origin.as_slice());
        // The basis is column-major: column k is a contiguous slice, walked far faster than a matrix iterator
        // (the lift took a fifth of a swarm's evaluation).
        let columns = self.basis.as_slice().chunks_exact(self.basis.nrows());
        for (&yk, column) in y.iter().zip(columns) {
            for (l, z) in lambda.iter_mut().zip(column) {
                *l += z * yk;
            }
        }
    }

    /// `lambda` for `y`.
    pub fn lift(&self, y: &[f64]) -> Vec<f64> {
        let mut lambda = vec![0.0; self.origin.len()];
        self.lift_into(y, &mut lambda);
        lambda
    }

    /// `Z^T g`: a gradient with respect to `lambda` as one with respect to `y` (the chain rule).
    pub fn pull_back(&self, g: &[f64], out: &mut [f64]) {
        for (k, o) in out.iter_mut().enumerate() {
            *o = self
                .basis
                .column(k)
                .iter()
                .zip(g)
                .map(|(z, gi)| z * gi)
                .sum();
        }
    }

    /// `f` of `lambda = origin + Z y`, lifted into this thread's buffer: an objective over the subspace
    /// allocates nothing per evaluation.
    pub fn with_lifted<R>(&self, y: &[f64], f: impl FnOnce(&[f64]) -> R) -> R {
        LAMBDA.with_borrow_mut(|lambda| {
            lambda.resize(self.origin.len(), 0.0);
            self.lift_into(y, lambda);
            f(lambda)
        })
    }

    /// The `y` whose `lambda` is nearest to `lambda` (an orthogonal projection).
    pub fn project(&self, lambda: &[f64]) -> Vec<f64> {
        let offset = DVector::from_column_slice(lambda) - &self.origin;
        (self.basis.transpose() * offset).as_slice().to_vec()
    }
}

/// Eq. 6 over the subspace: the cost of `lambda = origin + Z y`.
pub struct ReducedObjective<'a> {
    /// The full problem.
    pub planner: &'a Planner,
    /// The subspace searched.
    pub subspace: &'a Subspace,
}

thread_local! {
    /// Each worker thread's buffer for `lambda`, so that an evaluation allocates nothing.
    static LAMBDA: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
}

impl Objective for ReducedObjective<'_> {
    fn dimension(&self) -> usize {
        self.subspace.dimension()
    }

    fn cost(&self, y: &[f64]) -> f64 {
        self.subspace
            .with_lifted(y, |lambda| self.planner.cost(lambda))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::problem::definition::Problem;

    #[test]
    fn every_point_meets_the_linear_conditions() {
        let planner = Planner::new(Problem {
            intervals: 7,
            ..Problem::default()
        })
        .unwrap();
        let subspace = Subspace::new(&planner).unwrap();
        assert_eq!(subspace.dimension(), planner.dimension() - 2);
        let z = &subspace.basis;
        assert!((z.transpose() * z - DMatrix::identity(10, 10)).amax() < 1e-14);
        let target = planner.problem().target;
        for y in [
            vec![0.0; 10],
            (0..10).map(|k| 0.1 * f64::from(k) - 0.4).collect(),
        ] {
            let lambda = subspace.lift(&y);
            let q = planner.final_state(&lambda).unwrap();
            assert!(
                (q.x - target.x).abs() < 1e-14 && (q.y - target.y).abs() < 1e-14,
                "{q}"
            );
            let back = subspace.project(&lambda);
            assert!(back.iter().zip(&y).all(|(a, b)| (a - b).abs() < 1e-14));
        }
    }
}
