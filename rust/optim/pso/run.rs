//! The run loop (paper Sec. 4 steps 1-4) over one or several independent swarms.

use std::ops::ControlFlow;

use rayon::prelude::*;

use super::swarm::Swarm;
use super::{Stream, SwarmConfig};
use crate::error::{HoprsError, Result};
use crate::optim::Objective;

/// What the observer sees after each iteration.
#[derive(Debug, Clone, Copy)]
pub struct Progress<'a> {
    /// Iterations done, `1..=iterations`.
    pub iteration: usize,
    /// The best cost found so far over all swarms.
    pub best_cost: f64,
    /// The best position found so far over all swarms.
    pub best: &'a [f64],
}

/// The outcome of one swarm.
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

/// The smallest batch of evaluations worth spreading over threads. Measured with `cargo bench -- scaling` on
/// a 2-core machine (200-step RK4, about 0.5 us per evaluation): at 15 and 60 particles rayon's hand-off
/// costs as much as it saves, at 250 and 1000 the threads pay; 128 lies between (benches/README.md).
pub const MIN_PARALLEL_BATCH: usize = 128;

/// Most swarms one run may carry.
pub const MAX_SWARMS: usize = 1024;

/// When a swarm has settled and stops: its best cost has fallen by at most `tolerance` (relative to its
/// magnitude) over the last `patience` iterations. A search that only has to pick a basin for a polish
/// gains nothing from refining a best that no longer moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settle {
    /// Iterations over which the best is watched.
    pub patience: usize,
    /// The relative fall of the best over them below which the swarm stops.
    pub tolerance: f64,
}

impl Settle {
    /// True where a swarm with this `history` of bests has settled.
    fn settled(self, history: &[f64]) -> bool {
        let Some(&now) = history.last() else {
            return false;
        };
        history.len() > self.patience
            && history[history.len() - 1 - self.patience] - now <= self.tolerance * now.abs()
    }
}

/// Evaluates every particle of every `moving` swarm into `costs` (swarm-major). Only these pure evaluations
/// run in parallel (when `parallel`), and each cost lands at its particle's index, so the outcome does not
/// depend on the number of threads.
fn evaluate(
    objective: &impl Objective,
    swarms: &[Swarm],
    moving: &[usize],
    dimension: usize,
    parallel: bool,
    costs: &mut [f64],
) {
    let particles = costs.len() / swarms.len();
    let costs = &mut costs[..moving.len() * particles];
    let cost = |j: usize| {
        let (s, i) = (moving[j / particles], j % particles);
        objective.cost(&swarms[s].positions[i * dimension..(i + 1) * dimension])
    };
    if parallel && costs.len() >= MIN_PARALLEL_BATCH {
        // One task per thread: a particle costs well under a microsecond, less than handing it to another
        // thread, so the batch is split into as few pieces as keep every thread busy.
        let piece = costs.len().div_ceil(rayon::current_num_threads());
        costs
            .par_iter_mut()
            .enumerate()
            .with_min_len(piece)
            .for_each(|(j, c)| *c = cost(j));
    } else {
        costs.iter_mut().enumerate().for_each(|(j, c)| *c = cost(j));
    }
}

/// Runs one swarm per stream, in lockstep: each iteration moves every swarm (draws on this thread, swarm by
/// swarm), then evaluates all their particles in one batch. `observe` is called on this thread after every
/// iteration with the best over all swarms, and may stop the run by returning `ControlFlow::Break`.
pub fn run_many(
    objective: &impl Objective,
    config: &SwarmConfig,
    streams: Vec<Stream>,
    parallel: bool,
    observe: impl FnMut(Progress<'_>) -> ControlFlow<()>,
) -> Result<Vec<SwarmResult>> {
    run_many_until(objective, config, streams, parallel, None, observe)
}

/// [`run_many`], where each swarm stops on its own once it has settled (`settle`). A settled swarm keeps its
/// best: its history repeats it to the last iteration, and the observer still sees every iteration.
pub fn run_many_until(
    objective: &impl Objective,
    config: &SwarmConfig,
    streams: Vec<Stream>,
    parallel: bool,
    settle: Option<Settle>,
    mut observe: impl FnMut(Progress<'_>) -> ControlFlow<()>,
) -> Result<Vec<SwarmResult>> {
    let dimension = objective.dimension();
    config.validate(dimension)?;
    if !(1..=MAX_SWARMS).contains(&streams.len()) {
        return Err(HoprsError::invalid(
            "starts",
            &format!("an integer in [1, {MAX_SWARMS}]"),
            streams.len(),
        ));
    }
    let mut swarms: Vec<Swarm> = streams.into_iter().map(|s| Swarm::new(config, s)).collect();
    let mut costs = vec![0.0; swarms.len() * config.particles];
    let mut histories = vec![Vec::with_capacity(config.iterations); swarms.len()];
    // The swarms still moving, and the iterations each has run.
    let mut moving: Vec<usize> = (0..swarms.len()).collect();
    let mut moved = vec![0; swarms.len()];
    evaluate(objective, &swarms, &moving, dimension, parallel, &mut costs);
    for (s, c) in swarms.iter_mut().zip(costs.chunks(config.particles)) {
        s.absorb(c);
    }
    let mut stopped = false;
    for k in 0..config.iterations {
        let w = config.inertia(k);
        for &s in &moving {
            swarms[s].step(config, w);
        }
        evaluate(objective, &swarms, &moving, dimension, parallel, &mut costs);
        for (&s, c) in moving.iter().zip(costs.chunks(config.particles)) {
            swarms[s].absorb(c);
            moved[s] = k + 1;
        }
        for (s, h) in swarms.iter().zip(&mut histories) {
            h.push(s.best_cost);
        }
        if let Some(settle) = settle {
            moving.retain(|&s| !settle.settled(&histories[s]));
        }
        let leader = leader(&swarms);
        let flow = observe(Progress {
            iteration: k + 1,
            best_cost: swarms[leader].best_cost,
            best: &swarms[leader].best,
        });
        if flow.is_break() && k + 1 < config.iterations {
            stopped = true;
            break;
        }
    }
    Ok(swarms
        .into_iter()
        .zip(histories)
        .zip(moved)
        .map(|((s, history), moved)| SwarmResult {
            best: s.best,
            best_cost: s.best_cost,
            history,
            evaluations: config.particles * (moved + 1),
            stopped,
        })
        .collect())
}

/// The swarm with the lowest best cost (the first on ties).
fn leader(swarms: &[Swarm]) -> usize {
    super::first_min(swarms.iter().map(|s| s.best_cost))
}

/// Runs a single swarm from `stream`; see [`run_many`].
pub fn run(
    objective: &impl Objective,
    config: &SwarmConfig,
    stream: &Stream,
    parallel: bool,
    observe: impl FnMut(Progress<'_>) -> ControlFlow<()>,
) -> Result<SwarmResult> {
    let mut all = run_many(objective, config, vec![stream.clone()], parallel, observe)?;
    Ok(all.remove(0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::testing::{stop_at, NanRight, Rastrigin, Rosenbrock, Slope, Sphere};

    fn config(dimension: usize, iterations: usize) -> SwarmConfig {
        SwarmConfig {
            particles: 20,
            iterations,
            ..SwarmConfig::paper(dimension, 2.0, 0.5)
        }
    }

    #[test]
    fn finds_the_minimum_of_the_sphere() {
        let r = run(
            &Sphere {
                dimension: 4,
                shift: 0.5,
            },
            &config(4, 300),
            &Stream::new(1),
            true,
            |_| ControlFlow::Continue(()),
        )
        .unwrap();
        assert!(r.best_cost < 1e-10, "{}", r.best_cost);
        assert!(r.best.iter().all(|v| (v - 0.5).abs() < 1e-5));
        assert_eq!(r.evaluations, 20 * 301);
        assert!(r.history.windows(2).all(|w| w[1] <= w[0]));
    }

    #[test]
    fn finds_the_minimum_of_rosenbrock() {
        let r = run(
            &Rosenbrock(2),
            &config(2, 2000),
            &Stream::new(3),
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
    fn finds_the_global_minimum_of_rastrigin() {
        let c = SwarmConfig {
            particles: 40,
            iterations: 400,
            ..SwarmConfig::paper(2, 5.12, 1.0)
        };
        let r = run(&Rastrigin(2), &c, &Stream::new(5), false, |_| {
            ControlFlow::Continue(())
        })
        .unwrap();
        assert!(r.best_cost < 1e-8, "{}", r.best_cost);
        assert!(r.best.iter().all(|v| v.abs() < 1e-4), "{:?}", r.best);
    }

    #[test]
    fn parallel_and_serial_runs_are_identical() {
        // Enough particles that the batch really is spread over threads.
        let c = SwarmConfig {
            particles: MIN_PARALLEL_BATCH + 5,
            ..config(4, 30)
        };
        let a = run(
            &Sphere {
                dimension: 4,
                shift: 0.5,
            },
            &c,
            &Stream::new(9),
            true,
            |_| ControlFlow::Continue(()),
        )
        .unwrap();
        let b = run(
            &Sphere {
                dimension: 4,
                shift: 0.5,
            },
            &c,
            &Stream::new(9),
            false,
            |_| ControlFlow::Continue(()),
        )
        .unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn positions_stay_in_range_and_observer_stops() {
        let mut calls = 0;
        let r = run(
            &Slope(2),
            &config(2, 100),
            &Stream::new(0),
            false,
            stop_at(10, &mut calls),
        )
        .unwrap();
        assert!(r.stopped && calls == 10 && r.history.len() == 10);
        assert!(r.best.iter().all(|&v| v <= 2.0));
        assert!((r.best_cost + 4.0).abs() < 0.1);
    }

    #[test]
    fn nan_costs_never_win() {
        let r = run(&NanRight, &config(1, 50), &Stream::new(2), false, |_| {
            ControlFlow::Continue(())
        })
        .unwrap();
        assert!(r.best_cost.is_finite() && r.best[0] <= 0.0);
    }

    #[test]
    fn refuses_bad_settings() {
        let mut c = config(2, 10);
        c.particles = 0;
        assert!(run(&Rosenbrock(2), &c, &Stream::new(0), false, |_| {
            ControlFlow::Continue(())
        })
        .is_err());
        let mut c = config(2, 10);
        c.upper[1] = c.lower[1];
        let e = run(&Rosenbrock(2), &c, &Stream::new(0), false, |_| {
            ControlFlow::Continue(())
        })
        .unwrap_err();
        assert!(e.to_string().contains("Swarm.upper[1]"));
    }
}

#[cfg(test)]
mod many {
    use super::*;
    use crate::optim::testing::Sphere;

    #[test]
    fn each_swarm_follows_its_own_stream() {
        let config = SwarmConfig {
            particles: 10,
            iterations: 40,
            ..SwarmConfig::paper(3, 1.0, 0.2)
        };
        let mut root = Stream::new(4);
        let streams: Vec<Stream> = (0..3).map(|_| root.split()).collect();
        let together = run_many(
            &Sphere {
                dimension: 3,
                shift: -0.25,
            },
            &config,
            streams.clone(),
            true,
            |_| ControlFlow::Continue(()),
        )
        .unwrap();
        for (stream, joint) in streams.iter().zip(&together) {
            let alone = run(
                &Sphere {
                    dimension: 3,
                    shift: -0.25,
                },
                &config,
                stream,
                false,
                |_| ControlFlow::Continue(()),
            )
            .unwrap();
            assert_eq!(&alone, joint);
        }
        assert_ne!(together[0].best, together[1].best);
    }

    #[test]
    fn a_settled_swarm_stops_and_keeps_its_best() {
        let sphere = Sphere {
            dimension: 3,
            shift: -0.25,
        };
        let config = SwarmConfig {
            particles: 20,
            iterations: 400,
            ..SwarmConfig::paper(3, 2.0, 0.5)
        };
        let mut root = Stream::new(9);
        let streams: Vec<Stream> = (0..3).map(|_| root.split()).collect();
        let settle = Settle {
            patience: 10,
            tolerance: 1e-3,
        };
        let mut seen = 0;
        let settled = run_many_until(
            &sphere,
            &config,
            streams.clone(),
            false,
            Some(settle),
            |p| {
                seen = p.iteration;
                ControlFlow::Continue(())
            },
        )
        .unwrap();
        let full = run_many(&sphere, &config, streams, false, |_| {
            ControlFlow::Continue(())
        })
        .unwrap();
        assert_eq!(seen, 400);
        for (s, f) in settled.iter().zip(&full) {
            assert!(
                !s.stopped && s.evaluations < f.evaluations / 2,
                "{}",
                s.evaluations
            );
            assert_eq!(s.history.len(), 400);
            let moved = s.evaluations / 20 - 1;
            // Until it settled, the same run; from then on its best stays.
            assert_eq!(s.history[..moved], f.history[..moved]);
            assert!(s.history[moved..]
                .iter()
                .all(|c| c.to_bits() == s.best_cost.to_bits()));
            assert!(settle.settled(&s.history[..moved]));
            assert!(!settle.settled(&s.history[..moved - 1]));
            assert!(f.best_cost <= s.best_cost && s.best_cost < 1e-2);
        }
    }
}
