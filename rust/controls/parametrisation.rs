//! The control parametrisation of a problem: the paper's zero-ended natural splines ([`SplineBasis`]) or the
//! traditional Fourier series ([`FourierBasis`]). Both are linear in their values, so the energy is a
//! quadratic form with the basis's Gram matrix and the controls' integrals a linear form with its weights.

use nalgebra::{DMatrix, DVector};

use crate::controls::basis::SplineBasis;
use crate::controls::fourier::FourierBasis;
use crate::controls::spline::{piece_value, Piece};

/// Which functions the controls are built from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BasisKind {
    /// Natural cubic splines through the knots, zero at both ends (paper Sec. 3).
    Spline,
    /// `K` harmonics of a Fourier series over the horizon (the paper's ref. \[8\]).
    Fourier {
        /// `K`.
        harmonics: usize,
    },
}

/// A control basis with its integration breakpoints.
#[derive(Debug, Clone)]
pub enum Controls {
    /// The spline basis on its knots.
    Spline(SplineBasis),
    /// The Fourier basis; `breakpoints` only split `[0, T]` for the integrator.
    Fourier {
        /// The basis.
        basis: FourierBasis,
        /// `N + 1` equally spaced times over `[0, T]`.
        breakpoints: Vec<f64>,
    },
}

/// One control on one breakpoint interval, ready to evaluate.
#[derive(Debug, Clone, Copy)]
pub enum Local<'a> {
    /// A cubic piece in the local time `t - start`.
    Piece {
        /// The piece.
        piece: Piece,
        /// The interval's left end.
        start: f64,
    },
    /// A Fourier series.
    Fourier {
        /// The basis.
        basis: &'a FourierBasis,
        /// Its coefficients.
        values: &'a [f64],
    },
}

impl Local<'_> {
    /// `u(t)`.
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        match self {
            Local::Piece { piece, start } => piece_value(piece, t - start),
            Local::Fourier { basis, values } => basis.value(values, t),
        }
    }
}

/// Both controls on one breakpoint interval, ready to evaluate together.
#[derive(Debug, Clone, Copy)]
pub struct LocalPair<'a>(Local<'a>, Local<'a>);

impl LocalPair<'_> {
    /// `(u1(t), u2(t))`; a Fourier pair shares its harmonics.
    #[inline]
    pub fn at(&self, t: f64) -> nalgebra::Vector2<f64> {
        match (self.0, self.1) {
            (
                Local::Fourier {
                    basis,
                    values: first,
                },
                Local::Fourier { values: second, .. },
            ) => {
                let (a, b) = basis.values2(first, second, t);
                nalgebra::Vector2::new(a, b)
            }
            (a, b) => nalgebra::Vector2::new(a.at(t), b.at(t)),
        }
    }
}

impl Controls {
    /// Both controls, with values `v1` and `v2`, on breakpoint interval `interval`.
    #[inline]
    pub fn pair<'a>(&'a self, v1: &'a [f64], v2: &'a [f64], interval: usize) -> LocalPair<'a> {
        LocalPair(self.local(0, v1, interval), self.local(1, v2, interval))
    }

    /// Values per control.
    pub fn len(&self) -> usize {
        match self {
            Controls::Spline(b) => b.len(),
            Controls::Fourier { basis, .. } => basis.len(),
        }
    }

    /// Always false.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The times where the integrator starts a new span: the spline's knots, or equal intervals.
    pub fn breakpoints(&self) -> &[f64] {
        match self {
            Controls::Spline(b) => b.knots(),
            Controls::Fourier { breakpoints, .. } => breakpoints,
        }
    }

    /// `G_jk = integral phi_j phi_k`.
    pub fn gram(&self) -> &DMatrix<f64> {
        match self {
            Controls::Spline(b) => b.gram(),
            Controls::Fourier { basis, .. } => basis.gram(),
        }
    }

    /// `w_j = integral phi_j`.
    pub fn weights(&self) -> &DVector<f64> {
        match self {
            Controls::Spline(b) => b.weights(),
            Controls::Fourier { basis, .. } => basis.weights(),
        }
    }

    /// The energy of control `k` with values `values`: `values^T G values`, plus the terms of a spline's
    /// first knot value.
    #[inline]
    pub fn energy(&self, k: usize, values: &[f64]) -> f64 {
        match self {
            Controls::Spline(b) => b.control_energy(k, values),
            Controls::Fourier { basis, .. } => values
                .iter()
                .zip(basis.gram().diagonal().iter())
                .map(|(v, g)| g * v * v)
                .sum(),
        }
    }

    /// Control `k` with values `values` on breakpoint interval `interval`.
    #[inline]
    pub fn local<'a>(&'a self, k: usize, values: &'a [f64], interval: usize) -> Local<'a> {
        match self {
            Controls::Spline(b) => Local::Piece {
                piece: b.control_piece(k, values, interval),
                start: b.knots()[interval],
            },
            Controls::Fourier { basis, .. } => Local::Fourier { basis, values },
        }
    }

    /// `phi_j(t)` for every `j` on breakpoint interval `interval`.
    #[inline]
    pub fn values_in(&self, interval: usize, t: f64, out: &mut [f64]) {
        match self {
            Controls::Spline(b) => {
                let start = b.knots()[interval];
                for (j, o) in out.iter_mut().enumerate() {
                    *o = piece_value(b.cardinal_piece(j, interval), t - start);
                }
            }
            Controls::Fourier { basis, .. } => basis.values_at(t, out),
        }
    }

    /// The spline basis, when the controls are splines.
    pub fn spline(&self) -> Option<&SplineBasis> {
        match self {
            Controls::Spline(b) => Some(b),
            Controls::Fourier { .. } => None,
        }
    }
}
