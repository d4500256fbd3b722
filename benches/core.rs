#![allow(missing_docs)] // criterion_group! generates undocumented items
//! Criterion benches of the core: one evaluation of Eq. 6 and the paper's full Sec. 5 run.

use std::hint::black_box;
use std::ops::ControlFlow;

use criterion::{criterion_group, criterion_main, Criterion};
use hoprs::{optimize, Accuracy, Objective, Planner, Problem, RunOptions, SwarmConfig};

/// A typical decision vector of the Sec. 5 problem (near its optimum).
const LAMBDA: [f64; 8] = [-0.05, -0.3, -0.25, 0.05, 0.1, 0.05, -0.05, 0.05];

fn objective(c: &mut Criterion) {
    let mut group = c.benchmark_group("objective");
    for (name, accuracy) in [
        ("rk4_200_steps", Accuracy::Steps(200)),
        ("adaptive_1e-10", Accuracy::Tolerance(1e-10)),
    ] {
        let planner = Planner::new(Problem {
            accuracy,
            ..Problem::default()
        })
        .unwrap();
        group.bench_function(name, |b| b.iter(|| planner.cost(black_box(&LAMBDA))));
    }
    group.finish();
}

fn paper_run(c: &mut Criterion) {
    let problem = Problem::default();
    let swarm = SwarmConfig::paper(8, 0.5, 0.1);
    let mut group = c.benchmark_group("sec5_run");
    group.sample_size(20);
    for (name, parallel) in [("serial", false), ("parallel", true)] {
        group.bench_function(name, |b| {
            b.iter(|| {
                let options = RunOptions {
                    parallel,
                    ..RunOptions::paper(0)
                };
                optimize(&problem, &swarm, options, |_| ControlFlow::Continue(())).unwrap()
            });
        });
    }
    group.finish();
}

criterion_group!(benches, objective, paper_run);
criterion_main!(benches);
