//! The number types of the tree's momentum map, and the plane's vector algebra over them: `f64` for one
//! evaluation, [`Stages`] for the four RK4 stages of a step side by side, [`StepPairs`] for two steps' stages
//! (the AVX-512 build of the search's flight).
//!
//! `theta` never feeds back, so a step's four stages' `(r, u)` are known before any rate is: their maps are
//! the same sequence of operations on four sets of numbers, which the compiler runs in vector lanes. Each lane
//! does exactly what `f64` does (no fused multiply-adds, the same order), so a stage's numbers are the same to
//! the last bit whether it is evaluated alone or beside the others.

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

use crate::dynamics::sincos;

/// A number of the momentum map: `f64`, or one per lane.
pub(super) trait Lane:
    Copy
    + Default
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
{
    /// `x` in every lane.
    fn splat(x: f64) -> Self;
    /// `(cos x, sin x)`.
    fn cos_sin(self) -> (Self, Self);
}

impl Lane for f64 {
    fn splat(x: f64) -> Self {
        x
    }

    /// The branch-free polynomial of [`sincos`] where it holds (any angle a flight reaches), the C library's
    /// beyond.
    fn cos_sin(self) -> (Self, Self) {
        let (sin, cos) = if self.abs() <= 1e6 {
            sincos::sin_cos(self)
        } else {
            self.sin_cos()
        };
        (cos, sin)
    }
}

/// Lanes of a step's stages.
pub(super) const STAGE_LANES: usize = 4;

/// Lanes of two steps' stages.
pub(super) const PAIR_LANES: usize = 2 * STAGE_LANES;

/// One number per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Lanes<const N: usize>(pub(super) [f64; N]);

/// One number per RK4 stage of a step.
pub(super) type Stages = Lanes<STAGE_LANES>;

/// One number per RK4 stage of two consecutive steps, the first's in the low lanes.
pub(super) type StepPairs = Lanes<PAIR_LANES>;

impl<const N: usize> Default for Lanes<N> {
    fn default() -> Self {
        Self([0.0; N])
    }
}

impl<const N: usize> Lanes<N> {
    #[inline(always)]
    #[allow(clippy::inline_always)] // the lanes' arithmetic, inlined whole into the SIMD builds of the flights
    fn map(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self(std::array::from_fn(|l| f(self.0[l], other.0[l])))
    }
}

impl<const N: usize> Add for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    #[allow(clippy::inline_always)]
    fn add(self, other: Self) -> Self {
        self.map(other, |a, b| a + b)
    }
}

impl<const N: usize> Sub for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    #[allow(clippy::inline_always)]
    fn sub(self, other: Self) -> Self {
        self.map(other, |a, b| a - b)
    }
}

impl<const N: usize> Mul for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    #[allow(clippy::inline_always)]
    fn mul(self, other: Self) -> Self {
        self.map(other, |a, b| a * b)
    }
}

impl<const N: usize> Div for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    #[allow(clippy::inline_always)]
    fn div(self, other: Self) -> Self {
        self.map(other, |a, b| a / b)
    }
}

impl<const N: usize> AddAssign for Lanes<N> {
    #[inline(always)]
    #[allow(clippy::inline_always)]
    fn add_assign(&mut self, other: Self) {
        *self = *self + other;
    }
}

impl<const N: usize> SubAssign for Lanes<N> {
    #[inline(always)]
    #[allow(clippy::inline_always)]
    fn sub_assign(&mut self, other: Self) {
        *self = *self - other;
    }
}

impl<const N: usize> Neg for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    #[allow(clippy::inline_always)]
    fn neg(self) -> Self {
        Self(self.0.map(|a| -a))
    }
}

impl<const N: usize> Lane for Lanes<N> {
    fn splat(x: f64) -> Self {
        Self([x; N])
    }

    /// `f64`'s in every lane, without a branch per lane where every angle is within the polynomial's range.
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 build of fly_end
    fn cos_sin(self) -> (Self, Self) {
        let (mut cos, mut sin) = ([0.0; N], [0.0; N]);
        if self.0.iter().all(|x| x.abs() <= 1e6) {
            for l in 0..N {
                (sin[l], cos[l]) = sincos::sin_cos(self.0[l]);
            }
        } else {
            for l in 0..N {
                (cos[l], sin[l]) = self.0[l].cos_sin();
            }
        }
        (Self(cos), Self(sin))
    }
}

/// A vector of the plane.
pub(super) type Vec2<T = f64> = [T; 2];

#[inline(always)]
#[allow(clippy::inline_always)] // the lanes' arithmetic, inlined whole into the AVX2 builds of the flights
pub(super) fn add<T: Lane>(a: Vec2<T>, b: Vec2<T>) -> Vec2<T> {
    [a[0] + b[0], a[1] + b[1]]
}

#[inline(always)]
#[allow(clippy::inline_always)] // the lanes' arithmetic, inlined whole into the AVX2 builds of the flights
pub(super) fn sub<T: Lane>(a: Vec2<T>, b: Vec2<T>) -> Vec2<T> {
    [a[0] - b[0], a[1] - b[1]]
}

#[inline(always)]
#[allow(clippy::inline_always)] // the lanes' arithmetic, inlined whole into the AVX2 builds of the flights
pub(super) fn scale<T: Lane>(a: Vec2<T>, s: T) -> Vec2<T> {
    [a[0] * s, a[1] * s]
}

/// `a + s b`.
#[inline(always)]
#[allow(clippy::inline_always)] // the lanes' arithmetic, inlined whole into the AVX2 builds of the flights
pub(super) fn add_scaled<T: Lane>(a: Vec2<T>, s: T, b: Vec2<T>) -> Vec2<T> {
    [a[0] + s * b[0], a[1] + s * b[1]]
}

#[inline(always)]
#[allow(clippy::inline_always)] // the lanes' arithmetic, inlined whole into the AVX2 builds of the flights
pub(super) fn dot<T: Lane>(a: Vec2<T>, b: Vec2<T>) -> T {
    a[0] * b[0] + a[1] * b[1]
}

#[inline(always)]
#[allow(clippy::inline_always)] // the lanes' arithmetic, inlined whole into the AVX2 builds of the flights
pub(super) fn cross<T: Lane>(a: Vec2<T>, b: Vec2<T>) -> T {
    a[0] * b[1] - a[1] * b[0]
}

/// `P v`, `P` the quarter turn (`a . P b = -(a x b)`, `a x P b = a . b`).
#[inline(always)]
#[allow(clippy::inline_always)] // the lanes' arithmetic, inlined whole into the AVX2 builds of the flights
pub(super) fn quarter<T: Lane>(v: Vec2<T>) -> Vec2<T> {
    [-v[1], v[0]]
}

/// `R(angle) v` from the angle's cosine and sine.
#[inline(always)]
#[allow(clippy::inline_always)] // the lanes' arithmetic, inlined whole into the AVX2 builds of the flights
pub(super) fn turn<T: Lane>((cos, sin): (T, T), v: Vec2<T>) -> Vec2<T> {
    [cos * v[0] - sin * v[1], sin * v[0] + cos * v[1]]
}

/// A constant vector in every lane.
#[inline(always)]
#[allow(clippy::inline_always)] // the lanes' arithmetic, inlined whole into the AVX2 builds of the flights
pub(super) fn splat<T: Lane>(v: Vec2) -> Vec2<T> {
    [T::splat(v[0]), T::splat(v[1])]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_lane_is_its_own_f64() {
        let y = Lanes([1.5, 0.25, -3.0, 1e-3]);
        // Every angle within the polynomial's range, and one beyond it (the C library's for every lane).
        for x in [Lanes([0.3, -2.0, 7.0, 4.5]), Lanes([0.3, -2.0, 1e7, 4.5])] {
            let (cos, sin) = x.cos_sin();
            let bits = |v: Stages, l: usize| v.0[l].to_bits();
            for l in 0..STAGE_LANES {
                let (a, b) = (x.0[l], y.0[l]);
                let (c, s) = a.cos_sin();
                assert_eq!((bits(cos, l), bits(sin, l)), (c.to_bits(), s.to_bits()));
                assert_eq!(bits(x + y, l), (a + b).to_bits());
                assert_eq!(bits(x - y, l), (a - b).to_bits());
                assert_eq!(bits(x * y, l), (a * b).to_bits());
                assert_eq!(bits(x / y, l), (a / b).to_bits());
                assert_eq!(bits(-x, l), (-a).to_bits());
            }
        }
    }
}
