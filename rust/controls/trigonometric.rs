//! Where a trigonometric polynomial `g(t) = c_0 + sum_{k=1..K} (a_k cos(k w t) + b_k sin(k w t))` changes
//! sign on an interval: the critical points of Fourier controls and of their integrals, so that a limit can be
//! checked at every instant and not at samples.
//!
//! The roots are isolated by subdivision with a proof on every cell: `|g^(j)| <= M_j = sum_k (k w)^j r_k`
//! (`r_k = hypot(a_k, b_k)`), so a cell of half-width `r` about `m` where `|g(m)|` exceeds the Taylor bound
//! `sum_{i<=3} |g^(i)(m)| r^i / i! + M_4 r^4 / 4!` holds no root of `g` (the global test at the ends,
//! `|g(a)| + |g(b)| > M_1 (b - a)`, needs far narrower cells for many harmonics: 4x the time at `K = 1000`).
//! Where the same test one order up proves that `g^(j)` has no root, `g^(j - 1)` is monotone and `g` has at
//! most `j` sign changes there, found as on a cubic: the sign changes of `g'` split the cell into monotone
//! pieces, each bisected (with Newton's steps where they stay inside the bracket) to the last bit. Rounding
//! enters each test as a bound on the evaluation's error.
//! Near a root of multiplicity above [`ORDERS`] the cells shrink to the rounding of `t` (or a budget of
//! cells runs out) and such a cell is bisected where `g` changes sign across it: the search always ends.

/// Derivatives tried on a cell before it is split: `g'` to `g^(ORDERS)`, so that roots of `g` up to
/// multiplicity `ORDERS` are isolated in a bounded number of cells.
pub const ORDERS: usize = 3;

/// Cells examined per harmonic before the remaining ones are only bisected across a sign change.
const CELLS_PER_HARMONIC: usize = 2048;

/// A trigonometric polynomial in `t` with base frequency `w`.
#[derive(Debug, Clone, PartialEq)]
pub struct Trigonometric {
    omega: f64,
    constant: f64,
    /// `(a_k, b_k)` for `k = 1..=K`.
    harmonics: Vec<(f64, f64)>,
    /// `sum_k (k w)^j r_k` for `j = 0..=ORDERS + 1` (`r_0 = |c_0|` counts in `j = 0` only): a bound on
    /// `|g^(j)|`.
    bounds: [f64; ORDERS + 2],
}

impl Trigonometric {
    /// `constant + sum_k (cos[k - 1] cos(k w t) + sin[k - 1] sin(k w t))`.
    pub fn new(omega: f64, constant: f64, harmonics: Vec<(f64, f64)>) -> Self {
        let mut bounds = [0.0; ORDERS + 2];
        bounds[0] = constant.abs();
        for (k, (a, b)) in harmonics.iter().enumerate() {
            let r = a.hypot(*b);
            let kw = (k + 1) as f64 * omega;
            let mut scale = r;
            for bound in &mut bounds {
                *bound += scale;
                scale *= kw;
            }
        }
        Self {
            omega,
            constant,
            harmonics,
            bounds,
        }
    }

    /// The series from Fourier coefficients `a_0, a_1, b_1, ..., a_K, b_K`.
    pub fn from_coefficients(omega: f64, values: &[f64]) -> Self {
        Self::new(
            omega,
            values[0],
            values[1..].chunks_exact(2).map(|c| (c[0], c[1])).collect(),
        )
    }

    /// `g'`, again a trigonometric polynomial: `(a_k, b_k) -> k w (b_k, -a_k)`.
    #[must_use]
    pub fn derivative(&self) -> Self {
        Self::new(
            self.omega,
            0.0,
            self.harmonics
                .iter()
                .enumerate()
                .map(|(k, (a, b))| {
                    let kw = (k + 1) as f64 * self.omega;
                    (kw * b, -kw * a)
                })
                .collect(),
        )
    }

    /// `g + lead g'`: the derivative of a servo's command `r + lead r'` where `g = r'`.
    #[must_use]
    pub fn led(&self, lead: f64) -> Self {
        let slope = self.derivative();
        Self::new(
            self.omega,
            self.constant,
            self.harmonics
                .iter()
                .zip(&slope.harmonics)
                .map(|((a, b), (da, db))| (a + lead * da, b + lead * db))
                .collect(),
        )
    }

    /// `g^(j)(t)` for `j = 0..=ORDERS`, sharing the harmonics (one `sin_cos` and the angle-addition
    /// recurrence).
    pub fn derivatives_at(&self, t: f64) -> [f64; ORDERS + 1] {
        let mut out = [0.0; ORDERS + 1];
        out[0] = self.constant;
        let (sin1, cos1) = (self.omega * t).sin_cos();
        let (mut sin, mut cos) = (sin1, cos1);
        for (k, (a, b)) in self.harmonics.iter().enumerate() {
            let kw = (k + 1) as f64 * self.omega;
            // The j-th derivative of a cos + b sin is (k w)^j times it a quarter turn ahead per order.
            let (c, s) = (a * cos + b * sin, b * cos - a * sin);
            let mut scale = 1.0;
            for (j, o) in out.iter_mut().enumerate() {
                *o += scale * [c, s, -c, -s][j % 4];
                scale *= kw;
            }
            (sin, cos) = (sin * cos1 + cos * sin1, cos * cos1 - sin * sin1);
        }
        out
    }

    /// `g^(order)(t)`.
    pub fn derivative_at(&self, order: usize, t: f64) -> f64 {
        self.pair_at(order, t).0
    }

    /// `(g^(order)(t), g^(order + 1)(t))`, for Newton's steps.
    fn pair_at(&self, order: usize, t: f64) -> (f64, f64) {
        let mut value = if order == 0 { self.constant } else { 0.0 };
        let mut slope = 0.0;
        let (sin1, cos1) = (self.omega * t).sin_cos();
        let (mut sin, mut cos) = (sin1, cos1);
        let power = i32::try_from(order).unwrap_or(i32::MAX);
        for (k, (a, b)) in self.harmonics.iter().enumerate() {
            let kw = (k + 1) as f64 * self.omega;
            let (c, s) = (a * cos + b * sin, b * cos - a * sin);
            let quarter = [c, s, -c, -s];
            let scale = kw.powi(power);
            value += scale * quarter[order % 4];
            slope += scale * kw * quarter[(order + 1) % 4];
            (sin, cos) = (sin * cos1 + cos * sin1, cos * cos1 - sin * sin1);
        }
        (value, slope)
    }

    /// A bound on the rounding error of [`Trigonometric::derivatives_at`]'s `g^(j)`: the recurrence loses
    /// about one rounding per harmonic.
    fn noise(&self, order: usize) -> f64 {
        8.0 * f64::EPSILON * (self.harmonics.len() + 2) as f64 * self.bounds[order]
    }

    /// True where `g^(order)` provably has no root within `r` of a point where `g`'s derivatives are `at`:
    /// by Taylor's theorem with the derivatives known there and the bound `M` on the next,
    /// `|g^(order)(m + s)| >= |g^(order)(m)| - sum_i |g^(order + i)(m)| r^i / i! - M r^(n + 1) / (n + 1)!`.
    fn no_root(&self, order: usize, r: f64, at: &[f64; ORDERS + 1]) -> bool {
        let mut spread = 0.0;
        let mut power = 1.0;
        for i in 1..=ORDERS - order {
            power *= r / i as f64;
            spread += (at[order + i].abs() + self.noise(order + i)) * power;
        }
        power *= r / (ORDERS + 1 - order) as f64;
        spread += self.bounds[ORDERS + 1] * power;
        at[order].abs() - self.noise(order) > spread
    }

    /// The sign changes of `g` on `(low, high)`, in increasing order, each to the last bit, those within the
    /// rounding of `t` of an end left out. A root where the sign does not change (a tangency) is not one: an
    /// extreme of the integral needs a sign change.
    pub fn sign_changes(&self, low: f64, high: f64) -> Vec<f64> {
        let mut roots = Vec::new();
        if self.bounds[1] == 0.0 || high.partial_cmp(&low) != Some(std::cmp::Ordering::Greater) {
            return roots;
        }
        // The rounding of t itself: a cell this narrow is not split.
        let floor = 4.0 * f64::EPSILON * low.abs().max(high.abs());
        let mut budget = CELLS_PER_HARMONIC * (self.harmonics.len() + 1);
        // A stack of cells with the derivatives at their middles, right ones pushed first so that roots
        // come out in order.
        let middle = |a: f64, b: f64| {
            let m = 0.5 * (a + b);
            (a, b, self.derivatives_at(m))
        };
        let mut cells = vec![middle(low, high)];
        while let Some((a, b, at)) = cells.pop() {
            let h = b - a;
            if self.no_root(0, 0.5 * h, &at) {
                continue;
            }
            if let Some(top) = (1..=ORDERS).find(|&j| self.no_root(j, 0.5 * h, &at)) {
                self.monotone_chain(0, top, a, b, &mut roots);
                continue;
            }
            let mid = 0.5 * (a + b);
            budget = budget.saturating_sub(1);
            if h <= floor || mid <= a || mid >= b || budget == 0 {
                roots.extend(self.bisect(0, a, b));
                continue;
            }
            cells.push(middle(mid, b));
            cells.push(middle(a, mid));
        }
        // A zero at an end (sin(k w t) at 0) is the end itself, not a sign change inside.
        roots.retain(|&r| r - low > floor && high - r > floor);
        roots
    }

    /// The sign changes of `g^(order)` on `[a, b]`, where `g^(top)` has no root: `g^(top - 1)` is monotone,
    /// and each order below is monotone between the sign changes of the next.
    fn monotone_chain(&self, order: usize, top: usize, a: f64, b: f64, roots: &mut Vec<f64>) {
        if order + 1 == top {
            roots.extend(self.bisect(order, a, b));
            return;
        }
        let mut turns = Vec::new();
        self.monotone_chain(order + 1, top, a, b, &mut turns);
        let mut left = a;
        for right in turns.into_iter().chain(std::iter::once(b)) {
            if right > left {
                roots.extend(self.bisect(order, left, right));
            }
            left = right;
        }
    }

    /// The point where `g^(order)` changes sign on `[a, b]`, to the last bit, if its ends differ in sign
    /// (zero counts as positive, so that a root on a cell's end is found in exactly one cell). Newton's steps
    /// on the monotone piece, kept inside the bracket, where they at least halve it; bisection otherwise.
    /// A converged Newton step is lengthened to a few roundings so that it crosses the root and the bracket
    /// closes on it from both sides.
    fn bisect(&self, order: usize, mut a: f64, mut b: f64) -> Option<f64> {
        let negative_a = self.derivative_at(order, a) < 0.0;
        if negative_a == (self.derivative_at(order, b) < 0.0) {
            return None;
        }
        let mut x = 0.5 * (a + b);
        loop {
            let width = b - a;
            let (g, slope) = self.pair_at(order, x);
            let right = (g < 0.0) == negative_a;
            if right {
                a = x;
            } else {
                b = x;
            }
            let mid = 0.5 * (a + b);
            if mid <= a || mid >= b {
                break;
            }
            let least = 2.0 * f64::EPSILON * a.abs().max(b.abs());
            let step = -g / slope;
            let newton = if right {
                x + step.max(least)
            } else {
                x + step.min(-least)
            };
            x = if b - a <= 0.5 * width && newton > a && newton < b {
                newton
            } else {
                mid
            };
        }
        Some(0.5 * (a + b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Uniform draws in `[-1, 1)` from splitmix64: the tests need no random-number crate.
    fn uniform(seed: u64, count: usize) -> Vec<f64> {
        let mut state = seed;
        (0..count)
            .map(|_| {
                state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
                let mut z = state;
                z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
                z ^= z >> 31;
                (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
            })
            .collect()
    }

    /// `cos(w t) - cos(w r)` vanishes at `r` and `T - r`.
    #[test]
    fn finds_the_roots_of_a_known_series() {
        let omega = 2.0 * std::f64::consts::PI / 5.0;
        let r: f64 = 1.3;
        let g = Trigonometric::new(omega, -(omega * r).cos(), vec![(1.0, 0.0)]);
        let roots = g.sign_changes(0.0, 5.0);
        assert_eq!(roots.len(), 2, "{roots:?}");
        assert!((roots[0] - r).abs() < 1e-14 && (roots[1] - (5.0 - r)).abs() < 1e-14);
        // The tangency of 1 - cos(w t) at 0 and T is no sign change; a constant has none.
        let tangent = Trigonometric::new(omega, 1.0, vec![(-1.0, 0.0)]);
        assert!(tangent.sign_changes(0.0, 5.0).is_empty());
        assert!(Trigonometric::new(omega, 1.0, vec![])
            .sign_changes(0.0, 5.0)
            .is_empty());
    }

    #[test]
    fn derivative_matches_differences() {
        let values = uniform(3, 9);
        let g = Trigonometric::from_coefficients(1.7, &values);
        let dg = g.derivative();
        for t in [0.0, 0.4, 2.9] {
            let h = 1e-5;
            let fd = (g.derivative_at(0, t + h) - g.derivative_at(0, t - h)) / (2.0 * h);
            assert!((fd - dg.derivative_at(0, t)).abs() < 1e-8);
            for j in 0..ORDERS {
                assert!((g.derivative_at(j + 1, t) - dg.derivative_at(j, t)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn ends_in_bounded_time_with_many_harmonics_and_double_roots() {
        let omega = 2.0 * std::f64::consts::PI / 5.0;
        let values = uniform(11, 2001);
        let g = Trigonometric::from_coefficients(omega, &values);
        let roots = g.sign_changes(0.0, 5.0);
        assert!(!roots.is_empty() && roots.len() <= 2000);
        assert!(roots.windows(2).all(|w| w[0] < w[1]));
        for r in &roots {
            let below = g.derivative_at(0, r - 1e-12);
            let above = g.derivative_at(0, r + 1e-12);
            assert!(below * above <= 0.0 || g.derivative_at(0, *r).abs() < 1e-9);
        }
        // A double root: the square of a series, sin(w t)^2 = (1 - cos(2 w t)) / 2, touches zero at 0, T/2, T.
        let double = Trigonometric::new(omega, 0.5, vec![(0.0, 0.0), (-0.5, 0.0)]);
        assert!(double.sign_changes(0.0, 5.0).is_empty());
        // A triple one: sin(w t)^3 = (3 sin(w t) - sin(3 w t)) / 4 changes sign at T/2.
        let triple = Trigonometric::new(omega, 0.0, vec![(0.0, 0.75), (0.0, 0.0), (0.0, -0.25)]);
        let roots = triple.sign_changes(0.1, 4.9);
        assert_eq!(roots.len(), 1, "{roots:?}");
        assert!((roots[0] - 2.5).abs() < 1e-4, "{roots:?}");
    }

    /// The lowest and highest value of `f(t) = c t + F(t)` on `[0, T]` by a dense grid of `10^6` points
    /// refined by golden-section search around the best point and its neighbours.
    fn dense_extremes(f: impl Fn(f64) -> f64, duration: f64) -> (f64, f64) {
        let n = 1_000_000;
        let h = duration / f64::from(n);
        let golden = |sign: f64, a: f64, b: f64| {
            let (mut a, mut b) = (a.max(0.0), b.min(duration));
            let r = 0.5 * (5.0_f64.sqrt() - 1.0);
            for _ in 0..200 {
                let (x, y) = (b - r * (b - a), a + r * (b - a));
                if sign * f(x) > sign * f(y) {
                    b = y;
                } else {
                    a = x;
                }
            }
            sign * (sign * f(a)).max(sign * f(b)).max(sign * f(0.5 * (a + b)))
        };
        let mut out = [f64::INFINITY, f64::NEG_INFINITY];
        for (slot, sign) in out.iter_mut().zip([-1.0, 1.0]) {
            let best = (0..=n)
                .max_by(|&i, &j| {
                    (sign * f(f64::from(i) * h)).total_cmp(&(sign * f(f64::from(j) * h)))
                })
                .unwrap();
            let t = f64::from(best) * h;
            *slot = golden(sign, t - h, t + h);
        }
        (out[0], out[1])
    }

    #[test]
    fn extremes_match_a_dense_search_near_double_roots_too() {
        let duration = 5.0;
        let omega = 2.0 * std::f64::consts::PI / duration;
        for case in 0..12_u64 {
            let harmonics = 1 + (case as usize % 6);
            let values = uniform(100 + case, 2 * harmonics);
            let part = Trigonometric::new(
                omega,
                0.0,
                values.chunks_exact(2).map(|c| (c[0], c[1])).collect(),
            );
            let slope = part.derivative();
            // g = f' = c + F'; a c that puts a (near-)double root of g at the highest point of F'.
            let peak = (0..=10_000)
                .map(|i| duration * f64::from(i) / 10_000.0)
                .max_by(|&a, &b| {
                    slope
                        .derivative_at(0, a)
                        .total_cmp(&slope.derivative_at(0, b))
                })
                .unwrap();
            let delta = [0.0, 1e-12, 1e-8, -1e-6, 0.3, -0.2][case as usize % 6];
            let c = -slope.derivative_at(0, peak) + delta;
            let g = Trigonometric::new(omega, c, slope.harmonics.clone());
            let f = |t: f64| c * t + part.derivative_at(0, t);
            let mut candidates = vec![0.0, duration];
            candidates.extend(g.sign_changes(0.0, duration));
            let lowest = candidates
                .iter()
                .map(|&t| f(t))
                .fold(f64::INFINITY, f64::min);
            let highest = candidates
                .iter()
                .map(|&t| f(t))
                .fold(f64::NEG_INFINITY, f64::max);
            let (low, high) = dense_extremes(f, duration);
            assert!(
                (lowest - low).abs() <= 1e-12,
                "case {case}: {lowest} against {low}"
            );
            assert!(
                (highest - high).abs() <= 1e-12,
                "case {case}: {highest} against {high}"
            );
        }
    }
}
