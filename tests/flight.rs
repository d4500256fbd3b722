//! The vectorised hot loop against the generic RK4 of the same problem, through the public API only.

use hoprs::dynamics::flight::{final_state, final_state_portable};
use hoprs::{Accuracy, Planner, Problem, Robot};

#[test]
fn equals_classical_rk4_to_rounding() {
    let robot = Robot {
        momentum: 0.3,
        ..Robot::default()
    };
    let lambda = [0.1, -0.4, 0.3, -0.05, -0.05, 0.2, -0.1, 0.02];
    for steps in [5, 7, 40, 41, 200, 203] {
        let problem = Problem {
            robot,
            accuracy: Accuracy::Steps(steps),
            ..Problem::default()
        };
        let planner = Planner::new(problem.clone()).unwrap();
        let generic = planner.integrate(&lambda, &mut |_, _, _| {}).unwrap();
        let (v1, v2) = planner.split(&lambda);
        let spline = planner.basis().spline().unwrap();
        let fast = final_state(&robot, spline, v1, v2, problem.start, steps);
        assert!(
            (fast - generic).amax() < 1e-15,
            "steps {steps}: {fast} vs {generic}"
        );
        // The portable build and the dispatched SIMD build agree to the bit.
        let portable = final_state_portable(&robot, spline, v1, v2, problem.start, steps);
        assert_eq!(fast, portable);
    }
}
