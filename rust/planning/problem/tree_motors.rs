//! A tree's speed and acceleration bounds as linear rows in the knot values (SPEC, "Any planar tree"; the
//! two-joint robot's `Limits.speed` and `Limits.acceleration` in [`crate::planning::problem::limits`]).
//!
//! Joint `j`'s rate `u_j(t) = s_j phi_0(t) + phi(t)^T lambda_j` is a cubic on each knot interval and its slope
//! `du_j/dt` a quadratic: both are linear in the knot values, so a bound `|f(t)| <= b` is a pair of linear
//! inequalities at each instant, held at every instant where they hold at the knots and at each piece's
//! interior extremes (where `f'` changes sign: the roots of the quadratic `u_j'` for a speed, of the linear
//! `u_j''` for an acceleration). At a moving extreme `t*` the bound's value function `V(lambda) = f(t*(lambda))`
//! has the gradient `row(t*)` and the Hessian `a a^T / |f''(t*)|`, `a = d f'(t*) / d lambda` (the envelope
//! theorem, as for the ranges in [`crate::planning::problem::tree_ranges`]). The rate is pinned at both ends
//! (`u_j(t_0) = s_j`, which `validate` holds within the bound, and `u_j(t_N) = 0`); its slope is free at both,
//! so an acceleration's rows include `t_0` and `t_N`.

use crate::controls::basis::SplineBasis;
use crate::controls::roots::{sign_changes, sign_changes_fast};
use crate::controls::spline::{piece_derivative, piece_value, Piece};
use crate::planning::problem::tree::TreeProblem;
use crate::planning::problem::tree_ranges::{Envelope, Quantity, RangeRow, RangeSamples, NEAR};

/// `f` of a piece `p` whose control is `u`: `u(s)` for a speed, `u'(s)` for an acceleration.
fn value(quantity: Quantity, p: &Piece, s: f64) -> f64 {
    match quantity {
        Quantity::Speed => piece_value(p, s),
        _ => piece_derivative(p, s),
    }
}

/// `f'` of a piece as a polynomial of degree at most 3: its sign changes are `f`'s interior extremes.
fn slope(quantity: Quantity, p: &Piece) -> Piece {
    match quantity {
        Quantity::Speed => [p[1], 2.0 * p[2], 3.0 * p[3], 0.0],
        _ => [2.0 * p[2], 6.0 * p[3], 0.0, 0.0],
    }
}

/// `f''` of a piece at `s`.
fn curve(quantity: Quantity, p: &Piece, s: f64) -> f64 {
    match quantity {
        Quantity::Speed => 2.0 * p[2] + 6.0 * p[3] * s,
        _ => 6.0 * p[3],
    }
}

/// The coefficients of `f` at `s` of knot interval `interval` over a joint's knot values, and the part of its
/// first knot value (`f` of `phi_0`).
pub fn motor_row(
    basis: &SplineBasis,
    quantity: Quantity,
    interval: usize,
    s: f64,
) -> (Vec<f64>, f64) {
    let row = (0..basis.len())
        .map(|m| value(quantity, basis.cardinal_piece(m, interval), s))
        .collect();
    (row, value(quantity, basis.first_piece(interval), s))
}

/// The knot intervals and times within them where a quantity's rows sit at fixed times: `per_interval`
/// equally spaced in each interval, the knots among them; `t_0` and `t_N` for an acceleration only (a rate is
/// pinned there).
pub fn motor_samples(
    basis: &SplineBasis,
    quantity: Quantity,
    per_interval: usize,
) -> Vec<(usize, f64)> {
    let knots = basis.knots();
    let last = knots.len() - 2;
    let mut out = Vec::new();
    for i in 0..=last {
        let h = knots[i + 1] - knots[i];
        for m in 0..per_interval.max(1) {
            if i > 0 || m > 0 || quantity == Quantity::Acceleration {
                out.push((i, h * m as f64 / per_interval.max(1) as f64));
            }
        }
    }
    if quantity == Quantity::Acceleration {
        out.push((last, knots[last + 1] - knots[last]));
    }
    out
}

impl TreeProblem {
    /// Every bound on a joint's speed or acceleration: `(joint, quantity, bound)`, speeds first.
    pub fn motors(&self) -> Vec<(usize, Quantity, f64)> {
        let bounds = |quantity, of: &[Option<f64>]| {
            of.iter()
                .enumerate()
                .filter_map(move |(j, b)| b.map(|b| (j, quantity, b)))
                .collect::<Vec<_>>()
        };
        let mut out = bounds(Quantity::Speed, &self.speeds);
        out.extend(bounds(Quantity::Acceleration, &self.accelerations));
        out
    }

    /// Every limit row near its bound at `values`: the ranges' ([`TreeProblem::range_rows`]), then the
    /// speeds' and accelerations' ([`TreeProblem::motor_rows`]).
    pub fn limit_rows(
        &self,
        basis: &SplineBasis,
        values: &[f64],
        per_interval: usize,
    ) -> Vec<RangeRow> {
        self.limit_rows_at(basis, values, &RangeSamples::new(basis, per_interval))
    }

    /// [`TreeProblem::limit_rows`] with the ranges' sample rows `samples` formed before (for `basis`).
    pub fn limit_rows_at(
        &self,
        basis: &SplineBasis,
        values: &[f64],
        samples: &RangeSamples,
    ) -> Vec<RangeRow> {
        let mut rows = self.range_rows_at(basis, values, samples);
        rows.extend(self.motor_rows(basis, values, samples.per_interval()));
        rows
    }

    /// The rows of every speed and acceleration bound near it at `values`: one at each of the quantity's
    /// highest (lowest) points for the high (low) bound, with its [`Envelope`], and one at each of
    /// `per_interval` fixed times per interval ([`motor_samples`]) not within half a spacing of such a point.
    pub fn motor_rows(
        &self,
        basis: &SplineBasis,
        values: &[f64],
        per_interval: usize,
    ) -> Vec<RangeRow> {
        let (n, knots) = (basis.len(), basis.knots());
        let spacing = self.duration / (self.intervals * per_interval.max(1)) as f64;
        let mut rows = Vec::new();
        for (j, quantity, bound) in self.motors() {
            let own = &values[j * n..(j + 1) * n];
            let rate = self.start_rate(j);
            let extremes = motor_extremes(basis, quantity, rate, own);
            for (sign, limit) in [(1.0, bound), (-1.0, -bound)] {
                let mut push = |interval: usize, s: f64, envelope: Option<Envelope>| {
                    let (row, first) = motor_row(basis, quantity, interval, s);
                    let f = row.iter().zip(own).map(|(r, v)| r * v).sum::<f64>() + rate * first;
                    let breach = sign * (f - limit);
                    if breach >= -NEAR * 2.0 * bound {
                        rows.push(RangeRow {
                            joint: j,
                            quantity,
                            time: knots[interval] + s,
                            row: row.into(),
                            breach,
                            sign,
                            envelope,
                        });
                    }
                };
                // A highest point has f'' < 0: sign * f'' < 0 picks the high bound's extremes, and the low's.
                let moving: Vec<&(usize, f64, f64)> = extremes
                    .iter()
                    .filter(|&&(.., curve)| sign * curve < 0.0)
                    .collect();
                for &&(interval, s, curve) in &moving {
                    let phi = (0..n)
                        .map(|m| {
                            let c = basis.cardinal_piece(m, interval);
                            piece_value(&slope(quantity, c), s)
                        })
                        .collect();
                    push(
                        interval,
                        s,
                        Some(Envelope {
                            phi,
                            weight: 1.0 / curve.abs(),
                        }),
                    );
                }
                for (interval, s) in motor_samples(basis, quantity, per_interval) {
                    let time = knots[interval] + s;
                    if !moving
                        .iter()
                        .any(|&&(i, t, _)| (knots[i] + t - time).abs() < spacing / 2.0)
                    {
                        push(interval, s, None);
                    }
                }
            }
        }
        rows
    }

    /// Each speed and acceleration bound's breaches `(high, low)` at `values`: how far the quantity's highest
    /// point lies above `b` and its lowest below `-b` (negative where it holds), from its values at the knots
    /// and at each piece's interior extremes ([`sign_changes_fast`]: the quantity is flat there).
    pub fn motor_breaches(
        &self,
        basis: &SplineBasis,
        values: &[f64],
        mut each: impl FnMut(f64, f64),
    ) {
        let (n, knots) = (basis.len(), basis.knots());
        for (j, quantity, bound) in self.motors() {
            let own = &values[j * n..(j + 1) * n];
            let rate = self.start_rate(j);
            let first = value(quantity, &basis.piece_from(rate, own, 0), 0.0);
            let (mut highest, mut lowest) = (first, first);
            for i in 0..knots.len() - 1 {
                let piece = basis.piece_from(rate, own, i);
                let h = knots[i + 1] - knots[i];
                let (roots, count) = sign_changes_fast(&slope(quantity, &piece), 0.0, h);
                for s in roots[..count].iter().copied().chain([h]) {
                    let f = value(quantity, &piece, s);
                    (highest, lowest) = (highest.max(f), lowest.min(f));
                }
            }
            each(highest - bound, -bound - lowest);
        }
    }
}

/// The interior extremes of a quantity of the control of first knot value `rate` and interior values `own`:
/// `(interval, s, f''(s))` where `f'` changes sign.
fn motor_extremes(
    basis: &SplineBasis,
    quantity: Quantity,
    rate: f64,
    own: &[f64],
) -> Vec<(usize, f64, f64)> {
    let knots = basis.knots();
    let mut out = Vec::new();
    for i in 0..knots.len() - 1 {
        let piece = basis.piece_from(rate, own, i);
        let (roots, count) = sign_changes(&slope(quantity, &piece), 0.0, knots[i + 1] - knots[i]);
        for &s in &roots[..count] {
            let c = curve(quantity, &piece, s);
            if c != 0.0 {
                out.push((i, s, c));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controls::spline::Spline;
    use crate::dynamics::tree::{JointKind, Link, PlanarTree, TreeJoint};

    /// A base and two hinges in a chain, with a speed bound on the first joint, an acceleration bound on the
    /// second, and the first moving at the start.
    fn problem() -> TreeProblem {
        let hinge = |parent, anchor| TreeJoint {
            parent,
            kind: JointKind::Hinge { anchor, sign: 1.0 },
        };
        let link = |mass, inertia, centre| Link {
            mass,
            inertia,
            centre,
        };
        let tree = PlanarTree::new(
            vec![hinge(None, [0.0, 0.1]), hinge(Some(0), [-0.3, 0.1])],
            vec![
                link(5.0, 0.1, [0.0, 0.0]),
                link(1.0, 0.01, [-0.15, 0.1]),
                link(0.5, 0.005, [-0.45, 0.1]),
            ],
        )
        .unwrap();
        TreeProblem {
            tree,
            duration: 0.5,
            intervals: 5,
            start: vec![0.0, -0.5, 0.0],
            target: vec![0.2, -0.3, 0.05],
            start_controls: vec![0.4, 0.0],
            momentum: 0.0,
            ranges: vec![None, None],
            speeds: vec![Some(1.0), None],
            accelerations: vec![None, Some(20.0)],
            steps: 100,
        }
    }

    /// Joint `j`'s rate as a natural spline through its start rate, its knot values and zero.
    fn rate(problem: &TreeProblem, basis: &SplineBasis, values: &[f64], j: usize) -> Spline {
        let n = basis.len();
        let mut through = vec![problem.start_rate(j)];
        through.extend_from_slice(&values[j * n..(j + 1) * n]);
        through.push(0.0);
        Spline::natural(basis.knots(), &through).unwrap()
    }

    const VALUES: [f64; 8] = [1.05, -0.9, 0.9, -0.85, -1.0, 1.5, 0.5, -1.2];

    #[test]
    fn every_row_is_its_quantity_at_its_time_and_the_breaches_its_extremes() {
        let problem = problem();
        let basis = problem.basis().unwrap();
        let rows = problem.motor_rows(&basis, &VALUES, 8);
        assert!(rows
            .iter()
            .any(|r| r.quantity == Quantity::Speed && r.envelope.is_some()));
        assert!(rows.iter().any(|r| r.quantity == Quantity::Acceleration));
        for row in &rows {
            let spline = rate(&problem, &basis, &VALUES, row.joint);
            let (f, bound) = match row.quantity {
                Quantity::Speed => (spline.value(row.time), 1.0),
                _ => (spline.derivative(row.time), 20.0),
            };
            assert!(
                (row.breach - row.sign * (f - row.sign * bound)).abs() < 1e-12,
                "{row:?}"
            );
        }
        let mut breaches = Vec::new();
        problem.motor_breaches(&basis, &VALUES, |high, low| breaches.push((high, low)));
        for (b, (j, quantity, bound)) in problem.motors().into_iter().enumerate() {
            let spline = rate(&problem, &basis, &VALUES, j);
            let (mut highest, mut lowest) = (f64::NEG_INFINITY, f64::INFINITY);
            for i in 0..=100_000 {
                let t = problem.duration * f64::from(i) / 100_000.0;
                let f = match quantity {
                    Quantity::Speed => spline.value(t),
                    _ => spline.derivative(t),
                };
                (highest, lowest) = (highest.max(f), lowest.min(f));
            }
            let (high, low) = breaches[b];
            // Exact at the extremes: at least the sampled ones' and within the samples' spacing of them.
            assert!(high >= highest - bound - 1e-12 && high <= highest - bound + 1e-6);
            assert!(low >= -bound - lowest - 1e-12 && low <= -bound - lowest + 1e-6);
        }
    }

    #[test]
    fn an_envelope_is_the_change_of_its_rows_gradient_as_the_extreme_moves() {
        let problem = problem();
        let basis = problem.basis().unwrap();
        let n = basis.len();
        let at_extreme = |values: &[f64], quantity: Quantity, sign: f64| {
            problem
                .motor_rows(&basis, values, 8)
                .into_iter()
                .find(|r| {
                    r.quantity == quantity
                        && r.sign.total_cmp(&sign).is_eq()
                        && r.envelope.is_some()
                })
                .unwrap()
        };
        for (quantity, joint) in [(Quantity::Speed, 0), (Quantity::Acceleration, 1)] {
            for sign in [1.0, -1.0] {
                let row = at_extreme(&VALUES, quantity, sign);
                let envelope = row.envelope.clone().unwrap();
                for m in 0..n {
                    let eps = 1e-6;
                    let moved = |by: f64| {
                        let mut v = VALUES;
                        v[joint * n + m] += by;
                        at_extreme(&v, quantity, sign).row
                    };
                    let (up, down) = (moved(eps), moved(-eps));
                    for p in 0..n {
                        let change = sign * (up[p] - down[p]) / (2.0 * eps);
                        let expected = envelope.weight * envelope.phi[p] * envelope.phi[m];
                        assert!(
                            (change - expected).abs() < 1e-5 * (1.0 + expected.abs()),
                            "{quantity:?} {sign} {m} {p}: {change} vs {expected}"
                        );
                    }
                }
            }
        }
    }
}
