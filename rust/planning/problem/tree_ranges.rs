//! A tree's joint ranges as linear rows in the knot values (SPEC, "Any planar tree").
//!
//! Joint `j`'s position `r_j(t) = r_j0 + Phi(t)^T lambda_j` is linear in its knot values, so a range
//! `low <= r_j(t) <= high` is one linear inequality per instant. It holds at every instant where it holds at the
//! position's extremes, the instants where `u_j` changes sign: there the rows move with `lambda`. A bound at
//! a highest point `t*` (`u_j(t*) = 0`, `u_j'(t*) < 0`) is the value function `V(lambda) = r_j(t*(lambda))`,
//! whose gradient is the row `Phi(t*)` (the envelope theorem) and whose Hessian is
//! `phi(t*) phi(t*)^T / |u_j'(t*)|` (from `dt*/dlambda = -phi(t*) / u_j'(t*)`), and likewise, negated, at a
//! lowest point: a polish that adds the envelope's curvature, weighted by the bound's multiplier, to the
//! Lagrangian's Hessian converges as Newton's method does. Rows at fixed sample times beside them keep a
//! step from breaking a range between the extremes it knows.

use std::sync::Arc;

use crate::controls::basis::SplineBasis;
use crate::controls::roots::{sign_changes, sign_changes_fast};
use crate::controls::spline::{piece_derivative, piece_integral};
use crate::planning::problem::tree::{first_integral_at, integrals_at, TreeProblem};

/// The curvature of a bound at a moving extreme: `weight phi phi^T` in its joint's block.
#[derive(Debug, Clone, PartialEq)]
pub struct Envelope {
    /// `phi_m(t*)` for every `m`.
    pub phi: Vec<f64>,
    /// `1 / |u_j'(t*)|`.
    pub weight: f64,
}

/// What of a joint a row bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Its position `r_j(t)`, within its range.
    Position,
    /// Its rate `u_j(t)`, within its speed bound.
    Speed,
    /// Its rate's slope `du_j/dt`, within its acceleration bound.
    Acceleration,
}

/// One limit row: `sign (f(t) - bound) <= 0` of a joint's position, speed or acceleration `f`, `sign` `+1` for
/// the high bound.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeRow {
    /// The joint.
    pub joint: usize,
    /// What of it the row bounds.
    pub quantity: Quantity,
    /// The instant.
    pub time: f64,
    /// `d f(t) / d lambda_j`: `Phi_m(t)` for a position, `phi_m(t)` for a speed, `phi_m'(t)` for an
    /// acceleration. Shared: a fixed sample time's row is the same for every joint, bound and iterate (one
    /// allocation per polish, not one per row and iteration).
    pub row: Arc<[f64]>,
    /// `sign (f(t) - bound)`: the breach where positive.
    pub breach: f64,
    /// `+1` (the high bound) or `-1` (the low).
    pub sign: f64,
    /// `Some` at a moving extreme, `None` at a fixed sample time.
    pub envelope: Option<Envelope>,
}

/// Rows further than this share of the range from their bound are left out: a step that far is cut by the
/// line search (whose breach is the exact one) and the next iteration reads the rows again.
pub(crate) const NEAR: f64 = 0.25;

/// The range rows' fixed sample times ([`sample_times`]) and their rows `Phi(t)` (with the first knot value's
/// integral there): the same for every joint and bound and at every `values`, so that a polish forms them once
/// for all its iterations.
pub struct RangeSamples {
    per_interval: usize,
    rows: Vec<(f64, Arc<[f64]>, f64)>,
}

impl RangeSamples {
    /// The rows at `per_interval` times per knot interval of `basis`.
    pub fn new(basis: &SplineBasis, per_interval: usize) -> Self {
        let rows = sample_times(basis, per_interval)
            .into_iter()
            .map(|t| {
                (
                    t,
                    integrals_at(basis, t).into(),
                    first_integral_at(basis, t),
                )
            })
            .collect();
        Self { per_interval, rows }
    }

    /// The sample times per knot interval.
    pub fn per_interval(&self) -> usize {
        self.per_interval
    }
}

impl TreeProblem {
    /// The rows of every ranged joint near its bounds at `values`: one at each highest (lowest) point of its
    /// position for the high (low) bound, with its [`Envelope`], and one at each of `per_interval` equally
    /// spaced times per knot interval that is not within half a spacing of such a point (two rows that close
    /// are nearly parallel, and a program on both stalls).
    pub fn range_rows(
        &self,
        basis: &SplineBasis,
        values: &[f64],
        per_interval: usize,
    ) -> Vec<RangeRow> {
        self.range_rows_at(basis, values, &RangeSamples::new(basis, per_interval))
    }

    /// [`TreeProblem::range_rows`] with the sample times' rows `samples` formed before (for `basis`).
    pub fn range_rows_at(
        &self,
        basis: &SplineBasis,
        values: &[f64],
        samples: &RangeSamples,
    ) -> Vec<RangeRow> {
        let (n, per_interval) = (basis.len(), samples.per_interval);
        let mut rows = Vec::new();
        for (j, range) in self.ranges.iter().enumerate() {
            let Some((low, high)) = *range else { continue };
            let own = &values[j * n..(j + 1) * n];
            let rate = self.start_rate(j);
            let extremes = extremes(basis, rate, own);
            for (sign, bound) in [(1.0, high), (-1.0, low)] {
                let near = -NEAR * (high - low);
                // The row at `time` (`Phi(time)` and the first knot value's integral there), kept where it is
                // near its bound.
                let mut push =
                    |time: f64, row: &Arc<[f64]>, first: f64, envelope: Option<Envelope>| {
                        let mut position =
                            self.start[j] + row.iter().zip(own).map(|(p, v)| p * v).sum::<f64>();
                        if rate != 0.0 {
                            position += rate * first;
                        }
                        let breach = sign * (position - bound);
                        if breach >= near {
                            rows.push(RangeRow {
                                joint: j,
                                quantity: Quantity::Position,
                                time,
                                row: Arc::clone(row),
                                breach,
                                sign,
                                envelope,
                            });
                        }
                    };
                // A highest point has u' < 0: sign * u' < 0 picks the high bound's extremes, and the low's.
                let moving: Vec<(f64, f64)> = extremes
                    .iter()
                    .copied()
                    .filter(|&(_, slope)| sign * slope < 0.0)
                    .collect();
                for &(time, slope) in &moving {
                    let mut phi = vec![0.0; n];
                    basis.values_at(time, &mut phi);
                    let weight = 1.0 / slope.abs();
                    let row = integrals_at(basis, time).into();
                    push(
                        time,
                        &row,
                        first_integral_at(basis, time),
                        Some(Envelope { phi, weight }),
                    );
                }
                let spacing = self.duration / (self.intervals * per_interval.max(1)) as f64;
                for (time, row, first) in &samples.rows {
                    if !moving
                        .iter()
                        .any(|&(t, _)| (t - time).abs() < spacing / 2.0)
                    {
                        push(*time, row, *first, None);
                    }
                }
            }
        }
        rows
    }
}

impl TreeProblem {
    /// Each ranged joint's breaches `(high, low)` at `values`: how far its position's highest point lies above
    /// the high bound and its lowest below the low one (exact where positive; negative where it holds, then
    /// from the pieces that could reach a bound only), from the positions at its extremes walked piece by piece
    /// (each piece's position the last knot's plus its control's integral), each extreme by
    /// [`sign_changes_fast`] (the position is flat there): nothing allocated, for the search's cost.
    pub fn range_breaches(
        &self,
        basis: &SplineBasis,
        values: &[f64],
        mut each: impl FnMut(f64, f64),
    ) {
        let (n, knots) = (basis.len(), basis.knots());
        for (j, range) in self.ranges.iter().enumerate() {
            let Some((low, high)) = *range else { continue };
            let own = &values[j * n..(j + 1) * n];
            let rate = self.start_rate(j);
            let (mut at_knot, mut highest, mut lowest) =
                (self.start[j], self.start[j], self.start[j]);
            for i in 0..knots.len() - 1 {
                let piece = basis.piece_from(rate, own, i);
                let h = knots[i + 1] - knots[i];
                // The position moves by at most `integral_0^h |u| <= sum_m |c_m| h^(m+1) / (m+1)` over the
                // piece: where that reaches neither bound, its extremes change no positive breach.
                let reach = h
                    * (((piece[3].abs() * h / 4.0 + piece[2].abs() / 3.0) * h
                        + piece[1].abs() / 2.0)
                        * h
                        + piece[0].abs());
                if (at_knot + reach >= high || at_knot - reach <= low)
                    && swing_reaches(&piece, h, (high - at_knot, low - at_knot))
                {
                    let (roots, count) = sign_changes_fast(&piece, 0.0, h);
                    for &s in &roots[..count] {
                        let r = at_knot + piece_integral(&piece, s);
                        (highest, lowest) = (highest.max(r), lowest.min(r));
                    }
                }
                at_knot += piece_integral(&piece, h);
                (highest, lowest) = (highest.max(at_knot), lowest.min(at_knot));
            }
            each(highest - high, low - lowest);
        }
    }
}

/// Whether the position's change over a piece, `P(s) = integral_0^s u` on `[0, h]`, may reach `high` or `low`
/// (relative to the piece's start): `P` lies between the least and the greatest of its Bernstein coefficients
/// on `[0, h]`, a bound far tighter than [`TreeProblem::range_breaches`]'s first one where `u` changes sign
/// (their rounding covered by a margin of `1e-9` of their size). Where it cannot, the piece's extremes change
/// no positive breach.
fn swing_reaches(piece: &[f64; 4], h: f64, (high, low): (f64, f64)) -> bool {
    // P(h tau) = sum_m a_m tau^(m + 1), then its degree-4 Bernstein coefficients b_0 = 0, ..., b_4 = P(h).
    let a = [
        piece[0] * h,
        piece[1] * h * h / 2.0,
        piece[2] * h * h * h / 3.0,
        piece[3] * h * h * h * h / 4.0,
    ];
    let b = [
        a[0] / 4.0,
        a[0] / 2.0 + a[1] / 6.0,
        0.75 * a[0] + a[1] / 2.0 + a[2] / 4.0,
        a[0] + a[1] + a[2] + a[3],
    ];
    let (most, least) = b
        .iter()
        .fold((0.0_f64, 0.0_f64), |(hi, lo), &x| (hi.max(x), lo.min(x)));
    let margin = 1e-9 * (a.iter().map(|x| x.abs()).sum::<f64>() + high.abs() + low.abs());
    most + margin >= high || least - margin <= low
}

/// The instants inside each knot interval where the control of first knot value `rate` and interior values
/// `own` changes sign, with its slope there.
fn extremes(basis: &SplineBasis, rate: f64, own: &[f64]) -> Vec<(f64, f64)> {
    let knots = basis.knots();
    let mut out = Vec::new();
    for i in 0..knots.len() - 1 {
        let piece = basis.piece_from(rate, own, i);
        let (roots, count) = sign_changes(&piece, 0.0, knots[i + 1] - knots[i]);
        for &s in &roots[..count] {
            let slope = piece_derivative(&piece, s);
            if slope != 0.0 {
                out.push((knots[i] + s, slope));
            }
        }
    }
    out
}

/// `per_interval` equally spaced times in each knot interval, its knots among them, the flight's ends not
/// (the positions there are the start and the target, fixed).
pub(crate) fn sample_times(basis: &SplineBasis, per_interval: usize) -> Vec<f64> {
    let knots = basis.knots();
    let mut times = Vec::new();
    if per_interval == 0 {
        return times;
    }
    for i in 0..knots.len() - 1 {
        let h = knots[i + 1] - knots[i];
        times.extend((0..per_interval).map(|m| knots[i] + h * m as f64 / per_interval as f64));
    }
    times.remove(0);
    times
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controls::spline::piece_integral;

    #[test]
    fn a_piece_whose_swing_is_said_to_stay_within_stays_within() {
        // Pseudo-random cubics on pieces of several lengths, against their integrals densely sampled.
        let mut seed = 12_345_u64;
        let mut next = || {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut skipped = 0;
        for _ in 0..2000 {
            let piece = [
                10.0 * next(),
                200.0 * next(),
                3000.0 * next(),
                20_000.0 * next(),
            ];
            let h = 0.02 + 0.2 * next().abs();
            let (most, least) = (0..=2000)
                .map(|i| piece_integral(&piece, h * f64::from(i) / 2000.0))
                .fold((0.0_f64, 0.0_f64), |(hi, lo), p| (hi.max(p), lo.min(p)));
            // A bound just inside the swing is reached.
            if most > 0.0 {
                assert!(
                    swing_reaches(&piece, h, (0.999 * most, -1e9)),
                    "{piece:?} {h}"
                );
            }
            if least < 0.0 {
                assert!(
                    swing_reaches(&piece, h, (1e9, 0.999 * least)),
                    "{piece:?} {h}"
                );
            }
            // Bounds about the swing's own size: where the swing is said to stay within, every sample does.
            let size = most - least;
            let (high, low) = (size * (0.5 + next().abs()), -size * (0.5 + next().abs()));
            if !swing_reaches(&piece, h, (high, low)) {
                assert!(most < high && least > low, "{piece:?} {h}");
                skipped += 1;
            }
        }
        // The bound is tight enough to leave many such pieces out.
        assert!(skipped > 500, "{skipped}");
    }
}
