//! The traditional Fourier control basis (the paper's ref. \[8\]), for comparison with the spline:
//! `u(t) = a_0 + sum_{k=1..K} (a_k cos(2 pi k t / T) + b_k sin(2 pi k t / T))`, `2 K + 1` values per control.
//!
//! Nothing pins its ends: `u(0) = a_0 + sum a_k` and `u(T)` is the same, in general not zero, which is the
//! paper's point. Its energy is exact in closed form (the functions are orthogonal on `[0, T]`) and its
//! integral is `a_0 T`.

use nalgebra::{DMatrix, DVector};

use crate::error::{HoprsError, Result};

/// Most harmonics accepted.
pub const MAX_HARMONICS: usize = 1000;

/// The functions `1, cos(2 pi t / T), sin(2 pi t / T), ..., cos(2 pi K t / T), sin(2 pi K t / T)`.
#[derive(Debug, Clone)]
pub struct FourierBasis {
    duration: f64,
    harmonics: usize,
    gram: DMatrix<f64>,
    weights: DVector<f64>,
}

impl FourierBasis {
    /// The basis with `harmonics` harmonics on `[0, duration]`.
    pub fn new(duration: f64, harmonics: usize) -> Result<Self> {
        if !(1..=MAX_HARMONICS).contains(&harmonics) {
            return Err(HoprsError::invalid(
                "Problem.harmonics",
                &format!("an integer in [1, {MAX_HARMONICS}]"),
                harmonics,
            ));
        }
        let len = 2 * harmonics + 1;
        // integral of 1 is T, of cos^2 and sin^2 over whole periods T / 2, of any product of two others 0.
        let gram = DMatrix::from_fn(len, len, |j, k| match (j == k, j) {
            (true, 0) => duration,
            (true, _) => duration / 2.0,
            _ => 0.0,
        });
        let mut weights = DVector::zeros(len);
        weights[0] = duration;
        Ok(Self {
            duration,
            harmonics,
            gram,
            weights,
        })
    }

    /// `2 K + 1`, the values per control.
    pub fn len(&self) -> usize {
        2 * self.harmonics + 1
    }

    /// Always false: the constant is always there.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// `T`, the period of the first harmonic.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// `K`.
    pub fn harmonics(&self) -> usize {
        self.harmonics
    }

    /// `integral phi_j phi_k`, diagonal.
    pub fn gram(&self) -> &DMatrix<f64> {
        &self.gram
    }

    /// `integral phi_j`: `T` for the constant, zero for the rest.
    pub fn weights(&self) -> &DVector<f64> {
        &self.weights
    }

    /// `(cos(k w t), sin(k w t))` for `k = 1..=K`, `w = 2 pi / T`, passed to `each` in order: one `sin_cos`
    /// and the angle-addition recurrence, rather than `K` of them.
    #[inline]
    pub fn harmonics_at(&self, t: f64, mut each: impl FnMut(usize, f64, f64)) {
        let (sin1, cos1) = (2.0 * std::f64::consts::PI * t / self.duration).sin_cos();
        let (mut sin, mut cos) = (sin1, cos1);
        for k in 1..=self.harmonics {
            each(k, cos, sin);
            (sin, cos) = (sin * cos1 + cos * sin1, cos * cos1 - sin * sin1);
        }
    }

    /// `phi_j(t)` for every `j`, written into `out`.
    pub fn values_at(&self, t: f64, out: &mut [f64]) {
        out[0] = 1.0;
        self.harmonics_at(t, |k, cos, sin| {
            out[2 * k - 1] = cos;
            out[2 * k] = sin;
        });
    }

    /// `u(t)` for the coefficients `values` (`a_0, a_1, b_1, ..., a_K, b_K`).
    #[inline]
    pub fn value(&self, values: &[f64], t: f64) -> f64 {
        self.values2(values, values, t).0
    }

    /// `(u1(t), u2(t))` for two coefficient vectors, sharing the harmonics.
    #[inline]
    pub fn values2(&self, first: &[f64], second: &[f64], t: f64) -> (f64, f64) {
        let (mut a, mut b) = (first[0], second[0]);
        self.harmonics_at(t, |k, cos, sin| {
            a += first[2 * k - 1] * cos + first[2 * k] * sin;
            b += second[2 * k - 1] * cos + second[2 * k] * sin;
        });
        (a, b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gram_and_weights_match_quadrature() {
        let basis = FourierBasis::new(2.5, 3).unwrap();
        let n = 20_000;
        let h = 2.5 / f64::from(n);
        let mut gram = DMatrix::zeros(7, 7);
        let mut weights = DVector::zeros(7);
        let mut phi = vec![0.0; 7];
        for i in 0..n {
            // The midpoint rule is spectrally accurate for periodic integrands.
            basis.values_at((f64::from(i) + 0.5) * h, &mut phi);
            let v = DVector::from_column_slice(&phi);
            gram += &v * v.transpose() * h;
            weights += v * h;
        }
        assert!((gram - basis.gram()).amax() < 1e-12);
        assert!((weights - basis.weights()).amax() < 1e-12);
    }

    #[test]
    fn ends_are_not_pinned() {
        let basis = FourierBasis::new(5.0, 2).unwrap();
        let values = [0.1, 0.2, -0.3, 0.05, 0.4];
        assert!((basis.value(&values, 0.0) - (0.1 + 0.2 + 0.05)).abs() < 1e-15);
        assert!((basis.value(&values, 5.0) - basis.value(&values, 0.0)).abs() < 1e-14);
        assert!(FourierBasis::new(5.0, 0).is_err());
    }
}
