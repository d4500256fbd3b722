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
    /// acceleration.
    pub row: Vec<f64>,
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
        let n = basis.len();
        let mut rows = Vec::new();
        // The sample times' rows `Phi(t)` (and the first knot value's integral), the same for every joint and
        // bound: computed once, not per joint and bound.
        let samples: Vec<(f64, Vec<f64>, f64)> = sample_times(basis, per_interval)
            .into_iter()
            .map(|t| (t, integrals_at(basis, t), first_integral_at(basis, t)))
            .collect();
        for (j, range) in self.ranges.iter().enumerate() {
            let Some((low, high)) = *range else { continue };
            let own = &values[j * n..(j + 1) * n];
            let rate = self.start_rate(j);
            let extremes = extremes(basis, rate, own);
            for (sign, bound) in [(1.0, high), (-1.0, low)] {
                let near = -NEAR * (high - low);
                // The row at `time` (`Phi(time)` and the first knot value's integral there), kept where it is
                // near its bound.
                let mut push = |time: f64, row: &[f64], first: f64, envelope: Option<Envelope>| {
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
                            row: row.to_vec(),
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
                    let (row, first) = (integrals_at(basis, time), first_integral_at(basis, time));
                    push(time, &row, first, Some(Envelope { phi, weight }));
                }
                let spacing = self.duration / (self.intervals * per_interval.max(1)) as f64;
                for (time, row, first) in &samples {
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
                if at_knot + reach >= high || at_knot - reach <= low {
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
