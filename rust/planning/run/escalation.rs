//! The escalation of a limited run: where the best motion of its first round presses on a limit, a second
//! round searches, and then stages of swarms, until the best optimum found has been reached by several of them.

use std::ops::ControlFlow;

use crate::dynamics::limits::Limits;
use crate::error::Result;
use crate::optim::pso::{first_min, Progress, Stream, SwarmConfig};
use crate::planning::problem::objective::Planner;
use crate::planning::run::rounds::{Found, Run};
use crate::planning::solvers::polish::{polish, PolishSettings, Polished};

/// Stages of `2 x starts` swarms that search on where the best of a limited plan's first two rounds presses on
/// a limit: one, and more while the polishes disagree ([`disagree`]), at most 56 more swarms beside the first
/// 8 with the paper's swarm.
pub const ESCALATION_STAGES: usize = 7;

/// Swarms that must have reached the best optimum found before an escalated search stops ([`settled`]).
const SETTLED_HITS: usize = 4;

/// True where at least [`SETTLED_HITS`] swarms' polishes, among at least 16 swarms, led to the lowest energy
/// found (to [`SAME_ENERGY`]): a basin that one swarm in three reaches is then missed by all 16 about once
/// in 700 plans, and one that one in two reaches about once in 65,000.
fn settled(landed: &[Option<f64>]) -> bool {
    let energies: Vec<f64> = landed.iter().flatten().copied().collect();
    let Some(best) = energies.iter().copied().reduce(f64::min) else {
        return false;
    };
    let hits = energies
        .iter()
        .filter(|&&e| (e - best).abs() <= SAME_ENERGY * best.abs().max(1e-300))
        .count();
    landed.len() >= 16 && hits >= SETTLED_HITS
}

/// `swarm` on a box twice as wide, its velocity clamp with it: the search of every other escalation stage
/// (a box that would not be finite twice as wide stays as it is).
/// On ten stroke-active targets whose best optimum some seeds missed, 16 seeds each, the stages that alternate
/// the boxes missed it 11 times in 160 plans where stages on the swarm's own box missed it 12 times, in about
/// 15% less time.
fn wider(swarm: &SwarmConfig) -> SwarmConfig {
    let twice = |v: &[f64]| v.iter().map(|x| 2.0 * x).collect::<Vec<_>>();
    let wide = SwarmConfig {
        lower: twice(&swarm.lower),
        upper: twice(&swarm.upper),
        max_velocity: twice(&swarm.max_velocity),
        ..swarm.clone()
    };
    let finite = wide
        .lower
        .iter()
        .chain(&wide.upper)
        .chain(&wide.max_velocity)
        .all(|v| v.is_finite());
    if finite {
        wide
    } else {
        swarm.clone()
    }
}

/// Converged optima this close in energy (relative) are one.
const SAME_ENERGY: f64 = 1e-7;

/// True where the best converged polish presses on a limit (or none converged): the landscape may then hold
/// several optima, and a second round searches.
fn pressed(polished: &[Polished]) -> bool {
    polished
        .iter()
        .filter(|p| p.converged)
        .min_by(|a, b| a.energy.total_cmp(&b.energy))
        .is_none_or(|p| !p.active.is_empty())
}

/// True where the polishes do not all reach one optimum: one failed, or two converged to energies apart.
fn disagree(polished: &[Polished]) -> bool {
    let mut energies = polished.iter().map(|p| p.converged.then_some(p.energy));
    let Some(Some(first)) = energies.next() else {
        return true;
    };
    energies.any(|e| e.is_none_or(|e| (e - first).abs() > SAME_ENERGY * first.abs().max(1e-300)))
}

/// The optimum of `planner`'s problem without its limits, polished from `start`; `None` where that polish
/// does not converge.
fn free_optimum(
    planner: &Planner,
    start: &[f64],
    settings: &PolishSettings,
) -> Result<Option<Vec<f64>>> {
    let mut free = planner.problem().clone();
    free.robot.limits = Limits::NONE;
    let polished = polish(&Planner::new(free)?, start, settings)?;
    Ok(polished.converged.then_some(polished.params))
}

/// `lambda` with the leg's control played backwards in time, `u2(t) -> u2(T - t)`: its knot values reversed,
/// for a spline on the problem's uniform knots pinned to zero at both ends (`None` for other controls). The
/// leg's end `l(T)` stays as it was (the knots' weights are symmetric), and so does the hip's motion.
fn leg_reversed(planner: &Planner, lambda: &[f64]) -> Option<Vec<f64>> {
    let basis = planner.basis().spline()?;
    if basis.start(1) != 0.0 {
        return None;
    }
    let mut reversed = lambda.to_vec();
    reversed[basis.len()..].reverse();
    Some(reversed)
}

/// Where the best motion of a limited run's first round presses on a limit (and no swarm was stopped): the
/// second round on `second`, its streams, then the escalation's stages on the next streams of `root`.
pub(super) fn search_on(
    run: &Run<'_>,
    found: &mut Found,
    second: Vec<Stream>,
    root: &mut Stream,
    settings: &PolishSettings,
    observe: &mut dyn FnMut(Progress<'_>) -> ControlFlow<()>,
) -> Result<()> {
    if pressed(&found.polished) && !found.stopped() {
        second_round(run, found, second, settings, observe)?;
        escalate(run, found, root, settings, observe)?;
    }
    Ok(())
}

/// The second round: as many swarms as the first, on `second`, their bests polished with the optimum without
/// the limits beside them.
fn second_round(
    run: &Run<'_>,
    found: &mut Found,
    second: Vec<Stream>,
    settings: &PolishSettings,
    observe: &mut dyn FnMut(Progress<'_>) -> ControlFlow<()>,
) -> Result<()> {
    let (mut b, r) = run.search(run.swarm, second, observe)?;
    // Beside the second round's bests, the optimum without the limits: the limited polish from
    // there keeps the way the free motion reaches the target, a basin the swarms, searching within
    // the limits, may reach one time in fifty. And the same motion with the leg's stroke played
    // backwards in time: where the stroke is pressed, the leg can be out early in the hip's swing
    // or late, two basins apart, and the free motion's start leads to one of them.
    let search_best = &found.bests[first_min(found.runs.iter().map(|r| r.best_cost))];
    if let Some(free) = free_optimum(
        run.coarse.as_ref().unwrap_or(&run.planner),
        search_best,
        settings,
    )? {
        let reversed = leg_reversed(&run.planner, &free);
        b.push(free);
        b.extend(reversed);
    }
    let more = run.polish_all(&b, &mut found.known, settings)?;
    found.add(b, r, more);
    Ok(())
}

/// The escalation's stages of `2 x starts` swarms each, on the next streams of `root`.
///
/// A limit that shapes the optimum leaves several basins within the limits, and a swarm may land in
/// the best one time in ten: eight swarms that agree can all have missed it. Stages of as many swarms
/// again search on, one at least, and more while the polishes disagree, until the best optimum has
/// been reached by several swarms ([`settled`]) or [`ESCALATION_STAGES`] have run. Every other
/// stage searches a box twice as wide ([`wider`]): its swarms land in other basins than those of
/// the box that every earlier swarm searched.
fn escalate(
    run: &Run<'_>,
    found: &mut Found,
    root: &mut Stream,
    settings: &PolishSettings,
    observe: &mut dyn FnMut(Progress<'_>) -> ControlFlow<()>,
) -> Result<()> {
    let stage = 2 * run.options.starts;
    let wide = wider(run.swarm);
    for k in 0..ESCALATION_STAGES {
        let done = !disagree(&found.polished) || settled(&found.landed);
        if (k > 0 && done) || found.stopped() {
            break;
        }
        let streams = (0..stage).map(|_| root.split()).collect();
        let box_of_stage = if k % 2 == 0 { &wide } else { run.swarm };
        let (b, r) = run.search(box_of_stage, streams, observe)?;
        let more = run.polish_all(&b, &mut found.known, settings)?;
        found.add(b, r, more);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_escalated_search_settles_once_enough_swarms_reach_its_best() {
        let mut landed = vec![
            Some(7.5),
            Some(7.3),
            None,
            Some(7.3 * (1.0 + 1e-9)),
            Some(8.2),
        ];
        landed.extend([Some(7.5); 11]);
        // 16 swarms, two at the best: not settled.
        assert_eq!(landed.len(), 16);
        assert!(!settled(&landed));
        landed.extend([Some(7.3), Some(7.3)]);
        assert!(settled(&landed));
        // Four hits among fewer than 16 swarms are not enough.
        assert!(!settled(&[Some(1.0); 8]));
        assert!(!settled(&[None; 20]));
    }

    #[test]
    fn the_reversed_leg_keeps_the_ends_of_the_hip_and_the_leg() {
        let planner =
            Planner::new(crate::planning::problem::definition::Problem::default()).unwrap();
        let lambda = [0.3, -0.1, 0.5, 0.2, 0.1, 0.4, -0.2, 0.3];
        let reversed = leg_reversed(&planner, &lambda).unwrap();
        assert_eq!(&reversed[..4], &lambda[..4]);
        assert_eq!(&reversed[4..], &[0.3, -0.2, 0.4, 0.1]);
        let (a, b) = (
            planner.final_state(&lambda).unwrap(),
            planner.final_state(&reversed).unwrap(),
        );
        assert!(
            (a.x - b.x).abs() < 1e-14 && (a.y - b.y).abs() < 1e-14,
            "{a} {b}"
        );
        assert!((planner.energy(&lambda) - planner.energy(&reversed)).abs() < 1e-12);
    }

    #[test]
    fn polishes_disagree_where_one_fails_or_two_optima_differ() {
        let polished = |energy: f64, converged: bool| Polished {
            params: vec![0.0; 3],
            energy,
            final_state: nalgebra::Vector3::zeros(),
            multipliers: nalgebra::Vector3::zeros(),
            active: Vec::new(),
            kkt_residual: 0.0,
            violation: 0.0,
            iterations: 1,
            converged,
        };
        assert!(!disagree(&[
            polished(2.0, true),
            polished(2.0 + 1e-9, true)
        ]));
        assert!(disagree(&[polished(2.0, true), polished(2.1, true)]));
        assert!(disagree(&[polished(2.0, true), polished(2.0, false)]));
        assert!(disagree(&[]));
    }
}
