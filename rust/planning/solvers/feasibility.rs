//! Whether any motion within the robot's limits can meet a request, and what it can reach where none can.
//!
//! Everything but `theta(T)` is linear in the knot values: `psi(T) = psi_f` and `l(T) = l_f` are the affine
//! set of [`Subspace`], and each limit at a fixed time is a half-space. Finding a point of their intersection
//! is a least distance program over the subspace; the limits at sample times are a relaxation of the exact
//! set, so a program without solution proves that no motion exists, and one with a solution is refined by
//! adding the exact extremes it breaks. `theta(T)` is then the one nonlinear condition, reached by
//! continuation: polishes whose `theta` target moves step by step from a motion within the limits. Where it
//! stalls, an SQP on `theta(T)` itself finds how far it can go: its extremes within the limits, from as many
//! starts as [`crate::planning::solvers::reach`] gives it. A request beyond the extreme toward its target is refused
//! from those SQPs alone.

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use crate::dynamics::limits::Limits;
use crate::error::{HoprsError, Result};
use crate::optim::nnls::least_distance;
use crate::planning::derivatives::curvature::{derivatives, Derivatives};
use crate::planning::problem::definition::Problem;
use crate::planning::problem::limits::{Bounded, Limit, LimitSet};
use crate::planning::problem::objective::Planner;
use crate::planning::problem::subspace::Subspace;
use crate::planning::solvers::polish::{
    first_order, polish, range_and_null_space, working_set, working_set_step, FirstOrder,
    PolishSettings, Polished, ACTIVE,
};

/// Most polishes of one continuation.
const MAX_CONTINUATION_STEPS: usize = 60;

/// The shortest step of a continuation, as a fraction of the whole way.
const MIN_STEP: f64 = 1e-4;

/// The shortest step of the continuations that only lead on to something else where they stall: [`tighten`]
/// (a stall falls back on [`reach_theta`]) and the first continuation of [`reach_theta`] (a stall goes on to
/// [`extreme`] from its last motion). Past a stall the halving steps close in on where it lies, some 30
/// polishes from a hundredth of the way to a ten-thousandth, and that spends most of a refusal's time for
/// nothing the verdict needs.
const LEAD_MIN_STEP: f64 = 1e-2;

/// Sample times per knot interval of the first relaxation.
const SAMPLES: usize = 8;

/// Sample times per knot interval of the limits in each step of [`extreme`].
const STEP_SAMPLES: usize = 32;

/// How far beyond the largest violation a limit's row is left out of a least distance program.
const FAR: f64 = 100.0;

/// Rows per unknown that one least distance program of [`nearest`] holds before the rows its answer breaks
/// are added.
const ROUND_ROWS: usize = 4;

/// Largest envelope of an active extreme in [`extreme`]'s Hessian, `mu |a|^2 / |f''|`, relative to the size of
/// `theta(T)`'s own Hessian.
const ENVELOPE_CAP: f64 = 1e4;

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
/// the same polish from the same motion would fail again), down to `min_step`.
pub fn homotopy(
    planner: &Planner,
    start: &[f64],
    settings: &PolishSettings,
    min_step: f64,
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
            while done + step >= 1.0 && next >= 1.0 && step >= min_step {
                step *= 0.5;
            }
            if step < min_step {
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
/// the start's `theta(T)` to `goal`, in steps down to `min_step` of the way.
pub fn continuation(
    planner: &Planner,
    start: &[f64],
    goal: f64,
    settings: &PolishSettings,
    min_step: f64,
) -> Result<Homotopy> {
    let from = planner.final_state(start)?.z;
    let mut problem = planner.problem().clone();
    problem.target.z = goal;
    let toward = Planner::new(problem)?;
    homotopy(&toward, start, settings, min_step, |s| {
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
    Ok(homotopy(planner, free, settings, LEAD_MIN_STEP, |s| {
        let mut p = planner.problem().clone();
        p.robot.limits = between(&wide, &tight, s);
        p
    })?
    .reached)
}

/// A local extreme of `theta(T)` among the motions within the limits.
#[derive(Debug, Clone, PartialEq)]
pub struct Extreme {
    /// `theta(T)` there.
    pub theta: f64,
    /// The motion.
    pub params: Vec<f64>,
    /// True where the KKT conditions hold to the polish's tolerances; otherwise the motion is the last the
    /// iterations reached (within the limits, as every iterate is).
    pub converged: bool,
    /// SQP iterations taken.
    pub iterations: usize,
}

/// The local maximum (`highest`) or minimum of `theta(T)` subject to `psi(T) = psi_f`, `l(T) = l_f` and every
/// limit at every instant, from `start` (a motion that meets them): the polish's SQP with `theta(T)` as the
/// objective. Each step is the quadratic program on the exact linear inequalities of the current extremes
/// ([`LimitSet::constraints`]) with `theta(T)`'s exact Hessian ([`derivatives`]) plus the active extremes'
/// envelopes, made convex on the null space of the terminal rows and solved as a least distance program; near
/// the solution the limits with positive multipliers are kept as equalities for a Newton step on the true
/// Hessian. `theta(T)` is nearly linear where the limits decide its extremes, so a step runs far: the
/// convexified Hessian is floored to keep it within a trust radius, the program also holds the limits at
/// fixed sample times (which see how the extremes move within the step), and every trial point is projected
/// back onto the limits ([`restore`]): the iterates stay within them, and the line search compares `theta(T)`
/// alone.
pub fn extreme(
    planner: &Planner,
    limits: &LimitSet,
    start: &[f64],
    highest: bool,
    settings: &PolishSettings,
) -> Result<Extreme> {
    extreme_sampled(planner, limits, start, highest, settings, STEP_SAMPLES)
}

/// [`extreme`] with the limits held at `samples` fixed times per knot interval in each step's program (beside
/// the exact extremes): fewer rows where the extreme is only a start for another on the problem's
/// integrator.
pub fn extreme_sampled(
    planner: &Planner,
    limits: &LimitSet,
    start: &[f64],
    highest: bool,
    settings: &PolishSettings,
    samples: usize,
) -> Result<Extreme> {
    planner.check_params(start)?;
    let target = planner.problem().target;
    let sign = if highest { -1.0 } else { 1.0 };
    let terminal = |x: &DVector<f64>| -> Result<(f64, DVector<f64>)> {
        let q = planner.final_state(x.as_slice())?;
        Ok((
            q.z,
            DVector::from_column_slice(&[q.x - target.x, q.y - target.y]),
        ))
    };
    let rows_at = |x: &DVector<f64>| -> Result<DMatrix<f64>> {
        Ok(derivatives(planner, x.as_slice())?
            .jacobian
            .rows(0, 2)
            .into_owned())
    };
    let mut x = DVector::from_column_slice(start);
    let (_, c) = terminal(&x)?;
    if let Some(restored) = restore(limits, &rows_at(&x)?, &c, &x) {
        x = restored;
    }
    let samples = limits.sample_rows(samples, None);
    let mut radius = 1.0 + x.amax();
    let mut iterations = 0;
    loop {
        let (theta, c) = terminal(&x)?;
        let Derivatives {
            jacobian,
            theta_hessian,
        } = derivatives(planner, x.as_slice())?;
        let a = jacobian.rows(0, 2).into_owned();
        let g = jacobian.row(2).transpose() * sign;
        let constraints = limits.constraints(x.as_slice());
        let FirstOrder {
            worst,
            active,
            mu,
            stationarity,
            ..
        } = first_order(&a, &g, &constraints);
        let converged = worst <= settings.constraint_tolerance
            && c.amax() <= settings.constraint_tolerance
            && stationarity.amax() <= settings.kkt_tolerance * g.amax().max(1.0);
        if converged || iterations >= settings.max_iterations {
            return Ok(Extreme {
                theta,
                params: x.as_slice().to_vec(),
                converged,
                iterations,
            });
        }
        iterations += 1;
        // The Lagrangian's Hessian: theta(T)'s and the envelopes of the active extremes (the terminal rows left
        // are linear). An envelope whose extreme barely turns (`f''` near zero, as just past a knot where the
        // piece is nearly straight) is huge: the model it gives holds only while the extreme stays where it is,
        // and the steps it allows shrink to nothing, so the iterations crawl. Such envelopes are left out.
        let mut w = theta_hessian * sign;
        let cap = ENVELOPE_CAP * w.amax().max(1.0);
        for (k, r) in active.iter().enumerate() {
            if let Some((slope, scale)) = &r.turn {
                if mu[k] * scale * slope.norm_squared() <= cap {
                    w += slope * slope.transpose() * (mu[k] * scale);
                }
            }
        }
        let (y, z) = range_and_null_space(&a);
        let Some(p_range) = (&a * &y).lu().solve(&(-&c)).map(|py| &y * py) else {
            break;
        };
        let zwz = z.transpose() * &w * &z;
        let reduced = SymmetricEigen::new((&zwz + zwz.transpose()) * 0.5);
        let rhs = -(z.transpose() * (&g + &w * &p_range));
        let floor = (1e-8 * reduced.eigenvalues.amax()).max(rhs.norm() / radius);
        let clamped = reduced.eigenvalues.map(|e| e.abs().max(floor));
        let p_eq = &p_range
            + &z * (&reduced.eigenvectors
                * DMatrix::from_diagonal(&clamped.map(|e| 1.0 / e))
                * reduced.eigenvectors.transpose()
                * rhs);
        let lift =
            &z * &reduced.eigenvectors * DMatrix::from_diagonal(&clamped.map(|e| 1.0 / e.sqrt()));
        let mut linear: Vec<(DVector<f64>, f64)> = constraints
            .iter()
            .map(|r| (r.row.clone(), r.margin))
            .collect();
        linear.extend(
            samples
                .iter()
                .map(|(row, rhs)| (row.clone(), rhs - row.dot(&x))),
        );
        let rows = DMatrix::from_rows(
            &linear
                .iter()
                .map(|(r, _)| r.transpose())
                .collect::<Vec<_>>(),
        );
        let margins = DVector::from_iterator(linear.len(), linear.iter().map(|(_, m)| m.max(0.0)));
        let Some(shortest) = nearest(&rows * &lift, &margins - &rows * &p_eq) else {
            break;
        };
        let mut p = &p_eq + &lift * shortest;
        let working = working_set(&active, &mu);
        if !working.is_empty() {
            if let Some(step) = working_set_step(&a, &c, &w, &g, &working) {
                if linear
                    .iter()
                    .all(|(r, m)| r.dot(&step) <= m.max(0.0) + ACTIVE)
                {
                    p = step;
                }
            }
        }
        let here = sign * theta;
        let slope = g.dot(&p).min(0.0);
        let below_rounding = slope.abs() <= 1e-13 * here.abs().max(1.0);
        let mut alpha = 1.0;
        let mut accepted = None;
        for _ in 0..40 {
            let trial = &x + &p * alpha;
            let (_, ct) = terminal(&trial)?;
            if let Some(trial) = restore(limits, &a, &ct, &trial) {
                let (tt, _) = terminal(&trial)?;
                if below_rounding || sign * tt <= here + 1e-4 * alpha * slope {
                    accepted = Some(trial);
                    break;
                }
            }
            alpha *= 0.5;
        }
        let floor = f64::EPSILON * (1.0 + x.amax());
        match accepted.filter(|t| (t - &x).amax() > floor) {
            Some(next) => {
                let length = (&next - &x).norm();
                radius = if alpha >= 1.0 {
                    2.0 * radius
                } else {
                    length.max(floor)
                };
                x = next;
            }
            None => break,
        }
    }
    let (theta, _) = terminal(&x)?;
    Ok(Extreme {
        theta,
        params: x.as_slice().to_vec(),
        converged: false,
        iterations,
    })
}

/// The shortest `z` with `e z <= f` ([`least_distance`]), with each row scaled to unit length and `f` and `z`
/// by the largest violation at `z = 0`: the program is the same, and the NNLS inside it, whose tolerance grows
/// with the size of its entries, sees them of one scale. A unit row whose `f` is beyond [`FAR`] times that
/// cannot bind a shorter `z`: it is left out unless the answer breaks it.
///
/// The rows enter as the answer needs them: the first program holds the [`ROUND_ROWS`] nearest rows per
/// unknown, and each round adds as many of the rows the last answer breaks, the most broken first. An answer
/// that meets every row is the answer of them all (the program is convex), and a subset without one proves
/// that the whole has none. The shortest `z` binds at most as many rows as it has entries, so a few small
/// programs replace one over thousands of sample rows, most of which never bind, and each is solved to
/// rounding (NNLS over thousands of nearly parallel columns stops short of that).
fn nearest(mut e: DMatrix<f64>, mut f: DVector<f64>) -> Option<DVector<f64>> {
    for k in 0..e.nrows() {
        let size = e.row(k).norm();
        if size > 0.0 {
            e.row_mut(k).unscale_mut(size);
            f[k] /= size;
        }
    }
    let reach = f.iter().fold(0.0_f64, |r, &v| r.max(-v));
    if reach == 0.0 {
        return Some(DVector::zeros(e.ncols()));
    }
    f /= reach;
    let round = ROUND_ROWS * e.ncols().max(1);
    let mut held = vec![false; f.len()];
    let near: Vec<usize> = (0..f.len()).filter(|&k| f[k] <= FAR).collect();
    for k in fewest(near, round, |&i, &j| f[i].total_cmp(&f[j])) {
        held[k] = true;
    }
    loop {
        // The rows in their given order: a program small enough for one round is solved as it is given.
        let rows: Vec<usize> = (0..f.len()).filter(|&k| held[k]).collect();
        let z = least_distance(&e.select_rows(&rows), &f.select_rows(&rows))?.z;
        let excess = &e * &z - &f;
        let broken: Vec<usize> = (0..f.len())
            .filter(|&k| !held[k] && excess[k] > 0.0)
            .collect();
        if broken.is_empty() {
            return Some(z * reach);
        }
        for k in fewest(broken, round, |&i, &j| excess[j].total_cmp(&excess[i])) {
            held[k] = true;
        }
    }
}

/// The first `count` of `items` in the order `by`, in no particular order (a selection, not a sort: `items` may
/// hold thousands of sample rows).
fn fewest(
    mut items: Vec<usize>,
    count: usize,
    by: impl FnMut(&usize, &usize) -> std::cmp::Ordering,
) -> Vec<usize> {
    if items.len() > count {
        if let Some(last) = count.checked_sub(1) {
            items.select_nth_unstable_by(last, by);
        }
        items.truncate(count);
    }
    items
}

/// The point nearest `x + d` to `x` that keeps the linear terminal rows `a` where they were meant to be
/// (`a d = -c`) and meets every limit at every instant, or `None` where no such point is found in a few
/// rounds: least distance programs on the exact extremes broken so far, as [`within_limits`] finds its point.
fn restore(
    limits: &LimitSet,
    a: &DMatrix<f64>,
    c: &DVector<f64>,
    x: &DVector<f64>,
) -> Option<DVector<f64>> {
    let (y, z) = range_and_null_space(a);
    let base = x + &y * (a * &y).lu().solve(&(-c))?;
    let mut point = base.clone();
    let mut rows: Vec<(DVector<f64>, f64)> = Vec::new();
    for _ in 0..10 {
        let broken: Vec<_> = limits
            .constraints(point.as_slice())
            .into_iter()
            .filter(|r| r.margin < -HELD)
            .collect();
        if broken.is_empty() {
            return Some(point);
        }
        rows.extend(broken.into_iter().map(|r| (r.row, r.rhs)));
        let g = DMatrix::from_rows(&rows.iter().map(|(r, _)| r.transpose()).collect::<Vec<_>>());
        let f = DVector::from_iterator(rows.len(), rows.iter().map(|(r, h)| h - r.dot(&base)));
        point = &base + &z * nearest(&g * &z, f)?;
    }
    None
}

/// A polished motion of `planner`'s problem reached by continuation in `theta_f`, or, where none is,
/// [`HoprsError::Infeasible`] (or [`HoprsError::Undecided`], [`out_of_reach`]) with the extremes of `theta(T)`
/// within the limits that `reach` finds each way (`reach(true)` the highest).
///
/// The extreme toward the target comes first. Where it passes the target, the continuation runs back from
/// it. Where it is a KKT point short of the target, the request is refused with it and the extreme the other
/// way, without a continuation: most refusals end there, and the continuation's polishes toward a target out
/// of reach are most of what a refusal would cost otherwise. Where it stops without meeting the KKT
/// conditions, the continuation runs from `within` (a motion within the limits); where that stalls,
/// [`extreme`] carries its last motion on to the extreme that way (and a target short of that extreme is
/// continued to from there).
pub fn reach_theta(
    planner: &Planner,
    limits: &LimitSet,
    within: &[f64],
    settings: &PolishSettings,
    mut reach: impl FnMut(bool) -> Result<Extreme>,
) -> Result<Polished> {
    let goal = planner.problem().target.z;
    let up = goal > planner.final_state(within)?.z;
    let beyond = |e: &Extreme| if up { e.theta >= goal } else { e.theta <= goal };
    let first = reach(up)?;
    // A motion within the limits beyond the target: the continuation in theta_f runs back from it.
    if first.converged && beyond(&first) {
        if let Some(polished) =
            continuation(planner, &first.params, goal, settings, MIN_STEP)?.reached
        {
            return Ok(polished);
        }
    }
    let near = if first.converged && !beyond(&first) {
        first
    } else {
        let toward = continuation(planner, within, goal, settings, LEAD_MIN_STEP)?;
        if let Some(polished) = toward.reached {
            return Ok(polished);
        }
        let near = extreme(planner, limits, &toward.last, up, settings)?;
        if beyond(&near) {
            if let Some(polished) =
                continuation(planner, &near.params, goal, settings, MIN_STEP)?.reached
            {
                return Ok(polished);
            }
        }
        near
    };
    let far = reach(!up)?;
    Err(out_of_reach(
        planner,
        limits,
        (near.theta.min(far.theta), near.theta.max(far.theta)),
        near.converged && far.converged,
    ))
}

/// `x` to four decimals without trailing zeros, for messages: `-0.7854`, `0.25`, `5`.
pub(crate) fn short(x: f64) -> String {
    let text = format!("{x:.4}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" {
        "0".into()
    } else {
        text.into()
    }
}

/// [`HoprsError::Infeasible`] for a `theta` target outside the `range` of `theta(T)` within the limits, the
/// extremes found by [`extreme`]; [`HoprsError::Undecided`] where that is no proof: the target lies within the
/// range (no polish reached it), or an extreme did not meet the KKT conditions (not `certified`: the range is
/// then what motions within the limits were found to reach).
pub fn out_of_reach(
    planner: &Planner,
    limits: &LimitSet,
    range: (f64, f64),
    certified: bool,
) -> HoprsError {
    let p = planner.problem();
    let found = if range.1 - range.0 > 1e-9 * (1.0 + range.0.abs()) {
        format!(
            "theta(T) spans {}[{:.8}, {:.8}] rad",
            if certified { "" } else { "at least " },
            range.0,
            range.1
        )
    } else {
        format!("theta(T) could not be moved from {:.8} rad", range.0)
    };
    let inside = range.0 <= p.target.z && p.target.z <= range.1;
    let request = format!(
        "with {}, {found} for psi(T) = {} rad and l(T) = {} m in {} s",
        limits
            .bounds
            .iter()
            .map(Bounded::describe)
            .collect::<Vec<_>>()
            .join(" and "),
        short(p.target.x),
        short(p.target.y),
        short(p.duration),
    );
    let how =
        "the furthest extremes an SQP reached from the motion within the limits and from the most \
               extreme bests of the swarms";
    if inside || !certified {
        return HoprsError::Undecided(format!(
            "no motion was found that reaches theta target {} rad, and the search cannot refuse it: {request} \
             ({how}; {})",
            short(p.target.z),
            if inside {
                "the target lies between them, yet no polish reached it"
            } else {
                "an extreme did not meet the KKT conditions"
            }
        ));
    }
    HoprsError::Infeasible(format!(
        "theta target {} rad is out of reach: {request} ({how})",
        short(p.target.z),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    /// A hop's flight (`T = 2 x 1.5 / 9.81` s) with every limit set.
    fn hop(theta: f64) -> Planner {
        let problem = Problem {
            robot: crate::Robot {
                body_inertia: 0.5,
                leg_mass: 1.5,
                upper_leg: 0.3,
                momentum: 0.0,
                limits: Limits {
                    leg: Some((0.0, 0.3)),
                    hip: Some((-1.0, 1.0)),
                    speed: Some((15.0, 3.0)),
                    acceleration: Some((300.0, 60.0)),
                },
                ..crate::Robot::default()
            },
            duration: 2.0 * 1.5 / 9.81,
            target: Vector3::new(0.49, 0.2, theta),
            ..Problem::default()
        };
        Planner::new(problem).unwrap()
    }

    /// Many nearly parallel rows, as the sample rows of one limit at neighbouring times, a few of them broken
    /// at `z = 0`: the rows entered as the answer needs them give the shortest `z` of all of them.
    #[test]
    fn the_rows_entered_as_needed_give_the_shortest_point_of_all_of_them() {
        let (m, n) = (600, 6);
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let e = DMatrix::from_fn(m, n, |k, j| {
            let t = k as f64 / m as f64;
            (1.0 + j as f64 * t).sin() + 0.01 * (j as f64 + 1.0) * (7.0 * t).cos()
        }) + DMatrix::from_fn(m, n, |_, _| 1e-3 * next());
        let f = DVector::from_fn(m, |k, _| 0.2 + (k as f64 * 0.37).sin() + 0.05 * next());
        assert!(f.iter().any(|&v| v < 0.0));
        let z = nearest(e.clone(), f.clone()).unwrap();
        assert!((&e * &z - &f).max() <= 1e-12, "a row is broken");
        // The program over every row at once, as least_distance solves it: the same point.
        let all = least_distance(&e, &f).unwrap().z;
        assert!((&e * &all - &f).max() <= 1e-8);
        assert!((&z - &all).amax() <= 1e-7 * all.amax(), "{z} against {all}");
        assert!(z.norm() <= all.norm() * (1.0 + 1e-12));
        // Contradictory rows among the far ones are found: z_0 >= 1 and z_0 <= -1.
        let mut e2 = e.clone().insert_rows(m, 2, 0.0);
        let mut f2 = f.clone().insert_rows(m, 2, 0.0);
        e2[(m, 0)] = -1.0;
        f2[m] = -1.0;
        e2[(m + 1, 0)] = 1.0;
        f2[m + 1] = -1.0;
        assert!(nearest(e2, f2).is_none());
    }

    // tests/test_limits.py checks the same range against SLSQP, and that targets just inside it plan.
    #[test]
    fn a_target_out_of_reach_reports_the_extremes_of_theta() {
        let planner = hop(0.0123);
        let limits = planner.limit_set().unwrap();
        let settings = PolishSettings::default();
        let within = within_limits(&planner, &limits).unwrap();
        let error = reach_theta(&planner, &limits, within.as_slice(), &settings, |up| {
            extreme(&planner, &limits, within.as_slice(), up, &settings)
        })
        .unwrap_err()
        .to_string();
        // IPOPT from one start on the same problem: max theta(T) = 0.0083, min -0.48835, the extremes from the
        // motion within the limits and from where the continuation stalls. 0.0083 is a local maximum: the
        // reach's many starts (`reach.rs`, tests/test_limits.py) find 0.01217.
        for (highest, expected) in [(true, 0.0083), (false, -0.48835)] {
            let e = extreme(&planner, &limits, within.as_slice(), highest, &settings).unwrap();
            assert!(e.converged && (e.theta - expected).abs() < 1e-4, "{e:?}");
            assert!(error.contains(&format!("{:.8}", e.theta)), "{error}");
            assert!(limits
                .constraints(&e.params)
                .iter()
                .all(|c| c.margin >= -1e-12));
            let q = planner.final_state(&e.params).unwrap();
            assert!((q.x - 0.49).abs() < 1e-12 && (q.y - 0.2).abs() < 1e-12);
        }
    }
}
