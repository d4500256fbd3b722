//! The joints' motion of a plan in force: each joint's rate as cubic pieces on the plan's knots, from the
//! flight time the plan began, and the positions they integrate to, so that the servos' reference between
//! ticks is exact at any instant. The same for two joints and for a tree's k.

use crate::controls::spline::{piece_integral, piece_product_integral, piece_value, Piece};

/// The motion of a plan in force from `start` (s, flight time) on.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// The flight time at which the plan began: its problem's time 0.
    pub start: f64,
    /// The plan's energy over its whole time.
    pub energy: f64,
    /// The knots in the plan's own time, `0 = t_0 < ... < t_N = duration`.
    knots: Vec<f64>,
    /// Per joint, its rate's pieces, one per interval.
    pieces: Vec<Vec<Piece>>,
    /// Per joint, its position at each knot: the start plus the integrals of the pieces before it.
    origin: Vec<Vec<f64>>,
}

impl Motion {
    /// The motion whose joints start at `positions` and move at the rates `pieces` (per joint, one per
    /// interval of `knots`), in force from flight time `start`; `energy` is its plan's.
    pub fn new(
        start: f64,
        knots: Vec<f64>,
        pieces: Vec<Vec<Piece>>,
        positions: &[f64],
        energy: f64,
    ) -> Self {
        let origin = pieces
            .iter()
            .zip(positions)
            .map(|(own, &at_start)| {
                let mut at = Vec::with_capacity(knots.len());
                at.push(at_start);
                for (p, w) in own.iter().zip(knots.windows(2)) {
                    at.push(at[at.len() - 1] + piece_integral(p, w[1] - w[0]));
                }
                at
            })
            .collect();
        Self {
            start,
            energy,
            knots,
            pieces,
            origin,
        }
    }

    /// The interval holding flight time `t`, the first or last one outside the plan, and the time into it.
    fn interval(&self, t: f64) -> (usize, f64) {
        let s = t - self.start;
        let inner = &self.knots[1..self.knots.len() - 1];
        let i = inner.partition_point(|&k| k <= s);
        (i, s - self.knots[i])
    }

    /// The joints' positions `r` and rates `u` at flight time `t`, exactly from the cubic pieces.
    pub fn at(&self, t: f64) -> (Vec<f64>, Vec<f64>) {
        let (i, local) = self.interval(t);
        let r = self
            .pieces
            .iter()
            .zip(&self.origin)
            .map(|(p, o)| o[i] + piece_integral(&p[i], local))
            .collect();
        let u = self
            .pieces
            .iter()
            .map(|p| piece_value(&p[i], local))
            .collect();
        (r, u)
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
            for own in &self.pieces {
                let p = &own[i];
                total += piece_product_integral(p, p, w[1] - w[0])
                    - piece_product_integral(p, p, skipped);
            }
        }
        total
    }

    /// The rates of this plan at the flight times `times`, one joint's after the other: a warm start for a
    /// plan whose interior knots are there.
    pub fn controls_at(&self, times: &[f64]) -> Vec<f64> {
        let rates: Vec<Vec<f64>> = times.iter().map(|&t| self.at(t).1).collect();
        (0..self.pieces.len())
            .flat_map(|j| rates.iter().map(move |u| u[j]))
            .collect()
    }
}
