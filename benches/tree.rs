//! Criterion benches of the planar tree's momentum map (rust/dynamics/tree/) beside the closed forms of the
//! two-joint robots: `(J, a)`, the body rate's exact gradient and Hessian, and a flight under spline controls,
//! for the paper's robot as a tree and a sagittal quadruped of four hinges (the closed form, and for the
//! quadruped the dual numbers it is checked against); and a cold plan of the quadruped beside the paper's.
#![allow(missing_docs)] // criterion_group! generates undocumented items

use std::hint::black_box;
use std::ops::ControlFlow;

use criterion::{criterion_group, criterion_main, Criterion};
use hoprs::dynamics::tree::flight::TreeControls;
use hoprs::dynamics::tree::{JointKind, PlanarTree, TreeJoint, TreeWorkspace};
use hoprs::planning::problem::tree::TreeProblem;
use hoprs::planning::run::tree_plan::{plan_tree, TreeOptions};
use hoprs::{optimize, Robot, RunOptions, SplineBasis, SwarmConfig};

mod trees;
use trees::{hinge, link, quadruped};

/// A typical decision vector of the Sec. 5 problem (near its optimum), 4 knot values per joint.
const LAMBDA: [f64; 8] = [-0.05, -0.23, -0.26, -0.22, 0.30, 0.12, 0.03, -0.21];

/// Knot intervals of the benched flights, and the search's RK4 steps per interval.
const INTERVALS: usize = 5;
const SEARCH_STEPS: usize = 5 * INTERVALS;
/// RK4 steps of the polish's flight (a tree motion's default).
const POLISH_STEPS: usize = 200;

/// The paper's robot: an infinitely heavy body, the hip at its centre, a 10 kg point foot at `0.5 + l`.
fn paper() -> PlanarTree {
    let slide = TreeJoint {
        parent: Some(0),
        kind: JointKind::Slide {
            direction: [1.0, 0.0],
        },
    };
    PlanarTree::new(
        vec![hinge(None, [0.0, 0.0]), slide],
        vec![
            link(f64::INFINITY, 16.66, [0.0, 0.0]),
            link(0.0, 0.0, [0.0, 0.0]),
            link(10.0, 0.0, [0.5, 0.0]),
        ],
    )
    .unwrap()
}

fn momentum(c: &mut Criterion) {
    let robot = Robot::default().rate_model();
    let (paper, quadruped) = (paper(), quadruped());
    let mut group = c.benchmark_group("momentum map");
    group.bench_function("paper, closed form", |b| {
        b.iter(|| robot.coefficients(black_box(0.3), black_box(0.2)));
    });
    group.bench_function("paper, tree", |b| {
        b.iter(|| paper.momentum_map(black_box(&[0.3, 0.2])));
    });
    group.bench_function("quadruped, tree", |b| {
        b.iter(|| quadruped.momentum_map(black_box(&[0.3, -0.8, -0.2, 0.9])));
    });
    let mut ws = TreeWorkspace::new(&paper);
    group.bench_function("paper, tree, workspace", |b| {
        b.iter(|| paper.momentum_map_in(&mut ws, black_box(&[0.3, 0.2])));
    });
    let mut ws = TreeWorkspace::new(&quadruped);
    group.bench_function("quadruped, tree, workspace", |b| {
        b.iter(|| quadruped.momentum_map_in(&mut ws, black_box(&[0.3, -0.8, -0.2, 0.9])));
    });
    group.finish();
    let mut group = c.benchmark_group("rate jet");
    group.bench_function("paper, closed form", |b| {
        b.iter(|| {
            robot.jet(
                black_box(0.3),
                black_box(0.2),
                black_box(0.5),
                black_box(-0.1),
            )
        });
    });
    group.bench_function("paper, tree", |b| {
        b.iter(|| paper.rate_jet(black_box(&[0.3, 0.2]), black_box(&[0.5, -0.1]), 0.0));
    });
    group.bench_function("quadruped, tree", |b| {
        b.iter(|| {
            quadruped.rate_jet(
                black_box(&[0.3, -0.8, -0.2, 0.9]),
                black_box(&[1.0, -2.0, 0.5, 1.5]),
                0.0,
            )
        });
    });
    group.bench_function("quadruped, tree, gradient only", |b| {
        b.iter(|| {
            quadruped.rate_gradient(
                black_box(&[0.3, -0.8, -0.2, 0.9]),
                black_box(&[1.0, -2.0, 0.5, 1.5]),
                0.0,
            )
        });
    });
    let mut ws = TreeWorkspace::new(&paper);
    group.bench_function("paper, tree, workspace", |b| {
        b.iter(|| {
            paper.rate_jet_in(
                &mut ws,
                black_box(&[0.3, 0.2]),
                black_box(&[0.5, -0.1]),
                0.0,
            )
        });
    });
    let mut ws = TreeWorkspace::new(&quadruped);
    let (r, u) = ([0.3, -0.8, -0.2, 0.9], [1.0, -2.0, 0.5, 1.5]);
    group.bench_function("quadruped, tree, workspace", |b| {
        b.iter(|| quadruped.rate_jet_in(&mut ws, black_box(&r), black_box(&u), 0.0));
    });
    group.bench_function("quadruped, tree, gradient only, workspace", |b| {
        b.iter(|| quadruped.rate_gradient_in(&mut ws, black_box(&r), black_box(&u), 0.0));
    });
    group.bench_function("quadruped, tree, rate only, workspace", |b| {
        b.iter(|| quadruped.rate_in(&mut ws, black_box(&r), black_box(&u), 0.0));
    });
    group.bench_function("quadruped, tree by dual numbers", |b| {
        b.iter(|| {
            quadruped.dual_rate_jet(
                black_box(&[0.3, -0.8, -0.2, 0.9]),
                black_box(&[1.0, -2.0, 0.5, 1.5]),
                0.0,
            )
        });
    });
    group.finish();
}

/// The search's flight (`theta(T)` and its gradient, no Hessian) and the polish's (with the Hessian) of the
/// paper's robot and of the quadruped, beside the closed-form flight of Eq. 3.
fn flights(c: &mut Criterion) {
    let robot = Robot::default();
    let (paper, quadruped) = (paper(), quadruped());
    let basis = SplineBasis::uniform(1.0, INTERVALS).unwrap();
    let (v1, v2) = LAMBDA.split_at(INTERVALS - 1);
    let quadruped_values: Vec<f64> = LAMBDA.iter().chain(&LAMBDA).map(|v| 2.0 * v).collect();
    let paper_start = [0.0; 3];
    let quadruped_start = [0.3, -0.8, -0.2, 0.9, 0.0];
    let of = |tree, values, start| TreeControls {
        tree,
        basis: &basis,
        values,
        start,
        start_rates: &[],
        momentum: 0.1,
    };
    let paper_controls = of(&paper, &LAMBDA, &paper_start);
    let quadruped_controls = of(&quadruped, &quadruped_values, &quadruped_start);
    let mut group = c.benchmark_group("flight");
    group.bench_function("paper, closed form, search", |b| {
        b.iter(|| {
            hoprs::dynamics::flight::final_state(
                &robot,
                &basis,
                black_box(v1),
                black_box(v2),
                nalgebra::Vector3::zeros(),
                SEARCH_STEPS,
            )
        });
    });
    group.bench_function("paper, tree, search", |b| {
        b.iter(|| black_box(&paper_controls).fly(SEARCH_STEPS, false));
    });
    group.bench_function("quadruped, tree, search", |b| {
        b.iter(|| black_box(&quadruped_controls).fly(SEARCH_STEPS, false));
    });
    group.bench_function("paper, tree, search, theta only", |b| {
        b.iter(|| black_box(&paper_controls).fly_theta(SEARCH_STEPS));
    });
    group.bench_function("quadruped, tree, search, theta only", |b| {
        b.iter(|| black_box(&quadruped_controls).fly_theta(SEARCH_STEPS));
    });
    group.bench_function("quadruped, tree, polish", |b| {
        b.iter(|| black_box(&quadruped_controls).fly(POLISH_STEPS, true));
    });
    group.finish();
}

fn go(_: hoprs::Progress<'_>) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

/// A cold plan on one core: the paper's Sec. 5 problem (Python's default polished run) beside the quadruped's
/// 0.5 s flight of `tests/tree_cases.py` with its ranges (those of `examples/quadruped.xml`) pressing, planned
/// by the tree's planner.
fn cold_plans(c: &mut Criterion) {
    let mut group = c.benchmark_group("cold_plan");
    group.sample_size(20);
    let paper = hoprs::Problem::default();
    let swarm = SwarmConfig {
        iterations: 100,
        ..SwarmConfig::paper(6, 0.5, 0.1)
    };
    let one_core = RunOptions {
        parallel: false,
        ..RunOptions::default()
    };
    group.bench_function("paper", |b| {
        b.iter(|| optimize(&paper, &swarm, one_core, go).unwrap());
    });
    let quadruped = TreeProblem {
        tree: quadruped(),
        duration: 0.5,
        intervals: INTERVALS,
        start: vec![0.0, -0.8, 0.0, 0.8, 0.0],
        target: vec![0.3, -0.5, -0.3, 0.5, 0.05],
        start_controls: vec![0.0; 4],
        momentum: 0.0,
        ranges: vec![
            Some((-1.0, 1.0)),
            Some((-2.4, 0.0)),
            Some((-1.0, 1.0)),
            Some((0.0, 2.4)),
        ],
        speeds: vec![None; 4],
        accelerations: vec![None; 4],
        steps: POLISH_STEPS,
    };
    let options = TreeOptions {
        seed: 0,
        starts: 4,
        parallel: false,
    };
    group.bench_function("quadruped", |b| {
        b.iter(|| plan_tree(black_box(&quadruped), options).unwrap());
    });
    group.finish();
}

criterion_group!(benches, momentum, flights, cold_plans);
criterion_main!(benches);
