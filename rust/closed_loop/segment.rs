//! A two-joint plan in force: the knot values a (re)plan found, from the flight time it began, with the
//! hip's and the leg's motion they make ([`Motion`]).

use crate::closed_loop::horizon::Planned;
use crate::closed_loop::motion::Motion;
use crate::controls::Controls;
use crate::error::{HoprsError, Result};
use crate::planning::problem::definition::Problem;
use crate::planning::problem::objective::Planner;

/// A plan in force from `motion.start` (s, flight time) on.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// The plan's problem (its start, momentum, first knot values and the time left).
    pub problem: Problem,
    /// The plan's knot values, `u1`'s then `u2`'s.
    pub params: Vec<f64>,
    /// The hip's and the leg's motion.
    pub motion: Motion,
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
            .into_iter()
            .map(|(k, values)| basis.control_spline(Some(k), values).pieces().to_vec())
            .collect();
        let problem = planner.problem().clone();
        let motion = Motion::new(
            start,
            basis.knots().to_vec(),
            pieces,
            &[problem.start.x, problem.start.y],
            planner.energy(&params),
        );
        Ok(Self {
            problem,
            params,
            motion,
        })
    }

    /// `(psi, l, u1, u2)` at flight time `t`, exactly from the cubic pieces.
    pub fn at(&self, t: f64) -> [f64; 4] {
        let (r, u) = self.motion.at(t);
        [r[0], r[1], u[0], u[1]]
    }
}

impl Planned for Segment {
    fn motion(&self) -> &Motion {
        &self.motion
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
        let m = &s.motion;
        assert_eq!(m.energy_from(1.5), m.energy);
        assert!((m.energy_from(6.5)).abs() < 1e-15);
        assert!(m.energy > 0.0);
        assert!(m.energy_from(3.0) < m.energy && m.energy_from(3.0) > m.energy_from(4.0));
    }
}
