//! The continuation in a tree's ranges, the two-joint [`tighten`](crate::planning::solvers::continuation::tighten)
//! for k joints: from the optimum without them, the ranges start widened just enough to hold it and close in
//! on the problem's, each polish from the last one's motion, so that the motion keeps the way the free optimum
//! reaches the target while the ranges close in (a replan whose polish stalled against a range).

use crate::error::Result;
use crate::planning::problem::tree::TreeProblem;
use crate::planning::solvers::continuation::LEAD_MIN_STEP;
use crate::planning::solvers::tree_polish::{polish_tree_bounded, TreePolished};

/// Most polishes of one continuation, the two-joint continuations' bound.
const MAX_CONTINUATION_STEPS: usize = 60;

/// Each joint's range widened just enough to hold the motion `free` of `problem` (with the two-joint
/// continuation's margin, `1e-3` of the range and a unit), from its position's extremes.
fn holding(problem: &TreeProblem, free: &[f64]) -> Result<Vec<Option<(f64, f64)>>> {
    let basis = problem.basis()?;
    let mut breaches = Vec::new();
    problem.range_breaches(&basis, free, |high, low| breaches.push((high, low)));
    let mut breaches = breaches.into_iter();
    Ok(problem
        .ranges
        .iter()
        .map(|range| {
            let (low, high) = (*range)?;
            let (above, below) = breaches.next()?;
            let margin = 1e-3 * (1.0 + high - low);
            Some((
                low.min(low - below - margin),
                high.max(high + above + margin),
            ))
        })
        .collect())
}

/// The ranges `wide` moved a `fraction` of the way to `tight`, joint by joint.
fn between(
    wide: &[Option<(f64, f64)>],
    tight: &[Option<(f64, f64)>],
    fraction: f64,
) -> Vec<Option<(f64, f64)>> {
    wide.iter()
        .zip(tight)
        .map(|(w, t)| {
            w.zip(*t)
                .map(|(w, t)| (w.0 + fraction * (t.0 - w.0), w.1 + fraction * (t.1 - w.1)))
        })
        .collect()
}

/// The continuation in the ranges from `free`, the optimum of `problem` without them: polishes (each within
/// `max_iterations` SQP iterations) of the ranges closing in from ones that hold `free` to `problem`'s. A step
/// whose polish converges doubles the next; one whose polish fails is halved, down to [`LEAD_MIN_STEP`] of the
/// way (past a stall the search or the plan in force takes over). `None` where it stalls.
pub fn tighten_tree(
    problem: &TreeProblem,
    free: &[f64],
    max_iterations: usize,
) -> Result<Option<TreePolished>> {
    let wide = holding(problem, free)?;
    let mut last = free.to_vec();
    let (mut done, mut step) = (0.0_f64, 1.0_f64);
    for _ in 0..MAX_CONTINUATION_STEPS {
        let next = (done + step).min(1.0);
        let at = TreeProblem {
            ranges: between(&wide, &problem.ranges, next),
            ..problem.clone()
        };
        let polished = polish_tree_bounded(&at, &last, max_iterations)?;
        if polished.converged {
            if next >= 1.0 {
                return Ok(Some(polished));
            }
            last = polished.params;
            done = next;
            step *= 2.0;
        } else {
            // The same polish from the same motion would fail again: a step past the end is halved until it
            // falls short of it.
            step *= 0.5;
            while done + step >= 1.0 && next >= 1.0 && step >= LEAD_MIN_STEP {
                step *= 0.5;
            }
            if step < LEAD_MIN_STEP {
                break;
            }
        }
    }
    Ok(None)
}
