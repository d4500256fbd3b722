//! Criterion benches of one tick of the closed loop on a real hop (0.4 s): the whole step in the core (the
//! momentum estimate, the shrunk problem, the warm-started polish, the plan put in force) beside the polish
//! alone, on the paper's robot and on a robot as built, one core.
#![allow(missing_docs)] // criterion_group! generates undocumented items

use std::hint::black_box;
use std::ops::ControlFlow;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use hoprs::closed_loop::replanner::{Replanner, Settings, REPLAN_POLISH};
use hoprs::dynamics::multibody::Links;
use hoprs::planning::run::replan::replanned;
use hoprs::{optimize, Accuracy, Planner, Problem, Robot, RunOptions, SwarmConfig};
use nalgebra::{Vector2, Vector3};

/// A robot as built: a 20 kg body, a 2.5 kg thigh, the hip 8 cm along and 3 cm across from the body's
/// centre of mass.
fn built_robot() -> Robot {
    Robot {
        links: Links {
            body_mass: 20.0,
            thigh_mass: 2.5,
            thigh_inertia: 0.04,
            thigh_com: [0.2, 0.0],
            foot_inertia: 0.02,
            hip: [0.08, -0.03],
        },
        ..Robot::default()
    }
}

/// A 0.4 s hop to `(-0.4, 0.15, 0.1)` and its plan.
fn hop(robot: Robot) -> (Problem, Vec<f64>) {
    let problem = Problem {
        robot,
        duration: 0.4,
        target: Vector3::new(-0.4, 0.15, 0.1),
        ..Problem::default()
    };
    let swarm = SwarmConfig {
        iterations: 100,
        ..SwarmConfig::paper(6, 0.5, 0.1) // the search over the subspace: 2 (N - 1) - 2
    };
    let options = RunOptions {
        parallel: false,
        ..RunOptions::default()
    };
    let plan = optimize(&problem, &swarm, options, |_| ControlFlow::Continue(())).unwrap();
    (problem, plan.params)
}

/// `hoprs.Replanner`'s defaults at 500 Hz with a servo lag of 8 ms, never late.
fn settings() -> Settings {
    Settings {
        hold: 0.02,
        tolerance: 1e-3,
        from_reference: true,
        rk4_steps: 50,
        servo_lag: 0.008,
        fit_lag: true,
        budget: None,
        polish: REPLAN_POLISH,
        search: None,
    }
}

fn tick(c: &mut Criterion) {
    let mut group = c.benchmark_group("replan_tick");
    for (name, robot) in [("paper", Robot::default()), ("built", built_robot())] {
        let (problem, params) = hop(robot);
        let replanner = Replanner::new(problem.clone(), params.clone(), settings()).unwrap();
        // The measurement at 0.1 s as one tick of a loop sees it: the plan's state, with the body 1e-4 rad
        // off and its rate 1e-3 rad/s off (about a sensor's noise, and what a tick's replan corrects).
        let t = 0.1;
        let [psi, l, u1, u2] = replanner.reference(t);
        let motion = Planner::new(problem.clone())
            .unwrap()
            .trajectory(&params, 401)
            .unwrap();
        let (j, a, b) = problem.robot.rate_model().coefficients(psi, l);
        let theta_rate = -(a * u1 + b * u2) / j + 1e-3;
        let measured = [psi, l, motion.q[100].z + 1e-4, u1, u2, theta_rate];
        group.bench_function(format!("{name}/step"), |b| {
            b.iter_batched(
                || replanner.clone(),
                |mut r| black_box(r.step(t, measured).unwrap()),
                BatchSize::SmallInput,
            );
        });
        // The same replan's polish alone, from the same warm start.
        let mut shrunk = problem.clone();
        shrunk.robot.momentum = j * theta_rate + a * u1 + b * u2;
        shrunk.duration = problem.duration - t;
        shrunk.start = Vector3::new(psi, l, measured[2]);
        shrunk.start_controls = Vector2::new(u1, u2);
        shrunk.accuracy = Accuracy::Steps(50);
        let n = problem.intervals;
        let times: Vec<f64> = (1..n)
            .map(|i| t + shrunk.duration * i as f64 / n as f64)
            .collect();
        let samples: Vec<[f64; 4]> = times.iter().map(|&s| replanner.reference(s)).collect();
        let initial: Vec<f64> = samples
            .iter()
            .map(|v| v[2])
            .chain(samples.iter().map(|v| v[3]))
            .collect();
        group.bench_function(format!("{name}/polish"), |b| {
            b.iter(|| black_box(replanned(&shrunk, &initial, &REPLAN_POLISH, None).unwrap()));
        });
    }
    group.finish();
}

criterion_group!(benches, tick);
criterion_main!(benches);
