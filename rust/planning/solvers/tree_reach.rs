//! The reach of `theta(T)` within a tree's ranges: its highest and lowest value over the motions that meet
//! every joint's end and hold every joint's range at every instant, each found by SQP ascent from many starts
//! (the swarms' bests); a target beyond it is refused with the range found.
//!
//! From a start (which meets the end rows) a restoration step first puts the motion within the ranges (the
//! nearest one in the energy's metric, the rows at the samples and the moving extremes). Then each step
//! solves `max s (g^T d + d^T H d / 2) - tau d^T G d` (`s = +-1`, `g` and `H` `theta(T)`'s exact gradient and
//! Hessian) subject to the end rows and the range rows: `tau` grows where the model is not concave or a step
//! does not gain, and shrinks where it does, a trust region in the energy's metric.

use nalgebra::{DMatrix, DVector};

use crate::controls::basis::SplineBasis;
use crate::error::Result;
use crate::planning::problem::tree::TreeProblem;
use crate::planning::solvers::tree_program::{
    carried, envelope_hessian, pressed, program, range_matrix, restored, Pressed,
};

/// `theta(T)`'s extremes within the ranges found from `starts`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TreeReach {
    /// The lowest `theta(T)` of a motion within the ranges (rad).
    pub low: f64,
    /// The highest.
    pub high: f64,
    /// The starts that reached a motion within the ranges.
    pub starts: usize,
}

/// A motion within the ranges to this (in the joint's unit).
const HELD: f64 = 1e-10;

/// Sample times per knot interval of the range rows beside the extremes.
const SAMPLES: usize = 8;

/// Most ascent steps from one start.
const MAX_STEPS: usize = 60;

/// The parts every step of one problem shares.
struct Ascent<'a> {
    problem: &'a TreeProblem,
    basis: SplineBasis,
    ends: DMatrix<f64>,
    metric: DMatrix<f64>,
}

impl Ascent<'_> {
    /// `x` moved within the limits by the least change in the energy's metric (a few steps: the rows at the
    /// extremes move), or `None` where no motion meets them from there.
    fn restored(&self, x: DVector<f64>) -> Option<DVector<f64>> {
        restored(
            self.problem,
            &self.basis,
            (&self.ends, &self.metric),
            x,
            (5, SAMPLES, HELD),
        )
    }

    /// `s theta(T)` at `x`, with its gradient and Hessian.
    fn theta(&self, x: &DVector<f64>, s: f64) -> (f64, DVector<f64>, DMatrix<f64>) {
        let k = self.problem.tree.joints();
        let flight = self
            .problem
            .controls(&self.basis, x.as_slice())
            .fly(self.problem.steps, true);
        let hessian = flight
            .hessian
            .unwrap_or_else(|| DMatrix::zeros(x.len(), x.len()));
        (s * flight.final_state[k], flight.gradient * s, hessian * s)
    }

    /// The highest `s theta(T)` reached from `start` within the ranges, or `None` where none is reached.
    fn climb(&self, start: &[f64], s: f64) -> Option<f64> {
        let (d, n) = (self.problem.dimension(), self.basis.len());
        let mut x = self.restored(DVector::from_column_slice(start))?;
        let (mut value, mut gradient, mut hessian) = self.theta(&x, s);
        let mut tau = 1e-3 * (gradient.norm() / (self.metric.norm() + 1e-300)).max(1e-12);
        let spacing = self.problem.duration / (self.problem.intervals * SAMPLES) as f64;
        let mut last: Vec<Pressed> = Vec::new();
        for _ in 0..MAX_STEPS {
            let rows = self.problem.limit_rows(&self.basis, x.as_slice(), SAMPLES);
            let (e, f) = range_matrix(&rows, n, d);
            let keep = DVector::zeros(self.ends.nrows());
            // The bounds pressed at moving extremes curve the set the ascent climbs in: their envelopes'
            // curvature, weighted by the last step's multipliers, as the polish's Lagrangian has it.
            let envelopes = envelope_hessian(&rows, &carried(&rows, &last, spacing), n, d);
            let model = &self.metric * tau - &hessian + envelopes;
            let Some(step) = program(
                &model,
                &(&self.metric * tau),
                &(-&gradient),
                (&self.ends, &keep),
                (&e, &f),
            ) else {
                tau *= 4.0;
                continue;
            };
            last = pressed(&rows, &step.mu);
            let gain = gradient.dot(&step.d);
            if gain <= 1e-13 * (1.0 + value.abs()) {
                break;
            }
            match self.restored(&x + &step.d) {
                Some(next) => {
                    let (v, g, h) = self.theta(&next, s);
                    if v > value {
                        (x, value, gradient, hessian) = (next, v, g, h);
                        tau = (tau / 2.0).max(1e-12);
                        continue;
                    }
                    tau *= 4.0;
                }
                None => tau *= 4.0,
            }
            if tau > 1e12 {
                break;
            }
        }
        Some(value * s)
    }
}

/// The extremes of `theta(T)` within `problem`'s ranges reached from `starts` (each meeting the end rows).
pub fn tree_reach(problem: &TreeProblem, starts: &[Vec<f64>]) -> Result<TreeReach> {
    let basis = problem.basis()?;
    let (ends, _) = problem.end_rows(&basis);
    let ascent = Ascent {
        metric: problem.energy_hessian(&basis),
        ends,
        basis,
        problem,
    };
    let mut reach = TreeReach {
        low: f64::INFINITY,
        high: f64::NEG_INFINITY,
        starts: 0,
    };
    for start in starts {
        let (Some(high), Some(low)) = (ascent.climb(start, 1.0), ascent.climb(start, -1.0)) else {
            continue;
        };
        reach.starts += 1;
        reach.high = reach.high.max(high);
        reach.low = reach.low.min(low);
    }
    Ok(reach)
}
