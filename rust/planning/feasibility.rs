//! Whether any motion within the robot's limits can meet a request, and what it can reach where none can.
//!
//! Everything but `theta(T)` is linear in the knot values: `psi(T) = psi_f` and `l(T) = l_f` are the affine
//! set of [`Subspace`], and each limit at a fixed time is a half-space. Finding a point of their intersection
//! is a least distance program over the subspace; the limits at sample times are a relaxation of the exact
//! set, so a program without solution proves that no motion exists, and one with a solution is refined by
//! adding the exact extremes it breaks. `theta(T)` is then the one nonlinear condition, reached by
//! continuation: polishes whose `theta` target moves step by step from a motion within the limits.

use nalgebra::DVector;

use crate::dynamics::limits::Limits;
use crate::error::{HoprsError, Result};
use crate::optim::nnls::least_distance;
use crate::planning::limits::{Bounded, Limit, LimitSet};
use crate::planning::objective::Planner;
use crate::planning::polish::{polish, PolishSettings, Polished};
use crate::planning::problem::Problem;
use crate::planning::subspace::Subspace;

/// Most polishes of one continuation.
const MAX_CONTINUATION_STEPS: usize = 60;

/// The shortest step of a continuation, as a fraction of the whole way.
const MIN_STEP: f64 = 1e-4;

/// Sample times per knot interval of the first relaxation.
const SAMPLES: usize = 8;

/// A limit counts as held when broken by at most this much.
const HELD: f64 = 1e-12;

/// The `lambda` nearest the affine set's origin that meets the linear terminal conditions and every limit
/// but `skip`, or `None` where the limits at sample times already exclude every motion (a proof that none
/// exists). Where the rounds of refinement run out before every extreme holds, the last point is returned.
fn linear_point(
    limits: &LimitSet,
    subspace: &Subspace,
    skip: Option<usize>,
) -> Option<DVector<f64>> {
    let (origin, z) = (subspace.origin(), subspace.basis());
    let mut rows = limits.sample_rows(SAMPLES, skip);
    let mut lambda = origin.clone();
    for _ in 0..30 {
        let g = nalgebra::DMatrix::from_rows(
            &rows.iter().map(|(r, _)| r.transpose()).collect::<Vec<_>>(),
        );
        let f = DVector::from_iterator(rows.len(), rows.iter().map(|(r, h)| h - r.dot(origin)));
        let ld = least_distance(&(&g * z), &f)?;
        lambda = origin + z * ld.z;
        let broken: Vec<_> = limits
            .constraints(lambda.as_slice())
            .into_iter()
            .filter(|c| Some(c.limit) != skip && c.margin < -HELD)
            .collect();
        if broken.is_empty() {
            break;
        }
        rows.extend(broken.into_iter().map(|c| (c.row, c.rhs)));
    }
    Some(lambda)
}

/// A `lambda` that meets `psi(T) = psi_f`, `l(T) = l_f` and every limit, or [`HoprsError::Infeasible`]
/// naming the limits without which a motion would exist.
pub fn within_limits(planner: &Planner, limits: &LimitSet) -> Result<DVector<f64>> {
    let subspace = Subspace::new(planner)?;
    if let Some(lambda) = linear_point(limits, &subspace, None) {
        return Ok(lambda);
    }
    let in_way: Vec<String> = (0..limits.bounds.len())
        .filter(|&b| linear_point(limits, &subspace, Some(b)).is_some())
        .map(|b| limits.bounds[b].describe())
        .collect();
    let p = planner.problem();
    let reason = if in_way.is_empty() {
        format!(
            "the limits together ({})",
            limits
                .bounds
                .iter()
                .map(Bounded::describe)
                .collect::<Vec<_>>()
                .join(", ")
        )
    } else {
        in_way.join(" and ")
    };
    Err(HoprsError::Infeasible(format!(
        "no motion within the robot's limits moves psi from {} to {} rad and l from {} to {} m in {} s: \
         {reason} {} in the way",
        short(p.start.x),
        short(p.target.x),
        short(p.start.y),
        short(p.target.y),
        short(p.duration),
        if in_way.len() == 1 { "is" } else { "are" }
    )))
}

/// How far a [`homotopy`] got.
#[derive(Debug, Clone, PartialEq)]
pub struct Homotopy {
    /// The polished motion of the problem itself, where the homotopy got there.
    pub reached: Option<Polished>,
    /// The last motion polished on the way (the start where none was).
    pub last: Vec<f64>,
}

/// The one continuation of the plan: polishes the problems `at(s)` for `s` rising from 0 (the problem `start`
/// solves) to 1 (`planner`'s own), each from the last one's motion. A step whose polish converges doubles the
/// next; one whose polish fails is halved (a step already past `s = 1` halved until it falls short of it, as
/// the same polish from the same motion would fail again), down to [`MIN_STEP`].
pub fn homotopy(
    planner: &Planner,
    start: &[f64],
    settings: &PolishSettings,
    at: impl Fn(f64) -> Problem,
) -> Result<Homotopy> {
    let mut last = start.to_vec();
    let (mut done, mut step) = (0.0_f64, 1.0_f64);
    for _ in 0..MAX_CONTINUATION_STEPS {
        let next = (done + step).min(1.0);
        let problem = if next >= 1.0 {
            planner.problem().clone()
        } else {
            at(next)
        };
        let polished = polish(&Planner::new(problem)?, &last, settings)?;
        if polished.converged {
            if next >= 1.0 {
                return Ok(Homotopy {
                    reached: Some(polished),
                    last,
                });
            }
            last = polished.params;
            done = next;
            step *= 2.0;
        } else {
            step *= 0.5;
            while done + step >= 1.0 && next >= 1.0 && step >= MIN_STEP {
                step *= 0.5;
            }
            if step < MIN_STEP {
                break;
            }
        }
    }
    Ok(Homotopy {
        reached: None,
        last,
    })
}

/// The continuation in `theta_f`: from `start` (a motion within the limits) the target's `theta` moves from
/// the start's `theta(T)` to `goal`.
pub fn continuation(
    planner: &Planner,
    start: &[f64],
    goal: f64,
    settings: &PolishSettings,
) -> Result<Homotopy> {
    let from = planner.final_state(start)?.z;
    let mut problem = planner.problem().clone();
    problem.target.z = goal;
    let toward = Planner::new(problem)?;
    homotopy(&toward, start, settings, |s| {
        let mut p = toward.problem().clone();
        p.target.z = from + s * (goal - from);
        p
    })
}

/// The limits `wide` moved a `fraction` of the way to `tight`, range by range.
fn between(wide: &Limits, tight: &Limits, fraction: f64) -> Limits {
    let mix = |w: Option<(f64, f64)>, t: Option<(f64, f64)>| {
        w.zip(t)
            .map(|(w, t)| (w.0 + fraction * (t.0 - w.0), w.1 + fraction * (t.1 - w.1)))
    };
    Limits {
        leg: mix(wide.leg, tight.leg),
        hip: mix(wide.hip, tight.hip),
        speed: mix(wide.speed, tight.speed),
        acceleration: mix(wide.acceleration, tight.acceleration),
    }
}

/// The robot's limits widened just enough to hold the motion `lambda` (with a small margin).
fn holding(limits: &LimitSet, tight: &Limits, lambda: &[f64]) -> Limits {
    let mut wide = *tight;
    for e in limits.extents(lambda) {
        let margin = 1e-3 * (1.0 + e.bounded.high - e.bounded.low);
        let (low, high) = (
            e.bounded.low.min(e.lowest.0 - margin),
            e.bounded.high.max(e.highest.0 + margin),
        );
        match e.bounded.limit {
            Limit::Hip => wide.hip = Some((low, high)),
            Limit::Leg => wide.leg = Some((low, high)),
            Limit::Speed(k) | Limit::Acceleration(k) => {
                let bounds = if matches!(e.bounded.limit, Limit::Speed(_)) {
                    &mut wide.speed
                } else {
                    &mut wide.acceleration
                };
                if let Some(b) = bounds.as_mut() {
                    let reach = (-low).max(high);
                    if k == 0 {
                        b.0 = reach;
                    } else {
                        b.1 = reach;
                    }
                }
            }
        }
    }
    wide
}

/// The continuation in the limits: from `free`, the optimum of the same problem without them, the limits
/// start widened to hold `free` and tighten to the robot's. The motion keeps the way `free` reaches the target
/// (how it swings and pumps the leg) while the limits close in, which a search within the limits may never
/// find. `None` where it stalls.
pub fn tighten(
    planner: &Planner,
    limits: &LimitSet,
    free: &[f64],
    settings: &PolishSettings,
) -> Result<Option<Polished>> {
    let tight = planner.problem().robot.limits;
    let wide = holding(limits, &tight, free);
    Ok(homotopy(planner, free, settings, |s| {
        let mut p = planner.problem().clone();
        p.robot.limits = between(&wide, &tight, s);
        p
    })?
    .reached)
}

/// `x` to four decimals without trailing zeros, for messages: `-0.7854`, `0.25`, `5`.
fn short(x: f64) -> String {
    let text = format!("{x:.4}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" {
        "0".into()
    } else {
        text.into()
    }
}

/// [`HoprsError::Infeasible`] for a `theta` target outside the `range` of `theta(T)` found within the limits.
pub fn out_of_reach(planner: &Planner, limits: &LimitSet, range: (f64, f64)) -> HoprsError {
    let p = planner.problem();
    let found = if range.1 - range.0 > 1e-9 * (1.0 + range.0.abs()) {
        format!("theta(T) spans about [{:.4}, {:.4}] rad", range.0, range.1)
    } else {
        // Neither continuation could move theta(T): the motion within the limits is all there is to go on.
        format!("theta(T) could not be moved from about {:.4} rad", range.0)
    };
    HoprsError::Infeasible(format!(
        "theta target {} rad is out of reach: with {}, {found} for psi(T) = {} rad and l(T) = {} m in {} s \
         (found by continuation from motions within the limits)",
        short(p.target.z),
        limits.bounds.iter().map(Bounded::describe).collect::<Vec<_>>().join(" and "),
        short(p.target.x),
        short(p.target.y),
        short(p.duration)
    ))
}
