//! Criterion bench of the trees' closed loop fitting the model's masses (rust/closed_loop/mass_fit.rs): one
//! tick's Gauss-Newton step over every tick so far, on a sagittal quadruped of four hinges, after 150, 300 and
//! 600 ticks (0.3 s and 0.6 s at 500 Hz, 0.6 s at 1 kHz), beside one tick's features of the momentum.
#![allow(missing_docs)] // criterion_group! generates undocumented items

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use hoprs::closed_loop::mass_fit::MassFit;

mod trees;
use trees::quadruped;

/// Tick `n`'s joint positions and rates of a swing of every joint.
fn state(n: usize) -> ([f64; 4], [f64; 4]) {
    let t = 0.002 * n as f64;
    let r = [0.3, -0.5, -0.3, 0.5].map(|a| a * (5.0 * t).sin());
    let u = [0.3, -0.5, -0.3, 0.5].map(|a| 5.0 * a * (5.0 * t).cos());
    (r, u)
}

fn fit(c: &mut Criterion) {
    let tree = quadruped();
    let (inertia, _) = tree.momentum_map(&[0.0; 4]);
    let (r, u) = state(7);
    c.bench_function("mass fit/features of one tick", |b| {
        b.iter(|| tree.link_momenta(black_box(&r), black_box(&u), black_box(0.2)));
    });
    for ticks in [150, 300, 600] {
        let mut fitted = MassFit::new(5, inertia);
        for n in 0..ticks - 1 {
            let (r, u) = state(n);
            let rate = tree.rate(&r, &u, 0.15);
            fitted.add(0.002, tree.link_momenta(&r, &u, rate).unwrap());
        }
        let (r, u) = state(ticks);
        let last = tree.link_momenta(&r, &u, tree.rate(&r, &u, 0.15)).unwrap();
        c.bench_function(&format!("mass fit/a tick after {ticks} ticks"), |b| {
            b.iter_batched(
                || (fitted.clone(), last.clone()),
                |(mut fit, features)| {
                    fit.add(0.002, features);
                    fit
                },
                BatchSize::SmallInput,
            );
        });
    }
}

criterion_group!(benches, fit);
criterion_main!(benches);
