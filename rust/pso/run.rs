//! The swarm's run loop (paper Sec. 4 steps 1-4).

use std::ops::ControlFlow;

use rayon::prelude::*;

use super::{Objective, Stream, SwarmConfig};
use crate::error::Result;

/// What the observer sees after each iteration.
#[derive(Debug, Clone, Copy)]
pub struct Progress<'a> {
    /// Iterations done, `1..=iterations`.
    pub iteration: usize,
    /// The best cost found so far.
    pub best_cost: f64,
    /// The best position found so far.
    pub best: &'a [f64],
}

/// The outcome of a swarm run.
#[derive(Debug, Clone, PartialEq)]
pub struct SwarmResult {
    /// The global best position `P_g`.
    pub best: Vec<f64>,
    /// Its cost.
    pub best_cost: f64,
    /// The best cost after each iteration done.
    pub history: Vec<f64>,
    /// Objective evaluations spent, the initial swarm included.
    pub evaluations: usize,
    /// True when the observer stopped the run before the last iteration.
    pub stopped: bool,
}

/// NaN never enters a comparison: it ranks as `+inf`.
#[inline]
fn rank(cost: f64) -> f64 {
    if cost.is_nan() {
        f64::INFINITY
    } else {
        cost
    }
}

/// Evaluates every particle. Only these pure evaluations run in parallel (when `parallel`), and each result
/// lands at its particle's index, so the outcome does not depend on the number of threads.
fn evaluate(
    objective: &impl Objective,
    positions: &[f64],
    dimension: usize,
    parallel: bool,
    costs: &mut Vec<f64>,
) {
    if parallel {
        positions
            .par_chunks(dimension)
            .map(|x| rank(objective.cost(x)))
            .collect_into_vec(costs);
    } else {
        costs.clear();
        costs.extend(positions.chunks(dimension).map(|x| rank(objective.cost(x))));
    }
}

/// Runs the swarm from `stream`. `observe` is called on the calling thread after every iteration and may stop
/// the run by returning `ControlFlow::Break`.
///
/// Each iteration (Eqs. 7-8), particle by particle and dimension by dimension:
/// `v <- w v + c1 r1 (p - x) + c2 r2 (g - x)`, clamped to `[-v_max, v_max]`; `x <- x + v`, clamped to the
/// position range. Where a position is clamped its velocity component is set to zero: an absorbing wall, so
/// the particle does not keep pushing outward and stick to the bound, and its next move is set by the pulls
/// toward its own and the global best alone.
pub fn run(
    objective: &impl Objective,
    config: &SwarmConfig,
    stream: &mut Stream,
    parallel: bool,
    mut observe: impl FnMut(Progress<'_>) -> ControlFlow<()>,
) -> Result<SwarmResult> {
    let dimension = objective.dimension();
    config.validate(dimension)?;
    let n = config.particles;
    let (lower, upper, vmax) = (&config.lower, &config.upper, &config.max_velocity);

    // Step 1: random positions in the range, random velocities within the clamp; draws particle-major.
    let mut positions = Vec::with_capacity(n * dimension);
    let mut velocities = Vec::with_capacity(n * dimension);
    for _ in 0..n {
        for d in 0..dimension {
            positions.push(stream.between(lower[d], upper[d]));
            velocities.push(stream.between(-vmax[d], vmax[d]));
        }
    }
    let mut costs = Vec::with_capacity(n);
    evaluate(objective, &positions, dimension, parallel, &mut costs);
    let mut personal = positions.clone();
    let mut personal_cost = costs.clone();
    let mut g = argmin(&personal_cost);
    let mut best = personal[g * dimension..(g + 1) * dimension].to_vec();
    let mut best_cost = personal_cost[g];
    let mut history = Vec::with_capacity(config.iterations);
    let mut evaluations = n;
    let mut stopped = false;

    for k in 0..config.iterations {
        // Step 2: Eqs. 7-8, with every random draw on this thread in a fixed order.
        let w = config.inertia(k);
        for i in 0..n {
            for d in 0..dimension {
                let j = i * dimension + d;
                let (r1, r2) = (stream.uniform(), stream.uniform());
                let x = positions[j];
                let v = w * velocities[j]
                    + config.c1 * r1 * (personal[j] - x)
                    + config.c2 * r2 * (best[d] - x);
                let v = v.clamp(-vmax[d], vmax[d]);
                let moved = x + v;
                if moved < lower[d] || moved > upper[d] {
                    positions[j] = moved.clamp(lower[d], upper[d]);
                    velocities[j] = 0.0;
                } else {
                    positions[j] = moved;
                    velocities[j] = v;
                }
            }
        }
        evaluate(objective, &positions, dimension, parallel, &mut costs);
        evaluations += n;
        // Step 3: personal bests, then the global best, after the whole swarm has moved.
        for i in 0..n {
            if costs[i] < personal_cost[i] {
                personal_cost[i] = costs[i];
                personal[i * dimension..(i + 1) * dimension]
                    .copy_from_slice(&positions[i * dimension..(i + 1) * dimension]);
            }
        }
        g = argmin(&personal_cost);
        if personal_cost[g] < best_cost {
            best_cost = personal_cost[g];
            best.copy_from_slice(&personal[g * dimension..(g + 1) * dimension]);
        }
        history.push(best_cost);
        // Step 4: stop at the last iteration, or when the observer says so.
        let flow = observe(Progress {
            iteration: k + 1,
            best_cost,
            best: &best,
        });
        if flow.is_break() && k + 1 < config.iterations {
            stopped = true;
            break;
        }
    }
    Ok(SwarmResult {
        best,
        best_cost,
        history,
        evaluations,
        stopped,
    })
}

/// The index of the smallest cost, the first one on ties (costs are NaN-free by [`rank`]).
fn argmin(costs: &[f64]) -> usize {
    let mut best = 0;
    for (i, &c) in costs.iter().enumerate() {
        if c < costs[best] {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Sphere;
    impl Objective for Sphere {
        fn dimension(&self) -> usize {
            4
        }
        fn cost(&self, x: &[f64]) -> f64 {
            x.iter().map(|v| (v - 0.5) * (v - 0.5)).sum()
        }
    }

    struct Rosenbrock;
    impl Objective for Rosenbrock {
        fn dimension(&self) -> usize {
            2
        }
        fn cost(&self, x: &[f64]) -> f64 {
            (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2)
        }
    }

    fn config(dimension: usize, iterations: usize) -> SwarmConfig {
        SwarmConfig {
            particles: 20,
            iterations,
            ..SwarmConfig::paper(dimension, 2.0, 0.5)
        }
    }

    #[test]
    fn finds_the_minimum_of_the_sphere() {
        let r = run(&Sphere, &config(4, 300), &mut Stream::new(1), true, |_| {
            ControlFlow::Continue(())
        })
        .unwrap();
        assert!(r.best_cost < 1e-10, "{}", r.best_cost);
        assert!(r.best.iter().all(|v| (v - 0.5).abs() < 1e-5));
        assert_eq!(r.evaluations, 20 * 301);
        assert!(r.history.windows(2).all(|w| w[1] <= w[0]));
    }

    #[test]
    fn finds_the_minimum_of_rosenbrock() {
        let r = run(
            &Rosenbrock,
            &config(2, 2000),
            &mut Stream::new(3),
            false,
            |_| ControlFlow::Continue(()),
        )
        .unwrap();
        assert!(
            (r.best[0] - 1.0).abs() < 1e-3 && (r.best[1] - 1.0).abs() < 2e-3,
            "{:?}",
            r.best
        );
    }

    #[test]
    fn parallel_and_serial_runs_are_identical() {
        let c = config(4, 50);
        let a = run(&Sphere, &c, &mut Stream::new(9), true, |_| {
            ControlFlow::Continue(())
        })
        .unwrap();
        let b = run(&Sphere, &c, &mut Stream::new(9), false, |_| {
            ControlFlow::Continue(())
        })
        .unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn positions_stay_in_range_and_observer_stops() {
        struct Edge;
        impl Objective for Edge {
            fn dimension(&self) -> usize {
                2
            }
            fn cost(&self, x: &[f64]) -> f64 {
                -(x[0] + x[1])
            }
        }
        let mut calls = 0;
        let r = run(&Edge, &config(2, 100), &mut Stream::new(0), false, |p| {
            calls += 1;
            if p.iteration == 10 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .unwrap();
        assert!(r.stopped && calls == 10 && r.history.len() == 10);
        assert!(r.best.iter().all(|&v| v <= 2.0));
        assert!((r.best_cost + 4.0).abs() < 0.1);
    }

    #[test]
    fn nan_costs_never_win() {
        struct Nan;
        impl Objective for Nan {
            fn dimension(&self) -> usize {
                1
            }
            fn cost(&self, x: &[f64]) -> f64 {
                if x[0] > 0.0 {
                    f64::NAN
                } else {
                    -x[0]
                }
            }
        }
        let r = run(&Nan, &config(1, 50), &mut Stream::new(2), false, |_| {
            ControlFlow::Continue(())
        })
        .unwrap();
        assert!(r.best_cost.is_finite() && r.best[0] <= 0.0);
    }

    #[test]
    fn refuses_bad_settings() {
        let mut c = config(2, 10);
        c.particles = 0;
        assert!(run(&Rosenbrock, &c, &mut Stream::new(0), false, |_| {
            ControlFlow::Continue(())
        })
        .is_err());
        let mut c = config(2, 10);
        c.upper[1] = c.lower[1];
        let e = run(&Rosenbrock, &c, &mut Stream::new(0), false, |_| {
            ControlFlow::Continue(())
        })
        .unwrap_err();
        assert!(e.to_string().contains("Swarm.upper[1]"));
    }
}
