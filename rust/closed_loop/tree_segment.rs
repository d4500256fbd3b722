//! A tree's plan in force: the knot values a (re)plan of a [`TreeProblem`] found, from the flight time it
//! began, with every joint's cubic pieces and the positions they integrate to, so that the servos' reference
//! between ticks is exact at any instant (the two-joint [`Segment`](crate::closed_loop::segment::Segment) for
//! k joints).

use crate::controls::spline::{
    piece_derivative, piece_integral, piece_product_integral, piece_value, Piece,
};
use crate::error::Result;
use crate::planning::problem::tree::TreeProblem;

/// A tree's plan in force from `start` [s, flight time] on.
#[derive(Debug, Clone)]
pub struct TreeSegment {
    /// The flight time at which the plan began: its problem's time 0.
    pub start: f64,
    /// The plan's problem (its start, momentum, first knot values and the time left).
    pub problem: TreeProblem,
    /// The plan's knot values, one joint's after the other.
    pub params: Vec<f64>,
    /// The plan's energy over its whole time.
    pub energy: f64,
    /// The knots in the plan's own time, `0 = t_0 < ... < t_N = duration`.
    knots: Vec<f64>,
    /// Per joint, its rate's pieces, one per interval.
    pieces: Vec<Vec<Piece>>,
    /// Per joint, its position at each knot: the start plus the integrals of the pieces before it.
    origin: Vec<Vec<f64>>,
}

impl TreeSegment {
    /// The plan `params` of `problem`, in force from flight time `start`.
    pub fn new(start: f64, problem: &TreeProblem, params: Vec<f64>) -> Result<Self> {
        let basis = problem.basis()?;
        let (k, n) = (problem.tree.joints(), basis.len());
        let knots = basis.knots().to_vec();
        let intervals = knots.len() - 1;
        let pieces: Vec<Vec<Piece>> = (0..k)
            .map(|j| {
                let own = &params[j * n..(j + 1) * n];
                (0..intervals)
                    .map(|i| basis.piece_from(problem.start_rate(j), own, i))
                    .collect()
            })
            .collect();
        let origin = pieces
            .iter()
            .enumerate()
            .map(|(j, own)| {
                let mut at = Vec::with_capacity(knots.len());
                at.push(problem.start[j]);
                for (p, w) in own.iter().zip(knots.windows(2)) {
                    at.push(at[at.len() - 1] + piece_integral(p, w[1] - w[0]));
                }
                at
            })
            .collect();
        let energy = problem.controls(&basis, &params).energy();
        Ok(Self {
            start,
            problem: problem.clone(),
            params,
            energy,
            knots,
            pieces,
            origin,
        })
    }

    /// The interval holding plan time `s`, the first or last one outside `[0, T]`, and the time into it.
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

    /// The joints' accelerations `u'` at flight time `t`.
    pub fn accelerations(&self, t: f64) -> Vec<f64> {
        let (i, local) = self.interval(t);
        self.pieces
            .iter()
            .map(|p| piece_derivative(&p[i], local))
            .collect()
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

    /// The rates of this plan at the flight times `times`, one joint's after the other: a warm start for a plan
    /// whose interior knots are there.
    pub fn controls_at(&self, times: &[f64]) -> Vec<f64> {
        let rates: Vec<Vec<f64>> = times.iter().map(|&t| self.at(t).1).collect();
        (0..self.pieces.len())
            .flat_map(|j| rates.iter().map(move |u| u[j]))
            .collect()
    }
}
