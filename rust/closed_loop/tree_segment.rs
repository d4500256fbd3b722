//! A tree's plan in force: the knot values a (re)plan of a [`TreeProblem`] found, from the flight time it
//! began, with every joint's motion they make ([`Motion`]; the two-joint
//! [`Segment`](crate::closed_loop::segment::Segment) for k joints).

use crate::closed_loop::horizon::Planned;
use crate::closed_loop::motion::Motion;
use crate::controls::spline::Piece;
use crate::error::Result;
use crate::planning::problem::tree::TreeProblem;

/// A tree's plan in force from `motion.start` (s, flight time) on.
#[derive(Debug, Clone)]
pub struct TreeSegment {
    /// The plan's problem (its start, momentum, first knot values and the time left).
    pub problem: TreeProblem,
    /// The plan's knot values, one joint's after the other.
    pub params: Vec<f64>,
    /// Every joint's motion.
    pub motion: Motion,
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
        let energy = problem.controls(&basis, &params).energy();
        let motion = Motion::new(start, knots, pieces, &problem.start[..k], energy);
        Ok(Self {
            problem: problem.clone(),
            params,
            motion,
        })
    }
}

impl Planned for TreeSegment {
    fn motion(&self) -> &Motion {
        &self.motion
    }
}
