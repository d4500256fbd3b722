//! Replans whose warm-started polish used to stall (issue 25): ticks of a 0.6 s hop of
//! `examples/paper_20kg.xml` at 500 Hz (the model 10% heavy, servo lag 5 ms believed 4 ms, noise 1e-4, seed 0),
//! each built here as the replanner built it. The warm polish must reach the optimum that a plan searched from
//! scratch polishes, in a few iterations.

use std::ops::ControlFlow;

use hoprs::closed_loop::replanner::REPLAN_POLISH;
use hoprs::dynamics::limits::Limits;
use hoprs::dynamics::multibody::Links;
use hoprs::planning::run::optimize::optimize;
use hoprs::planning::run::replan::replanned;
use hoprs::planning::solvers::polish::PolishSettings;
use hoprs::{search_dimension, Accuracy, Planner, Problem, Robot, RunOptions, SwarmConfig};
use nalgebra::{Vector2, Vector3};

/// The rest of the flight from a tick: `Robot.from_mjcf("examples/paper_20kg.xml")` with the body and thigh
/// 10% heavy, the leg's stroke its one limit, on 50 RK4 steps (the replanner's when these ticks were met).
fn tick(start: [f64; 3], start_controls: [f64; 2], momentum: f64, duration: f64) -> Problem {
    Problem {
        robot: Robot {
            body_inertia: 16.66,
            leg_mass: 10.0,
            upper_leg: 0.5,
            momentum,
            limits: Limits {
                leg: Some((0.0, 0.5)),
                ..Limits::NONE
            },
            links: Links {
                body_mass: 22.0,
                hip: [0.0, 0.0],
                thigh_mass: 1.1e-9,
                thigh_inertia: 1e-12,
                thigh_com: [0.0, 0.0],
                foot_inertia: 1e-9,
            },
        },
        duration,
        intervals: 5,
        start: Vector3::from(start),
        start_controls: Vector2::from(start_controls),
        target: Vector3::new(-0.4, 0.15, 0.1),
        accuracy: Accuracy::Steps(50),
        ..Problem::default()
    }
}

/// The energy of `problem`'s plan searched from scratch (`hoprs.optimize`'s swarms on one core, seed 0).
fn cold_energy(problem: &Problem) -> f64 {
    let options = RunOptions {
        parallel: false,
        ..RunOptions::default()
    };
    let dimension = search_dimension(&Planner::new(problem.clone()).unwrap(), &options);
    let mut swarm = SwarmConfig::paper(dimension, 0.5, 0.1);
    swarm.iterations = 100;
    let plan = optimize(problem, &swarm, options, |_| ControlFlow::Continue(())).unwrap();
    let polished = plan.polish.expect("a polished plan");
    assert!(polished.converged, "{polished:?}");
    polished.energy
}

/// The warm polish of `problem` from `initial` reaches the cold plan's optimum within 1e-9 in energy, every
/// limit held and the target met to the replan's tolerances, in at most 10 SQP iterations.
fn assert_joins_the_cold_optimum(problem: &Problem, initial: &[f64]) {
    let (_, warm, _) = replanned(problem, initial, &REPLAN_POLISH, None).unwrap();
    assert!(warm.converged && warm.iterations <= 10, "{warm:?}");
    assert!(warm.violation <= REPLAN_POLISH.constraint_tolerance);
    assert!((warm.final_state - problem.target).amax() <= REPLAN_POLISH.constraint_tolerance);
    let cold = cold_energy(problem);
    assert!(
        (warm.energy - cold).abs() <= 1e-9,
        "warm {} against cold {cold}",
        warm.energy
    );
}

/// At t = 0.23 s the stroke's maximum is nearly flat over a tenth of the flight: a step that presses it down
/// lifts a second hump beside it, and the l1 merit's line search cut every step to nothing (30 iterations at
/// a violation of 1.7e-4 before).
#[test]
fn a_stroke_whose_flat_maximum_grows_a_second_hump() {
    let problem = tick(
        [
            -0.775_948_369_878_202_9,
            0.075_949_875_419_045_44,
            0.141_467_789_514_010_34,
        ],
        [-3.172_177_046_879_462, 2.541_756_799_807_144_4],
        5.327_274_573_051_956,
        0.37,
    );
    let initial = [
        -0.143_977_442_795_185_3,
        3.687_420_762_176_561_3,
        3.906_368_721_745_019,
        -0.793_172_449_987_520_9,
        3.792_456_751_362_712,
        0.390_865_094_708_816_8,
        -0.497_745_050_025_444_6,
        -3.714_620_553_224_583_5,
    ];
    assert_joins_the_cold_optimum(&problem, &initial);
}

/// At t = 0.088 s the leg starts 1.8e-7 m above its lower bound moving down: the minimum just after the start
/// has a row a millionth the size of the terminal rows' and a multiplier of 1e5, whose rounding stalled the
/// polish at a KKT residual of 4e-5 before.
#[test]
fn a_leg_that_starts_beside_its_bound() {
    let problem = tick(
        [
            -0.202_213_852_997_360_14,
            1.828_645_696_675_891e-7,
            0.044_726_836_724_077_5,
        ],
        [-3.878_963_478_437_176_7, -0.000_499_399_221_730_824_9],
        5.324_187_840_783_046,
        0.512,
    );
    let initial = [
        -4.757_912_500_689_185,
        -0.575_450_435_237_235_6,
        4.808_799_721_188_327,
        0.762_878_336_571_440_4,
        0.851_285_136_854_498_2,
        3.270_030_205_176_403,
        0.650_177_307_807_126_1,
        -2.926_503_175_516_585,
    ];
    assert_joins_the_cold_optimum(&problem, &initial);
}

/// The first tick of a 0.25 s hop (500 Hz, servo lag 5 ms believed 4 ms, on the replanner's 20 RK4 steps): a
/// takeoff rate of 0.3 rad/s the plan was not told of leaves the plan in force 0.067 rad off the body's target.
/// The merit with the multipliers' penalty (9.5) rises along the step that reaches it, and the polish stalled
/// (its rescue then took 17-32 SQP iterations, 2-3.5 ms, a late tick); with the penalty that makes every step
/// a descent direction it joins the cold optimum.
#[test]
fn a_first_tick_far_from_the_body_s_target() {
    let mut problem = tick(
        [
            0.000_112_733_462_410_184_63,
            0.000_249_369_276_594_513_45,
            0.000_654_954_357_369_144_1,
        ],
        [0.112_681_171_877_628_83, 0.249_315_742_858_093_16],
        5.519_423_125_271_413,
        0.248,
    );
    problem.robot.limits.command_lead = Some((0.0, 0.004_003_188_331_026_126));
    problem.accuracy = Accuracy::Steps(20);
    let initial = [
        1.113_989_261_466_22,
        -3.221_312_470_432_005_5,
        -4.235_056_355_525_28,
        -1.880_260_910_133_234_2,
        4.596_506_087_519_558_5,
        2.751_024_944_601_382,
        -0.159_941_519_158_146_08,
        -4.261_556_611_162_605,
    ];
    let without = PolishSettings {
        descent_penalty: false,
        ..REPLAN_POLISH
    };
    let (_, stalled, _) = replanned(&problem, &initial, &without, None).unwrap();
    assert!(!stalled.converged && stalled.iterations < 10, "{stalled:?}");
    assert_joins_the_cold_optimum(&problem, &initial);
}
