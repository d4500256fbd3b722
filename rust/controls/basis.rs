//! The spline control basis (paper Sec. 3): each control is the natural cubic spline through knots `t_0..t_N`
//! with `u(t_0) = u(t_N) = 0` pinned and the `N - 1` interior values free.
//!
//! The spline is linear in its values, so `u(t) = sum_j lambda_j phi_j(t)` with fixed cardinal splines `phi_j`
//! (`phi_j(t_i) = delta_ij`). Precomputing their pieces turns building a control into a small matrix-vector
//! product, its energy into the exact quadratic form `lambda^T G lambda` with `G_jk = integral phi_j phi_k`, and
//! its integral into the linear form `w^T lambda` with `w_j = integral phi_j`.
//!
//! A plan from mid-flight starts where the motors are: the first knot value `u_k(t_0) = s_k` is given, not
//! zero, and the control is affine in `lambda`, `u = s phi_0 + sum_j lambda_j phi_j`, with `phi_0` the
//! natural cardinal spline of `t_0`. Its energy gains the linear term `2 s g_0^T lambda` and the constant
//! `s^2 integral phi_0^2` (`g_0j = integral phi_0 phi_j`), its integral the constant `s integral phi_0`. With
//! `s = 0` every quantity is computed exactly as without it.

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
    /// `first[i]`: the piece of `phi_0`, the cardinal spline of `t_0`, on interval `i`.
    first: Vec<Piece>,
    /// `integral phi_0 phi_j`.
    first_gram: DVector<f64>,
    /// `integral phi_0^2`.
    first_energy: f64,
    /// `integral phi_0`.
    first_weight: f64,
    /// The first knot values `s_k` of `u1` and `u2`.
    start: [f64; 2],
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
        values[0] = 1.0;
        let first = Spline::natural(knots, &values)?.pieces().to_vec();
        let first_gram = DVector::from_fn(n - 1, |j, _| {
            (0..n)
                .map(|i| piece_product_integral(&first[i], &cardinal[j][i], widths[i]))
                .sum()
        });
        let first_energy = (0..n)
            .map(|i| piece_product_integral(&first[i], &first[i], widths[i]))
            .sum();
        let first_weight = (0..n).map(|i| piece_integral(&first[i], widths[i])).sum();
        Ok(Self {
            knots: knots.to_vec(),
            len: n - 1,
            by_interval: (0..n)
                .flat_map(|i| cardinal.iter().map(move |phi| phi[i]))
                .collect(),
            gram,
            weights,
            first,
            first_gram,
            first_energy,
            first_weight,
            start: [0.0; 2],
        })
    }

    /// This basis with the first knot values `start = (u1(t_0), u2(t_0))` of the two controls.
    #[must_use]
    pub fn with_start(mut self, start: [f64; 2]) -> Self {
        self.start = start;
        self
    }

    /// The first knot value `u_k(t_0)` of control `k` (0 for `u1`, 1 for `u2`).
    #[inline]
    pub fn start(&self, k: usize) -> f64 {
        self.start[k]
    }

    /// The piece of `phi_0`, the cardinal spline of `t_0`, on `interval`.
    #[inline]
    pub fn first_piece(&self, interval: usize) -> &Piece {
        &self.first[interval]
    }

    /// `integral phi_0`: control `k`'s integral is `w^T lambda_k + s_k integral phi_0`.
    pub fn first_weight(&self) -> f64 {
        self.first_weight
    }

    /// `g_0j = integral phi_0 phi_j`: control `k`'s energy gains `2 s_k g_0^T lambda_k + s_k^2 integral phi_0^2`.
    pub fn first_gram(&self) -> &DVector<f64> {
        &self.first_gram
    }

    /// `integral phi_0^2`: a control's energy gains `s^2` of it.
    pub fn first_energy(&self) -> f64 {
        self.first_energy
    }

    /// The piece on `interval` of control `k` with interior values `values` and its first knot value.
    #[inline]
    pub fn control_piece(&self, k: usize, values: &[f64], interval: usize) -> Piece {
        self.piece_from(self.start[k], values, interval)
    }

    /// The piece on `interval` of the control with first knot value `s` and interior values `values`.
    #[inline]
    pub fn piece_from(&self, s: f64, values: &[f64], interval: usize) -> Piece {
        let mut p = self.piece(values, interval);
        if s != 0.0 {
            let c = &self.first[interval];
            for (pi, ci) in p.iter_mut().zip(c) {
                *pi += s * ci;
            }
        }
        p
    }

    /// The energy `integral u_k^2` of control `k` with interior values `values` and its first knot value.
    #[inline]
    pub fn control_energy(&self, k: usize, values: &[f64]) -> f64 {
        self.energy_from(self.start[k], values)
    }

    /// The energy `integral u^2` of the control with first knot value `s` and interior values `values`.
    #[inline]
    pub fn energy_from(&self, s: f64, values: &[f64]) -> f64 {
        let e = self.energy(values);
        if s == 0.0 {
            return e;
        }
        let cross: f64 = self.first_gram.iter().zip(values).map(|(g, v)| g * v).sum();
        e + 2.0 * s * cross + s * s * self.first_energy
    }

    /// The integral `integral u_k` of control `k`'s fixed part, `s_k integral phi_0`.
    #[inline]
    pub fn start_integral(&self, k: usize) -> f64 {
        self.start[k] * self.first_weight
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
        self.control_spline(None, values)
    }

    /// Control `k` with interior values `values` and its first knot value as a [`Spline`] (`None`: zero).
    pub fn control_spline(&self, k: Option<usize>, values: &[f64]) -> Spline {
        let mut all = Vec::with_capacity(self.knots.len());
        all.push(k.map_or(0.0, |k| self.start[k]));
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
    fn a_first_knot_value_is_the_spline_through_it() {
        let basis = SplineBasis::new(&[0.0, 0.5, 1.5, 2.0, 3.0])
            .unwrap()
            .with_start([0.7, -0.4]);
        let values = [0.3, -1.2, 0.8];
        for k in 0..2 {
            let spline = basis.control_spline(Some(k), &values);
            assert!((spline.pieces()[0][0] - basis.start(k)).abs() < 1e-15);
            for (i, p) in spline.pieces().iter().enumerate() {
                let q = basis.control_piece(k, &values, i);
                for c in 0..4 {
                    assert!((p[c] - q[c]).abs() < 1e-13);
                }
            }
            let energy = basis.control_energy(k, &values);
            assert!((energy - spline.integral_of_square()).abs() < 1e-13);
            let integral: f64 = basis
                .weights()
                .iter()
                .zip(&values)
                .map(|(w, v)| w * v)
                .sum::<f64>()
                + basis.start_integral(k);
            assert!((integral - spline.integral()).abs() < 1e-14);
        }
    }

    #[test]
    fn gram_is_symmetric_positive_definite() {
        let basis = SplineBasis::uniform(5.0, 7).unwrap();
        let g = basis.gram();
        assert!((g - g.transpose()).amax() < 1e-15);
        assert!(g.clone().cholesky().is_some());
    }
}
