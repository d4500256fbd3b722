//! Plans by the thousand: one problem planned for many rows of targets (and, per row, start states or
//! momenta), in parallel over the rows.
//!
//! Each row is an independent plan with its own seed, derived from the batch's seed and the row's index
//! ([`row_seed`]), and runs on one thread: a row's result is bit-identical whatever the thread count, the
//! batch size or the order of the rows. A row that fails (an infeasible target, a bad value) is a failed
//! row; it never stops the batch.

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::error::{HoprsError, Result};
use crate::optim::pso::SwarmConfig;
use crate::planning::problem::definition::Problem;
use crate::planning::run::optimize::optimize;
use crate::planning::run::options::RunOptions;
use crate::planning::run::plan::Plan;

/// What one row changes in the batch's problem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// The target `q_f`.
    pub target: Vector3<f64>,
    /// The start `q_0`, where it differs from the problem's.
    pub start: Option<Vector3<f64>>,
    /// The angular momentum `L0`, where it differs from the robot's.
    pub momentum: Option<f64>,
}

impl Row {
    /// `problem` with this row's target, start and momentum.
    pub fn apply(&self, problem: &Problem) -> Problem {
        let mut p = problem.clone();
        p.target = self.target;
        if let Some(start) = self.start {
            p.start = start;
        }
        if let Some(momentum) = self.momentum {
            p.robot.momentum = momentum;
        }
        p
    }
}

/// SplitMix64's finaliser: a bijection of `u64` that mixes every bit into every other.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of row `index` of a batch planned with `seed`: distinct rows get unrelated streams, and a row's
/// seed does not depend on the other rows.
pub fn row_seed(seed: u64, index: u64) -> u64 {
    mix(seed ^ mix(index))
}

/// Plans every row of `rows` on `problem` with `swarm` and `options` (its `seed` is the batch's; row `i` is
/// row `first + i` of the whole batch, uses its [`row_seed`] and runs serially, so a batch cut into chunks
/// gives the rows the whole batch gives). `done` counts the rows finished; once `stop` is set, rows not yet
/// started fail as stopped and running ones stop their swarms.
pub fn plan_many(
    problem: &Problem,
    swarm: &SwarmConfig,
    options: RunOptions,
    rows: &[Row],
    first: u64,
    parallel: bool,
    done: &AtomicUsize,
    stop: &AtomicBool,
) -> Vec<Result<Plan>> {
    let plan_row = |(index, row): (usize, &Row)| -> Result<Plan> {
        if stop.load(Ordering::Relaxed) {
            return Err(HoprsError::Numerical(
                "stopped before this row was planned".into(),
            ));
        }
        let row_options = RunOptions {
            seed: row_seed(options.seed, first + index as u64),
            parallel: false,
            ..options
        };
        let observe = |_: crate::optim::pso::Progress<'_>| {
            if stop.load(Ordering::Relaxed) {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        };
        let outcome = optimize(&row.apply(problem), swarm, row_options, observe);
        done.fetch_add(1, Ordering::Relaxed);
        outcome
    };
    if parallel {
        rows.par_iter().enumerate().map(plan_row).collect()
    } else {
        rows.iter().enumerate().map(plan_row).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_independent_of_order_and_threads() {
        let rows: Vec<Row> = [(-0.5, 0.1, 0.2), (0.3, 0.2, -0.1), (0.1, 0.05, 0.3)]
            .iter()
            .map(|&(a, b, c)| Row {
                target: Vector3::new(a, b, c),
                start: None,
                momentum: None,
            })
            .collect();
        let swarm = SwarmConfig {
            iterations: 30,
            ..SwarmConfig::paper(6, 0.5, 0.1)
        };
        let run = |rows: &[Row], parallel| {
            let (done, stop) = (AtomicUsize::new(0), AtomicBool::new(false));
            let out = plan_many(
                &Problem::default(),
                &swarm,
                RunOptions::default(),
                rows,
                0,
                parallel,
                &done,
                &stop,
            );
            assert_eq!(done.load(Ordering::Relaxed), rows.len());
            out.into_iter()
                .map(|r| r.unwrap().params)
                .collect::<Vec<_>>()
        };
        let serial = run(&rows, false);
        assert_eq!(serial, run(&rows, true));
        // Row 0 alone, with its own seed, is row 0 of the batch.
        let alone = optimize(
            &rows[0].apply(&Problem::default()),
            &swarm,
            RunOptions {
                seed: row_seed(0, 0),
                ..RunOptions::default()
            },
            |_| ControlFlow::Continue(()),
        )
        .unwrap();
        assert_eq!(alone.params, serial[0]);
        assert_ne!(row_seed(0, 0), row_seed(0, 1));
        assert_ne!(row_seed(0, 1), row_seed(1, 0));
    }
}
