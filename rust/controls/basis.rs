//! The spline control basis (paper Sec. 3): each control is the natural cubic spline through knots `t_0..t_N`
//! with `u(t_0) = u(t_N) = 0` pinned and the `N - 1` interior values free.
//!
//! The spline is linear in its values, so `u(t) = sum_j lambda_j phi_j(t)` with fixed cardinal splines `phi_j`
//! (`phi_j(t_i) = delta_ij`). Precomputing their pieces turns building a control into a small matrix-vector
//! product, its energy into the exact quadratic form `lambda^T G lambda` with `G_jk = integral phi_j phi_k`, and
//! its integral into the linear form `w^T lambda` with `w_j = integral phi_j`.

use nalgebra::{DMatrix, DVector};

use crate::controls::spline::{
    piece_integral, piece_product_integral, piece_value, validate_knots, Piece, Spline,
};
use crate::error::{HoprsError, Result};

/// The cardinal natural splines on a set of knots, with their Gram matrix and integrals.
#[derive(Debug, Clone)]
pub struct SplineBasis {
    knots: Vec<f64>,
    /// `N - 1`, the free values per control.
    len: usize,
    /// `by_interval[i * len + j]`: the piece of `phi_j` on interval `i`, contiguous per interval so that
    /// building one interval's control reads one run of memory.
    by_interval: Vec<Piece>,
    gram: DMatrix<f64>,
    weights: DVector<f64>,
}

impl SplineBasis {
    /// The basis on `intervals` equal intervals of `[0, duration]` (`t_i = i T / N`).
    pub fn uniform(duration: f64, intervals: usize) -> Result<Self> {
        if intervals < 2 {
            return Err(HoprsError::invalid(
                "Problem.intervals",
                "an integer >= 2",
                intervals,
            ));
        }
        let knots: Vec<f64> = (0..=intervals)
            .map(|i| duration * i as f64 / intervals as f64)
            .collect();
        Self::new(&knots)
    }

    /// The basis on the given knots (at least three, so that one value is free).
    pub fn new(knots: &[f64]) -> Result<Self> {
        validate_knots(knots)?;
        let n = knots.len() - 1;
        if n < 2 {
            return Err(HoprsError::invalid(
                "knots",
                "at least 3 knots",
                knots.len(),
            ));
        }
        let mut values = vec![0.0; n + 1];
        let mut cardinal = Vec::with_capacity(n - 1);
        for j in 1..n {
            values[j] = 1.0;
            cardinal.push(Spline::natural(knots, &values)?.pieces().to_vec());
            values[j] = 0.0;
        }
        let widths: Vec<f64> = knots.windows(2).map(|w| w[1] - w[0]).collect();
        let gram = DMatrix::from_fn(n - 1, n - 1, |j, k| {
            (0..n)
                .map(|i| piece_product_integral(&cardinal[j][i], &cardinal[k][i], widths[i]))
                .sum()
        });
        let weights = DVector::from_fn(n - 1, |j, _| {
            (0..n)
                .map(|i| piece_integral(&cardinal[j][i], widths[i]))
                .sum()
        });
        Ok(Self {
            knots: knots.to_vec(),
            len: n - 1,
            by_interval: (0..n)
                .flat_map(|i| cardinal.iter().map(move |phi| phi[i]))
                .collect(),
            gram,
            weights,
        })
    }

    /// Free values per control, `N - 1`.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always false: a basis has at least one function.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The knots `t_0..t_N`.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// `G_jk = integral phi_j phi_k`: the energy of one control is `lambda^T G lambda` (Eq. 6's first term).
    pub fn gram(&self) -> &DMatrix<f64> {
        &self.gram
    }

    /// `w_j = integral phi_j`: the net change of the integrated state is `w^T lambda`.
    pub fn weights(&self) -> &DVector<f64> {
        &self.weights
    }

    /// The piece on `interval` of the control with interior values `values`.
    #[inline]
    pub fn piece(&self, values: &[f64], interval: usize) -> Piece {
        let mut p = [0.0; 4];
        let row = &self.by_interval[interval * self.len..(interval + 1) * self.len];
        for (v, c) in values.iter().zip(row) {
            p[0] += v * c[0];
            p[1] += v * c[1];
            p[2] += v * c[2];
            p[3] += v * c[3];
        }
        p
    }

    /// The piece of `phi_j` on `interval`.
    #[inline]
    pub fn cardinal_piece(&self, j: usize, interval: usize) -> &Piece {
        &self.by_interval[interval * self.len + j]
    }

    /// `phi_j(t)` for every `j`, written into `out`; `t` outside `[t_0, t_N]` extrapolates the end pieces.
    pub fn values_at(&self, t: f64, out: &mut [f64]) {
        let n = self.knots.len() - 1;
        let i = self.knots[1..n].partition_point(|&k| k <= t);
        let s = t - self.knots[i];
        for (j, o) in out.iter_mut().enumerate() {
            *o = piece_value(self.cardinal_piece(j, i), s);
        }
    }

    /// The control with interior values `values` as a [`Spline`].
    pub fn spline(&self, values: &[f64]) -> Spline {
        let mut all = Vec::with_capacity(self.knots.len());
        all.push(0.0);
        all.extend_from_slice(values);
        all.push(0.0);
        Spline::natural(&self.knots, &all)
            .expect("knots were validated and values are those of a finite lambda")
    }

    /// `lambda^T G lambda` for one control.
    #[inline]
    pub fn energy(&self, values: &[f64]) -> f64 {
        let mut total = 0.0;
        for (j, vj) in values.iter().enumerate() {
            let row: f64 = values
                .iter()
                .enumerate()
                .map(|(k, vk)| self.gram[(j, k)] * vk)
                .sum();
            total += vj * row;
        }
        total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_reproduces_the_fitted_spline() {
        let basis = SplineBasis::new(&[0.0, 0.5, 1.5, 2.0, 3.0]).unwrap();
        let values = [0.3, -1.2, 0.8];
        let spline = basis.spline(&values);
        for (i, p) in spline.pieces().iter().enumerate() {
            let q = basis.piece(&values, i);
            for c in 0..4 {
                assert!((p[c] - q[c]).abs() < 1e-13);
            }
        }
        assert!((basis.energy(&values) - spline.integral_of_square()).abs() < 1e-13);
        let integral: f64 = basis
            .weights()
            .iter()
            .zip(&values)
            .map(|(w, v)| w * v)
            .sum();
        assert!((integral - spline.integral()).abs() < 1e-14);
    }

    #[test]
    fn gram_is_symmetric_positive_definite() {
        let basis = SplineBasis::uniform(5.0, 7).unwrap();
        let g = basis.gram();
        assert!((g - g.transpose()).amax() < 1e-15);
        assert!(g.clone().cholesky().is_some());
    }
}
