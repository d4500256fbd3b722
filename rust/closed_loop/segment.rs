//! A plan in force: the knot values a (re)plan found, from the flight time it began, with its controls' cubic
//! pieces and the joints' positions they integrate to, so that the servos' reference between ticks is exact
//! at any instant.

use crate::controls::spline::{
    piece_derivative, piece_integral, piece_product_integral, piece_value, Piece,
};
use crate::controls::Controls;
use crate::error::{HoprsError, Result};
use crate::planning::problem::definition::Problem;
use crate::planning::problem::objective::Planner;

/// A plan in force from `start` [s, flight time] on.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// The flight time at which the plan began: its problem's time 0.
    pub start: f64,
    /// The plan's problem (its start, momentum, first knot values and the time left).
    pub problem: Problem,
    /// The plan's knot values, `u1`'s then `u2`'s.
    pub params: Vec<f64>,
    /// The plan's energy over its whole time.
    pub energy: f64,
    /// The knots in the plan's own time, `0 = t_0 < ... < t_N = duration`.
    knots: Vec<f64>,
    /// Each control's pieces, one per interval.
    pieces: [Vec<Piece>; 2],
    /// `psi`, `l` at each knot: the start plus the integrals of the pieces before it.
    origin: [Vec<f64>; 2],
}

impl Segment {
    /// The plan `params` of `planner`'s problem, in force from flight time `start`.
    pub fn new(start: f64, planner: &Planner, params: Vec<f64>) -> Result<Self> {
        let Controls::Spline(basis) = planner.basis() else {
            return Err(HoprsError::invalid(
                "Problem.basis",
                "\"spline\" to replan (a replan starts from the current control)",
                "fourier",
            ));
        };
        let (v1, v2) = planner.split(&params);
        let pieces = [(0, v1), (1, v2)]
            .map(|(k, values)| basis.control_spline(Some(k), values).pieces().to_vec());
        let knots = basis.knots().to_vec();
        let problem = planner.problem().clone();
        let origin = [0, 1].map(|c| {
            let mut at = Vec::with_capacity(knots.len());
            at.push(problem.start[c]);
            for (p, w) in pieces[c].iter().zip(knots.windows(2)) {
                at.push(at[at.len() - 1] + piece_integral(p, w[1] - w[0]));
            }
            at
        });
        Ok(Self {
            start,
            energy: planner.energy(&params),
            problem,
            params,
            knots,
            pieces,
            origin,
        })
    }

    /// The interval holding plan time `s`, the first or last one outside `[0, T]`.
    fn interval(&self, s: f64) -> usize {
        let inner = &self.knots[1..self.knots.len() - 1];
        inner.partition_point(|&k| k <= s)
    }

    /// `(psi, l, u1, u2)` at flight time `t`, exactly from the cubic pieces.
    pub fn at(&self, t: f64) -> [f64; 4] {
        let s = t - self.start;
        let i = self.interval(s);
        let local = s - self.knots[i];
        let [p1, p2] = [&self.pieces[0][i], &self.pieces[1][i]];
        [
            self.origin[0][i] + piece_integral(p1, local),
            self.origin[1][i] + piece_integral(p2, local),
            piece_value(p1, local),
            piece_value(p2, local),
        ]
    }

    /// `(u1', u2')` at flight time `t`.
    pub fn accelerations(&self, t: f64) -> [f64; 2] {
        let s = t - self.start;
        let i = self.interval(s);
        let local = s - self.knots[i];
        [0, 1].map(|c| piece_derivative(&self.pieces[c][i], local))
    }

    /// `integral |u|^2 dt` of this plan from flight time `t` to its end, exact.
    pub fn energy_from(&self, t: f64) -> f64 {
        let s = t - self.start;
        if s <= 0.0 {
            return self.energy;
        }
        let mut total = 0.0;
        for (i, w) in self.knots.windows(2).enumerate() {
            if w[1] <= s {
                continue;
            }
            let skipped = (s - w[0]).max(0.0);
            for c in 0..2 {
                let p = &self.pieces[c][i];
                total += piece_product_integral(p, p, w[1] - w[0])
                    - piece_product_integral(p, p, skipped);
            }
        }
        total
    }

    /// The controls of this plan at the flight times `times`, `u1`'s then `u2`'s: a warm start for a plan
    /// whose interior knots are there.
    pub fn controls_at(&self, times: &[f64]) -> Vec<f64> {
        let values: Vec<[f64; 4]> = times.iter().map(|&t| self.at(t)).collect();
        values
            .iter()
            .map(|v| v[2])
            .chain(values.iter().map(|v| v[3]))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::problem::definition::Problem;

    fn segment() -> Segment {
        let planner = Planner::new(Problem::default()).expect("the paper's problem");
        let params = vec![0.3, -0.2, 0.1, 0.05, 0.02, -0.04, 0.06, -0.01];
        Segment::new(1.5, &planner, params).expect("a spline plan")
    }

    #[test]
    #[allow(clippy::float_cmp)] // at its start a plan is exactly its problem's start, at rest
    fn starts_where_its_problem_starts_and_ends_at_rest() {
        let s = segment();
        let [psi, l, u1, u2] = s.at(1.5);
        assert_eq!([psi, l, u1, u2], [0.0, 0.0, 0.0, 0.0]);
        let [_, _, u1, u2] = s.at(6.5);
        assert!(u1.abs() < 1e-15 && u2.abs() < 1e-15);
    }

    #[test]
    fn positions_are_the_integrals_of_the_rates() {
        // Simpson's rule is exact on a cubic: on [2, 3.3], split at the knot 2.5 (flight time).
        let s = segment();
        let simpson = |lo: f64, hi: f64, c: usize| {
            (hi - lo) / 6.0 * (s.at(lo)[c] + 4.0 * s.at(0.5 * (lo + hi))[c] + s.at(hi)[c])
        };
        for c in 0..2 {
            let moved = s.at(3.3)[c] - s.at(2.0)[c];
            let integral = simpson(2.0, 2.5, c + 2) + simpson(2.5, 3.3, c + 2);
            assert!((moved - integral).abs() < 1e-14, "{moved} {integral}");
        }
    }

    #[test]
    #[allow(clippy::float_cmp)] // at its start the energy left is the plan's own, unchanged
    fn the_energy_left_is_the_whole_energy_at_the_start_and_shrinks_to_zero() {
        let s = segment();
        assert_eq!(s.energy_from(1.5), s.energy);
        assert!((s.energy_from(6.5)).abs() < 1e-15);
        assert!(s.energy > 0.0);
        assert!(s.energy_from(3.0) < s.energy && s.energy_from(3.0) > s.energy_from(4.0));
    }
}
