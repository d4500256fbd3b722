//! A tree's replan whose warm-started polish stalled against its ranges, retried by the continuation in them
//! before any search: the two-joint [`replanned_within`](crate::planning::run::replan::replanned_within)
//! for k joints.

use crate::error::Result;
use crate::planning::problem::tree::TreeProblem;
use crate::planning::run::tree_plan::polish_tree_from;
use crate::planning::solvers::tree_continuation::tighten_tree;
use crate::planning::solvers::tree_polish::TreePolished;

/// `problem` polished from `initial` without its ranges, then the ranges closed in from ones that hold that
/// motion ([`tighten_tree`]), each polish within `max_iterations` SQP iterations. `None` where `problem` has
/// no range, or where either stalls.
pub fn replanned_tree_within(
    problem: &TreeProblem,
    initial: &[f64],
    max_iterations: usize,
) -> Result<Option<TreePolished>> {
    if problem.ranges.iter().all(Option::is_none) {
        return Ok(None);
    }
    let free = TreeProblem {
        ranges: vec![None; problem.ranges.len()],
        ..problem.clone()
    };
    let unlimited = polish_tree_from(&free, initial, max_iterations)?;
    if !unlimited.converged {
        return Ok(None);
    }
    tighten_tree(problem, &unlimited.params, max_iterations)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::tree::{JointKind, Link, PlanarTree, TreeJoint};
    use crate::planning::run::tree_plan::{plan_tree, TreeOptions};

    /// A knee leg shaped like `examples/knee_leg.xml` in the plane's `(z, x)`: a body, a thigh on a hip
    /// hinge, a shank on a knee hinge below it.
    fn knee_leg() -> PlanarTree {
        let hinge = |parent, anchor| TreeJoint {
            parent,
            kind: JointKind::Hinge { anchor, sign: 1.0 },
        };
        let link = |mass, inertia, centre| Link {
            mass,
            inertia,
            centre,
        };
        PlanarTree::new(
            vec![hinge(None, [-0.1, 0.0]), hinge(Some(0), [-0.5, 0.0])],
            vec![
                link(12.0, 0.3, [0.0, 0.0]),
                link(2.0, 0.03, [-0.3, 0.0]),
                link(1.0, 0.02, [-0.7, 0.0]),
            ],
        )
        .expect("a tree")
    }

    /// A turn whose optimum presses the knee against its range.
    fn problem() -> TreeProblem {
        TreeProblem {
            tree: knee_leg(),
            duration: 0.5,
            intervals: 5,
            start: vec![0.0, -0.8, 0.0],
            target: vec![0.3, -0.6, -0.16],
            start_controls: vec![0.0, 0.0],
            momentum: 0.0,
            ranges: vec![Some((-1.2, 1.2)), Some((-1.0, 0.0))],
            speeds: vec![None; 2],
            accelerations: vec![None; 2],
            steps: 200,
        }
    }

    #[test]
    fn the_continuation_in_the_ranges_ends_on_a_motion_within_them_no_cheaper_than_the_optimum() {
        let problem = problem();
        let searched = plan_tree(
            &problem,
            TreeOptions {
                seed: 0,
                starts: 4,
                parallel: false,
            },
        )
        .expect("a plan")
        .polished;
        assert!(
            searched.breach <= 1e-10 && searched.converged,
            "{searched:?}"
        );
        let initial = vec![0.0; problem.dimension()];
        let free = TreeProblem {
            ranges: vec![None; 2],
            ..problem.clone()
        };
        // The optimum without the ranges leaves them: the continuation has ground to cover.
        let unlimited = polish_tree_from(&free, &initial, 150).expect("a valid problem");
        assert!(
            unlimited.converged
                && problem.breach(&problem.basis().unwrap(), &unlimited.params) > 1e-3
        );
        let found = replanned_tree_within(&problem, &initial, 150)
            .expect("a valid problem")
            .expect("a continuation that converges");
        let k = problem.tree.joints();
        assert!(found.converged);
        assert!((found.final_state[k] - problem.target[k]).abs() <= 1e-10);
        assert!(found.breach <= 1e-10);
        for j in 0..k {
            assert!((found.final_state[j] - problem.target[j]).abs() <= 1e-12);
        }
        // A local optimum within the ranges (the free motion's way of turning kept), never below the searched one.
        assert!(
            found.energy >= searched.energy * (1.0 - 1e-9),
            "{} < {}",
            found.energy,
            searched.energy
        );
        assert!(replanned_tree_within(&free, &initial, 150)
            .expect("a valid problem")
            .is_none());
    }
}
