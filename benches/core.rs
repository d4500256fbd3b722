//! Criterion benches of the core: the spline, one evaluation of Eq. 6, one swarm iteration, the paper's
//! full Sec. 5 run, the plan with the robot's limits beside the one without, and how they scale with
//! particles, knot intervals and threads.
#![allow(missing_docs)] // criterion_group! generates undocumented items

use std::hint::black_box;
use std::ops::ControlFlow;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use hoprs::dynamics::multibody::Links;
use hoprs::{
    optimize, Accuracy, Objective, Planner, Problem, Robot, RunOptions, Spline, SplineBasis,
    SwarmConfig,
};

/// A typical decision vector of the Sec. 5 problem (near its optimum).
const LAMBDA: [f64; 8] = [-0.05, -0.23, -0.26, -0.22, 0.30, 0.12, 0.03, -0.21];

/// The paper's robot with a 20 kg body and a 2.5 kg thigh, the hip at the body's centre of mass.
fn centred_robot() -> Robot {
    Robot {
        links: Links {
            body_mass: 20.0,
            thigh_mass: 2.5,
            thigh_inertia: 0.04,
            thigh_com: [0.2, 0.0],
            foot_inertia: 0.02,
            ..Links::PAPER
        },
        ..Robot::default()
    }
}

/// [`centred_robot`] with the hip 8 cm along and 3 cm across from the body's centre of mass.
fn built_robot() -> Robot {
    let mut robot = centred_robot();
    robot.links.hip = [0.08, -0.03];
    robot
}

fn go(_: hoprs::Progress<'_>) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

/// The paper's pure PSO on `problem` with `particles` x `iterations`.
fn paper_run(
    problem: &Problem,
    particles: usize,
    iterations: usize,
    parallel: bool,
) -> hoprs::Plan {
    let swarm = SwarmConfig {
        particles,
        iterations,
        ..SwarmConfig::paper(2 * (problem.intervals - 1), 0.5, 0.1)
    };
    optimize(
        problem,
        &swarm,
        RunOptions {
            parallel,
            ..RunOptions::paper(0)
        },
        go,
    )
    .unwrap()
}

fn spline(c: &mut Criterion) {
    let mut group = c.benchmark_group("spline");
    let knots: Vec<f64> = (0..=5).map(f64::from).collect();
    let values = [0.0, -0.2, 0.3, 0.1, -0.25, 0.0];
    group.bench_function("fit_natural_n5", |b| {
        b.iter(|| Spline::natural(black_box(&knots), black_box(&values)));
    });
    let s = Spline::natural(&knots, &values).unwrap();
    group.bench_function("value", |b| b.iter(|| s.value(black_box(2.7))));
    let basis = SplineBasis::uniform(5.0, 5).unwrap();
    group.bench_function("basis_piece", |b| {
        b.iter(|| basis.piece(black_box(&LAMBDA[..4]), black_box(2)));
    });
    group.bench_function("basis_energy", |b| {
        b.iter(|| basis.energy(black_box(&LAMBDA[..4])));
    });
    group.finish();
}

fn objective(c: &mut Criterion) {
    let mut group = c.benchmark_group("objective");
    let cases = [
        ("rk4_200_steps", Accuracy::Steps(200)),
        ("rk4_25_steps", Accuracy::Steps(25)),
        ("adaptive_1e-10", Accuracy::Tolerance(1e-10)),
    ];
    for (name, accuracy) in cases {
        let planner = Planner::new(Problem {
            accuracy,
            ..Problem::default()
        })
        .unwrap();
        group.bench_function(name, |b| b.iter(|| planner.cost(black_box(&LAMBDA))));
    }
    // The same evaluations for the robot as built: a finite body and a thigh with the hip at the body's
    // centre of mass (no trigonometry), and with the hip offset too.
    for (robot, label) in [(centred_robot(), "centred"), (built_robot(), "built")] {
        for (name, steps) in [("rk4_200_steps", 200), ("rk4_25_steps", 25)] {
            let planner = Planner::new(Problem {
                robot,
                accuracy: Accuracy::Steps(steps),
                ..Problem::default()
            })
            .unwrap();
            group.bench_function(format!("{name}/{label}"), |b| {
                b.iter(|| planner.cost(black_box(&LAMBDA)));
            });
        }
    }
    let planner = Planner::new(Problem::default()).unwrap();
    group.bench_function("jacobian_200_steps", |b| {
        b.iter(|| hoprs::jacobian(&planner, black_box(&LAMBDA)).unwrap());
    });
    group.finish();
}

fn iteration(c: &mut Criterion) {
    let mut group = c.benchmark_group("pso_iteration");
    let problem = Problem::default();
    // One iteration is the difference of a 2-iteration and a 1-iteration run; criterion reports both.
    for iterations in [1, 2] {
        group.bench_with_input(
            BenchmarkId::new("iterations", iterations),
            &iterations,
            |b, &k| {
                b.iter(|| paper_run(&problem, 15, k, false));
            },
        );
    }
    group.finish();
}

fn paper(c: &mut Criterion) {
    let mut group = c.benchmark_group("sec5_run");
    group.sample_size(20);
    let problem = Problem::default();
    group.bench_function("pure_pso_serial", |b| {
        b.iter(|| paper_run(&problem, 15, 500, false));
    });
    group.bench_function("pure_pso_parallel", |b| {
        b.iter(|| paper_run(&problem, 15, 500, true));
    });
    // Python's default polished run: four swarms of 15 x 100 over the subspace.
    let swarm = SwarmConfig {
        iterations: 100,
        ..SwarmConfig::paper(6, 0.5, 0.1)
    };
    group.bench_function("default_polished_4_starts", |b| {
        b.iter(|| optimize(&problem, &swarm, RunOptions::default(), go).unwrap());
    });
    for (robot, label) in [(centred_robot(), "centred"), (built_robot(), "built")] {
        let problem = Problem {
            robot,
            ..Problem::default()
        };
        group.bench_function(format!("default_polished_4_starts/{label}"), |b| {
            b.iter(|| optimize(&problem, &swarm, RunOptions::default(), go).unwrap());
        });
    }
    group.finish();
}

/// The default polished plan with the robot's limits next to the same plan without them, on targets where
/// the limits shape the optimum (the leg's stroke, the hip, the motors) and on the paper's, where they do not.
fn limits(c: &mut Criterion) {
    use hoprs::dynamics::limits::Limits;
    let mut group = c.benchmark_group("limits");
    group.sample_size(20);
    let swarm = SwarmConfig {
        iterations: 100,
        ..SwarmConfig::paper(6, 0.5, 0.1)
    };
    let cases = [
        ("paper_leg", Problem::default()),
        (
            "stroke_active",
            Problem {
                target: nalgebra::Vector3::new(0.27, 0.12, -0.46),
                ..Problem::default()
            },
        ),
        (
            "all_limits",
            Problem {
                target: nalgebra::Vector3::new(-0.6, 0.2, 0.2),
                robot: hoprs::Robot {
                    limits: Limits {
                        leg: Some((0.0, 0.45)),
                        hip: Some((-0.7, 0.2)),
                        speed: Some((0.3, 0.25)),
                        acceleration: Some((0.3, 0.3)),
                        command_lead: None,
                    },
                    ..hoprs::Robot::default()
                },
                ..Problem::default()
            },
        ),
    ];
    for (name, limited) in cases {
        let mut free = limited.clone();
        free.robot.limits = Limits::NONE;
        for (kind, problem) in [("limited", &limited), ("free", &free)] {
            group.bench_function(format!("{name}/{kind}"), |b| {
                b.iter(|| optimize(problem, &swarm, RunOptions::default(), go).unwrap());
            });
        }
    }
    group.finish();
}

fn scaling(c: &mut Criterion) {
    let mut group = c.benchmark_group("scaling");
    group.sample_size(10);
    let problem = Problem::default();
    for particles in [15, 60, 250, 1000] {
        for (mode, parallel) in [("serial", false), ("parallel", true)] {
            group.bench_with_input(
                BenchmarkId::new(format!("particles_{mode}"), particles),
                &particles,
                |b, &n| {
                    b.iter(|| paper_run(&problem, n, 20, parallel));
                },
            );
        }
    }
    for intervals in [5, 10, 20, 40] {
        let problem = Problem {
            intervals,
            accuracy: Accuracy::Steps(40 * intervals),
            ..Problem::default()
        };
        let planner = Planner::new(problem).unwrap();
        let lambda: Vec<f64> = (0..planner.dimension())
            .map(|k| 0.1 * ((k % 5) as f64 - 2.0))
            .collect();
        group.bench_with_input(
            BenchmarkId::new("intervals_evaluation", intervals),
            &lambda,
            |b, x| {
                b.iter(|| planner.cost(black_box(x)));
            },
        );
    }
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        group.bench_with_input(
            BenchmarkId::new("threads_250_particles", threads),
            &threads,
            |b, _| {
                b.iter(|| pool.install(|| paper_run(&problem, 250, 20, true)));
            },
        );
    }
    group.finish();
}

criterion_group!(benches, spline, objective, iteration, paper, limits, scaling);
criterion_main!(benches);
