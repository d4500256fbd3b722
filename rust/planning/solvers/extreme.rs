//! How far `theta(T)` can go within the robot's limits from one start.
//!
//! Where the continuation in `theta_f` stalls, an SQP on `theta(T)` itself finds how far it can go: its
//! extremes within the limits, from as many starts as [`crate::planning::solvers::reach`] gives it.

use nalgebra::{DMatrix, DVector, SymmetricEigen, Vector3};

use crate::error::Result;
use crate::optim::nnls::least_distance;
use crate::planning::derivatives::curvature::{derivatives, Derivatives};
use crate::planning::problem::limits::{Constraint, LimitSet};
use crate::planning::problem::objective::Planner;
use crate::planning::solvers::feasibility::HELD;
use crate::planning::solvers::polish::PolishSettings;
use crate::planning::solvers::sqp::{
    first_order, range_and_null_space, working_set, working_set_step, FirstOrder, ACTIVE,
};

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
    let mut climb = Climb {
        planner,
        limits,
        target: planner.problem().target,
        sign: if highest { -1.0 } else { 1.0 },
        samples: Vec::new(),
    };
    let mut x = DVector::from_column_slice(start);
    let (_, c) = climb.terminal(&x)?;
    if let Some(restored) = restore(limits, &climb.rows_at(&x)?, &c, &x) {
        x = restored;
    }
    climb.samples = limits.sample_rows(samples, None);
    let sign = climb.sign;
    let mut radius = 1.0 + x.amax();
    let mut iterations = 0;
    loop {
        let (theta, c) = climb.terminal(&x)?;
        let Derivatives {
            jacobian,
            theta_hessian,
        } = derivatives(planner, x.as_slice())?;
        let a = jacobian.rows(0, 2).into_owned();
        let g = jacobian.row(2).transpose() * sign;
        let constraints = limits.constraints(x.as_slice());
        let first = first_order(&a, &g, &constraints);
        let converged = first.worst <= settings.constraint_tolerance
            && c.amax() <= settings.constraint_tolerance
            && first.stationarity.amax() <= settings.kkt_tolerance * g.amax().max(1.0);
        if converged || iterations >= settings.max_iterations {
            return Ok(Extreme {
                theta,
                params: x.as_slice().to_vec(),
                converged,
                iterations,
            });
        }
        iterations += 1;
        let w = climb.hessian(theta_hessian, &first);
        let Some(p) = climb.step(&x, &a, &c, &g, &w, radius, &constraints, &first) else {
            break;
        };
        let (accepted, alpha) = climb.line_search(&x, &p, &a, theta, &g)?;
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
    let (theta, _) = climb.terminal(&x)?;
    Ok(Extreme {
        theta,
        params: x.as_slice().to_vec(),
        converged: false,
        iterations,
    })
}

/// The SQP of [`extreme`]: `sign theta(T)` minimised over the motions that meet `psi(T) = psi_f`,
/// `l(T) = l_f` and the limits.
struct Climb<'a> {
    planner: &'a Planner,
    limits: &'a LimitSet,
    target: Vector3<f64>,
    /// `-1` for the highest `theta(T)`, `1` for the lowest.
    sign: f64,
    /// The limits at fixed sample times, held in each step's program.
    samples: Vec<(DVector<f64>, f64)>,
}

impl Climb<'_> {
    /// `theta(T)` at `x`, and the residual of the linear terminal rows.
    fn terminal(&self, x: &DVector<f64>) -> Result<(f64, DVector<f64>)> {
        let q = self.planner.final_state(x.as_slice())?;
        Ok((
            q.z,
            DVector::from_column_slice(&[q.x - self.target.x, q.y - self.target.y]),
        ))
    }

    /// The linear terminal rows at `x`.
    fn rows_at(&self, x: &DVector<f64>) -> Result<DMatrix<f64>> {
        Ok(derivatives(self.planner, x.as_slice())?
            .jacobian
            .rows(0, 2)
            .into_owned())
    }

    /// The Lagrangian's Hessian: theta(T)'s and the envelopes of the active extremes (the terminal rows left
    /// are linear). An envelope whose extreme barely turns (`f''` near zero, as just past a knot where the
    /// piece is nearly straight) is huge: the model it gives holds only while the extreme stays where it is,
    /// and the steps it allows shrink to nothing, so the iterations crawl. Such envelopes are left out.
    fn hessian(&self, theta_hessian: DMatrix<f64>, first: &FirstOrder<'_>) -> DMatrix<f64> {
        let mut w = theta_hessian * self.sign;
        let cap = ENVELOPE_CAP * w.amax().max(1.0);
        for (k, r) in first.active.iter().enumerate() {
            if let Some((slope, scale)) = &r.turn {
                if first.mu[k] * scale * slope.norm_squared() <= cap {
                    w += slope * slope.transpose() * (first.mu[k] * scale);
                }
            }
        }
        w
    }

    /// The step from `x` within the trust `radius`, where the terminal rows are `a`, their residual `c`, the
    /// gradient `g` and the Lagrangian's Hessian `w`: the least distance program on the linearised limits
    /// from the convexified Newton step, or the working set's Newton step where it keeps them; `None` where
    /// there is none.
    fn step(
        &self,
        x: &DVector<f64>,
        a: &DMatrix<f64>,
        c: &DVector<f64>,
        g: &DVector<f64>,
        w: &DMatrix<f64>,
        radius: f64,
        constraints: &[Constraint],
        first: &FirstOrder<'_>,
    ) -> Option<DVector<f64>> {
        let (y, z) = range_and_null_space(a);
        let p_range = (a * &y).lu().solve(&(-c)).map(|py| &y * py)?;
        let zwz = z.transpose() * w * &z;
        let reduced = SymmetricEigen::new((&zwz + zwz.transpose()) * 0.5);
        let rhs = -(z.transpose() * (g + w * &p_range));
        let floor = (1e-8 * reduced.eigenvalues.amax()).max(rhs.norm() / radius);
        let clamped = reduced.eigenvalues.map(|e| e.abs().max(floor));
        let p_eq = &p_range
            + &z * (&reduced.eigenvectors
                * DMatrix::from_diagonal(&clamped.map(|e| 1.0 / e))
                * reduced.eigenvectors.transpose()
                * rhs);
        let lift =
            &z * &reduced.eigenvectors * DMatrix::from_diagonal(&clamped.map(|e| 1.0 / e.sqrt()));
        let linear = self.linearised(x, constraints);
        let rows = DMatrix::from_rows(
            &linear
                .iter()
                .map(|(r, _)| r.transpose())
                .collect::<Vec<_>>(),
        );
        let margins = DVector::from_iterator(linear.len(), linear.iter().map(|(_, m)| m.max(0.0)));
        let shortest = nearest(&rows * &lift, &margins - &rows * &p_eq)?;
        let mut p = &p_eq + &lift * shortest;
        let working = working_set(&first.active, &first.mu);
        if !working.is_empty() {
            if let Some(step) = working_set_step(a, c, w, g, &working) {
                if linear
                    .iter()
                    .all(|(r, m)| r.dot(&step) <= m.max(0.0) + ACTIVE)
                {
                    p = step;
                }
            }
        }
        Some(p)
    }

    /// The rows of a step's program at `x`, each with its margin: the exact extremes' `constraints`, then the
    /// limits at the sample times.
    fn linearised(&self, x: &DVector<f64>, constraints: &[Constraint]) -> Vec<(DVector<f64>, f64)> {
        let mut linear: Vec<(DVector<f64>, f64)> = constraints
            .iter()
            .map(|r| (r.row.clone(), r.margin))
            .collect();
        linear.extend(
            self.samples
                .iter()
                .map(|(row, rhs)| (row.clone(), rhs - row.dot(x))),
        );
        linear
    }

    /// The backtracking line search on `sign theta(T)` along `p` from `x` (where `theta(T)` is `theta`, the
    /// terminal rows `a` and the gradient `g`), each trial point restored onto the limits: the point accepted,
    /// if any, and the last step length tried.
    fn line_search(
        &self,
        x: &DVector<f64>,
        p: &DVector<f64>,
        a: &DMatrix<f64>,
        theta: f64,
        g: &DVector<f64>,
    ) -> Result<(Option<DVector<f64>>, f64)> {
        let here = self.sign * theta;
        let slope = g.dot(p).min(0.0);
        let below_rounding = slope.abs() <= 1e-13 * here.abs().max(1.0);
        let mut alpha = 1.0;
        let mut accepted = None;
        for _ in 0..40 {
            let trial = x + p * alpha;
            let (_, ct) = self.terminal(&trial)?;
            if let Some(trial) = restore(self.limits, a, &ct, &trial) {
                let (tt, _) = self.terminal(&trial)?;
                if below_rounding || self.sign * tt <= here + 1e-4 * alpha * slope {
                    accepted = Some(trial);
                    break;
                }
            }
            alpha *= 0.5;
        }
        Ok((accepted, alpha))
    }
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
///
/// [`within_limits`]: crate::planning::solvers::feasibility::within_limits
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
