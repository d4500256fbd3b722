//! The natural cubic spline (paper Sec. 3, Eq. 5): fit through knots with `s'' = 0` at both ends, evaluate its
//! value and derivative, integrate it, and integrate its square exactly.

use crate::error::{HoprsError, Result};

/// One polynomial piece `a + b s + c s^2 + d s^3` in the local coordinate `s = t - t_i`.
pub type Piece = [f64; 4];

/// `p(s)` by Horner's rule.
#[inline]
pub fn piece_value(p: &Piece, s: f64) -> f64 {
    ((p[3] * s + p[2]) * s + p[1]) * s + p[0]
}

/// `p'(s)` by Horner's rule.
#[inline]
pub fn piece_derivative(p: &Piece, s: f64) -> f64 {
    (3.0 * p[3] * s + 2.0 * p[2]) * s + p[1]
}

/// `integral_0^h p(s) ds`.
#[inline]
pub fn piece_integral(p: &Piece, h: f64) -> f64 {
    h * (p[0] + h * (p[1] / 2.0 + h * (p[2] / 3.0 + h * p[3] / 4.0)))
}

/// `integral_0^h p(s) q(s) ds`, exact: the product is a degree-6 polynomial.
pub fn piece_product_integral(p: &Piece, q: &Piece, h: f64) -> f64 {
    let mut total = 0.0;
    let mut power = h; // h^(i+j+1)
    for k in 0..=6usize {
        let mut coefficient = 0.0;
        for (i, pi) in p.iter().enumerate() {
            if let Some(j) = k.checked_sub(i).filter(|&j| j <= 3) {
                coefficient += pi * q[j];
            }
        }
        total += coefficient * power / (k + 1) as f64;
        power *= h;
    }
    total
}

/// Checks that knots are finite, strictly increasing and at least two.
pub fn validate_knots(knots: &[f64]) -> Result<()> {
    if knots.len() < 2 {
        return Err(HoprsError::invalid(
            "knots",
            "at least 2 knots",
            knots.len(),
        ));
    }
    if let Some(i) = knots.iter().position(|t| !t.is_finite()) {
        return Err(HoprsError::invalid(
            &format!("knots[{i}]"),
            "finite",
            knots[i],
        ));
    }
    if let Some(i) = knots.windows(2).position(|w| w[1] <= w[0]) {
        return Err(HoprsError::invalid(
            &format!("knots[{}]", i + 1),
            &format!("strictly greater than knots[{i}] = {}", knots[i]),
            knots[i + 1],
        ));
    }
    Ok(())
}

/// A natural cubic spline: piecewise cubic, twice continuously differentiable, `s''(t_0) = s''(t_N) = 0`.
#[derive(Debug, Clone, PartialEq)]
pub struct Spline {
    knots: Vec<f64>,
    pieces: Vec<Piece>,
}

impl Spline {
    /// The natural cubic spline through `(knots[i], values[i])`.
    ///
    /// Solves the tridiagonal system for the second derivatives `M_i` (with `M_0 = M_N = 0`) by the Thomas
    /// algorithm; it is diagonally dominant, so no pivoting is needed.
    pub fn natural(knots: &[f64], values: &[f64]) -> Result<Self> {
        validate_knots(knots)?;
        crate::error::finite_slice("values", values, knots.len())?;
        let n = knots.len() - 1;
        let h: Vec<f64> = knots.windows(2).map(|w| w[1] - w[0]).collect();
        let slope: Vec<f64> = (0..n).map(|i| (values[i + 1] - values[i]) / h[i]).collect();
        let mut m = vec![0.0; n + 1];
        if n >= 2 {
            // Forward sweep over the interior unknowns M_1..M_{N-1}.
            let mut diagonal = vec![0.0; n];
            let mut rhs = vec![0.0; n];
            for i in 1..n {
                diagonal[i] = 2.0 * (h[i - 1] + h[i]);
                rhs[i] = 6.0 * (slope[i] - slope[i - 1]);
                if i > 1 {
                    let factor = h[i - 1] / diagonal[i - 1];
                    diagonal[i] -= factor * h[i - 1];
                    rhs[i] -= factor * rhs[i - 1];
                }
            }
            for i in (1..n).rev() {
                m[i] = (rhs[i] - h[i] * m[i + 1]) / diagonal[i];
            }
        }
        let pieces = (0..n)
            .map(|i| {
                [
                    values[i],
                    slope[i] - h[i] * (2.0 * m[i] + m[i + 1]) / 6.0,
                    m[i] / 2.0,
                    (m[i + 1] - m[i]) / (6.0 * h[i]),
                ]
            })
            .collect();
        Ok(Self {
            knots: knots.to_vec(),
            pieces,
        })
    }

    /// The knots `t_0 < ... < t_N`.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// The polynomial pieces, one per interval, in the local coordinate of the interval's left knot.
    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    /// The interval holding `t`; times outside `[t_0, t_N]` use the first or last piece (extrapolation).
    pub fn interval(&self, t: f64) -> usize {
        let inner = &self.knots[1..self.knots.len() - 1];
        inner.partition_point(|&k| k <= t)
    }

    /// `s(t)`.
    pub fn value(&self, t: f64) -> f64 {
        let i = self.interval(t);
        piece_value(&self.pieces[i], t - self.knots[i])
    }

    /// `s'(t)`.
    pub fn derivative(&self, t: f64) -> f64 {
        let i = self.interval(t);
        piece_derivative(&self.pieces[i], t - self.knots[i])
    }

    /// `integral_{t_0}^{t_N} s(t) dt`, exact.
    pub fn integral(&self) -> f64 {
        self.pieces
            .iter()
            .zip(self.knots.windows(2))
            .map(|(p, w)| piece_integral(p, w[1] - w[0]))
            .sum()
    }

    /// `integral_{t_0}^{t_N} s(t)^2 dt`, exact.
    pub fn integral_of_square(&self) -> f64 {
        self.pieces
            .iter()
            .zip(self.knots.windows(2))
            .map(|(p, w)| piece_product_integral(p, p, w[1] - w[0]))
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_a_line_exactly() {
        // A natural spline through samples of a straight line is that line.
        let knots = [0.0, 0.3, 1.0, 1.7, 2.0];
        let values: Vec<f64> = knots.iter().map(|t| 2.0 * t - 1.0).collect();
        let s = Spline::natural(&knots, &values).unwrap();
        for t in [0.0, 0.1, 0.9, 1.5, 2.0] {
            assert!((s.value(t) - (2.0 * t - 1.0)).abs() < 1e-14);
            assert!((s.derivative(t) - 2.0).abs() < 1e-13);
        }
        assert!((s.integral() - 2.0).abs() < 1e-14);
        // integral_0^2 (2t-1)^2 dt = [(2t-1)^3 / 6]_0^2 = (27 + 1) / 6
        assert!((s.integral_of_square() - 28.0 / 6.0).abs() < 1e-13);
    }

    #[test]
    fn is_twice_continuously_differentiable_and_natural() {
        let knots = [0.0, 1.0, 2.5, 3.0, 4.0];
        let s = Spline::natural(&knots, &[0.0, 1.0, -0.5, 2.0, 0.0]).unwrap();
        let second = |p: &Piece, x: f64| 2.0 * p[2] + 6.0 * p[3] * x;
        let p = s.pieces();
        assert!(second(&p[0], 0.0).abs() < 1e-14);
        assert!(second(&p[3], 1.0).abs() < 1e-13);
        for i in 1..4 {
            let h = knots[i] - knots[i - 1];
            assert!((piece_value(&p[i - 1], h) - p[i][0]).abs() < 1e-13);
            assert!((piece_derivative(&p[i - 1], h) - p[i][1]).abs() < 1e-13);
            assert!((second(&p[i - 1], h) - second(&p[i], 0.0)).abs() < 1e-12);
        }
    }

    #[test]
    fn refuses_bad_knots() {
        assert!(Spline::natural(&[0.0], &[1.0]).is_err());
        assert!(Spline::natural(&[0.0, 0.0, 1.0], &[1.0, 2.0, 3.0]).is_err());
        assert!(Spline::natural(&[0.0, f64::NAN], &[1.0, 2.0]).is_err());
        assert!(Spline::natural(&[0.0, 1.0], &[1.0]).is_err());
    }
}
