//! The SQP polish of a tree's motion into the exact constrained optimum: minimise `sum_j lambda_j^T G
//! lambda_j` subject to the end rows `A lambda = b`, `theta(T; lambda) = theta_f` and every joint's range, speed
//! and acceleration bound at every instant (SPEC, "Any planar tree").
//!
//! Each iteration solves the quadratic program on the Lagrangian's Hessian `2G + nu hess theta + sum mu_i
//! w_i phi_i phi_i^T` (the last the envelopes of the bounds at their moving extremes, [`RangeRow`]), the
//! equalities linearised (only `theta(T)` is not linear) by the null-space method and the range rows as a
//! least distance program. An l1 merit line search on `E + rho (|theta - theta_f| + breach)`, the breach the
//! exact one at every instant, with a second-order correction of `theta(T)` against the Maratos effect (and, where
//! a full step breaks a speed or acceleration bound, its least change back within the limits), keeps the steps
//! honest. Converged: `theta(T)` met to `1e-10`, every range held to `1e-10` at every instant and the
//! step below `1e-9` (relative), where Newton's steps have shrunk quadratically, or its energy's change below
//! `1e-11` (relative).

use nalgebra::{DMatrix, DVector};

use crate::controls::basis::SplineBasis;
use crate::dynamics::tree::flight::TreeFlight;
use crate::error::Result;
use crate::planning::problem::tree::TreeProblem;
use crate::planning::problem::tree_ranges::{RangeRow, RangeSamples};
use crate::planning::solvers::tree_program::{
    carried, envelope_hessian, pressed, program, range_matrix, restored, Pressed, Program,
    ProgramRows, Step,
};

/// A polished tree motion.
#[derive(Debug, Clone, PartialEq)]
pub struct TreePolished {
    /// `lambda`.
    pub params: Vec<f64>,
    /// `sum_j lambda_j^T G lambda_j`.
    pub energy: f64,
    /// `(r(T), theta(T))`.
    pub final_state: Vec<f64>,
    /// `theta(T)`'s multiplier `nu`: `grad E + nu grad theta(T) + A^T nu_A + sum mu_i grad g_i = 0`.
    pub multiplier: f64,
    /// The largest breach of a range at any instant (0 where all hold).
    pub breach: f64,
    /// SQP iterations.
    pub iterations: usize,
    /// True where the conditions above hold.
    pub converged: bool,
}

/// Most SQP iterations of one polish.
pub const MAX_ITERATIONS: usize = 150;

/// `theta(T)` met to this (rad).
const THETA_TOLERANCE: f64 = 1e-10;

/// A range breach allowed at the end (in the joint's unit).
const BREACH_TOLERANCE: f64 = 1e-10;

/// A step this small (relative to the knot values) ends the polish.
const STEP_TOLERANCE: f64 = 1e-9;

/// A step that would change the energy by less than this (relative) ends the polish too: near a bound's
/// extreme that barely touches, round-off keeps a step of `1e-7` alive that changes nothing.
const ENERGY_TOLERANCE: f64 = 1e-11;

/// The shortest share of a step the line search tries.
const SHORTEST: f64 = 1e-9;

/// Fixed sample times per knot interval of the range rows beside the extremes.
const SAMPLES: usize = 8;

/// Most programs of the correction of a full step back within the speed and acceleration bounds, and the
/// breach it must reach (the merit then judges it: the polish's own tolerance, `1e-10`, left the knee leg's
/// bounded case stalled at steps of `2^-8` from every swarm's best).
const CORRECTIONS: usize = 3;
const CORRECTED: f64 = 1e-6;

/// The program with the inequality rows `working` held as equalities, on `hessian` alone; `None` where that is
/// not positive on what is left free or a held row's multiplier comes out negative (the row would leave).
fn held(
    hessian: &DMatrix<f64>,
    gradient: &DVector<f64>,
    (c, residual): (&DMatrix<f64>, &DVector<f64>),
    (e, f): (&DMatrix<f64>, &DVector<f64>),
    working: &[usize],
) -> Option<Step> {
    let (k, d) = (c.nrows(), c.ncols());
    let rest: Vec<usize> = (0..e.nrows()).filter(|i| !working.contains(i)).collect();
    let mut equal = DMatrix::zeros(k + working.len(), d);
    equal.rows_mut(0, k).copy_from(c);
    let mut value = DVector::zeros(k + working.len());
    value.rows_mut(0, k).copy_from(residual);
    for (w, &i) in working.iter().enumerate() {
        equal.row_mut(k + w).copy_from(&e.row(i));
        value[k + w] = -f[i];
    }
    let free = (e.select_rows(rest.iter()), f.select_rows(rest.iter()));
    // The zero fallback has no Cholesky factor: where `hessian` is not positive on what is left free, the
    // program fails and the caller goes on without the working set.
    let step = program(
        hessian,
        &DMatrix::zeros(d, d),
        gradient,
        (&equal, &value),
        (&free.0, &free.1),
    )?;
    if step.nu.rows(k, working.len()).iter().any(|&m| m < 0.0) {
        return None;
    }
    let mut mu = DVector::zeros(e.nrows());
    for (w, &i) in working.iter().enumerate() {
        mu[i] = step.nu[k + w];
    }
    for (r, &i) in rest.iter().enumerate() {
        mu[i] = step.mu[r];
    }
    Some(Step {
        d: step.d,
        nu: step.nu.rows(0, k).into_owned(),
        mu,
    })
}

/// One iteration's program: towards `theta_f` as far as the ranges let the linearised target go (a share of
/// the residual, the next iteration going on from there), or, where no share can be met, back within the
/// ranges with `theta` left free (its multiplier kept).
fn step_towards(
    (hessian, fallback): (&DMatrix<f64>, &DMatrix<f64>),
    gradient: &DVector<f64>,
    (c, residual): (&DMatrix<f64>, &DVector<f64>),
    (ranges, rows): ((&DMatrix<f64>, &DVector<f64>), Option<&ProgramRows<'_>>),
    multiplier: f64,
) -> Option<Step> {
    let k = c.nrows() - 1;
    // The shares differ in the right side alone: the program is factored once for all of them (on `rows`,
    // the factors of `c` and the ranges, `None` where `c c^T` is singular).
    rows.and_then(|rows| Program::new(rows, hessian, fallback, gradient))
        .and_then(|program| {
            [1.0, 0.5, 0.25, 0.1, 0.01, 0.0]
                .into_iter()
                .find_map(|share| {
                    let mut scaled = residual.clone();
                    scaled[k] *= share;
                    program.solve(&scaled)
                })
        })
        .or_else(|| {
            let (ends, kept) = (c.rows(0, k).into_owned(), residual.rows(0, k).into_owned());
            program(fallback, fallback, gradient, (&ends, &kept), ranges).map(|step| Step {
                nu: DVector::from_iterator(k + 1, step.nu.iter().copied().chain([multiplier])),
                ..step
            })
        })
}

/// The linearisation at an iterate that both of its programs share ([`Polish::linearised`]).
struct Linearised {
    c: DMatrix<f64>,
    residual: DVector<f64>,
    e: DMatrix<f64>,
    f: DVector<f64>,
    gradient: DVector<f64>,
    miss: f64,
}

/// The Lagrangian's Hessian of one program and its fallback ([`Polish::hessians`]).
struct Hessians {
    lagrangian: DMatrix<f64>,
    fallback: DMatrix<f64>,
}

/// The state of the polish at one point.
struct Point {
    x: DVector<f64>,
    flight: TreeFlight,
    breach: f64,
}

/// What every iteration of one polish shares.
struct Polish<'a> {
    problem: &'a TreeProblem,
    basis: SplineBasis,
    ends: (DMatrix<f64>, DVector<f64>),
    energy_hessian: DMatrix<f64>,
    /// The energy's linear term, where a joint starts moving.
    energy_linear: Option<DVector<f64>>,
    /// `I - A^T (A A^T)^-1 A`, onto the end rows' null space (the second-order correction's direction).
    projector: DMatrix<f64>,
    /// The range rows' fixed sample times' rows, the same at every iteration.
    samples: RangeSamples,
}

impl Polish<'_> {
    /// The energy's gradient at `x`.
    fn energy_gradient(&self, x: &DVector<f64>) -> DVector<f64> {
        TreeProblem::energy_gradient(&self.energy_hessian, self.energy_linear.as_ref(), x)
    }

    /// The point at `x`: with `theta(T)`'s gradient and Hessian where `derivatives` (an iterate), its end and
    /// energy alone where not (a line search's trial needs no more, and the accepted one is flown again).
    fn at(&self, x: DVector<f64>, derivatives: bool) -> Point {
        let controls = self.problem.controls(&self.basis, x.as_slice());
        let flight = if derivatives {
            controls.fly(self.problem.steps, true)
        } else {
            TreeFlight {
                final_state: controls.fly_end(self.problem.steps),
                gradient: DVector::zeros(0),
                hessian: None,
                energy: controls.energy(),
            }
        };
        let breach = self.problem.breach(&self.basis, x.as_slice());
        Point { x, flight, breach }
    }

    /// A line search's trial at `x` where its energy and breach alone leave its merit `E + rho (|theta(T) -
    /// theta_f| + breach)` within `bound`, as [`Polish::at`] without derivatives; `None`, unflown, where they
    /// do not (its miss of `theta(T)` can only add to the merit). A polish pressing on a speed or acceleration
    /// bound backtracks along steps whose breach grows with the square of the step (the bounded quadruped: 7-9
    /// trials a line search), and the breach alone refuses about half of those trials.
    fn trial(&self, x: DVector<f64>, rho: f64, bound: f64) -> Option<Point> {
        let controls = self.problem.controls(&self.basis, x.as_slice());
        let energy = controls.energy();
        let breach = self.problem.breach(&self.basis, x.as_slice());
        if energy + rho * breach > bound {
            return None;
        }
        let flight = TreeFlight {
            final_state: controls.fly_end(self.problem.steps),
            gradient: DVector::zeros(0),
            hessian: None,
            energy,
        };
        Some(Point { x, flight, breach })
    }

    /// What both programs of an iteration at `point` share: the equalities (the end rows and `theta(T)`'s
    /// gradient) and their residual, the range rows `rows` as `E d <= f`, the energy's gradient.
    fn linearised(&self, point: &Point, rows: &[RangeRow]) -> Linearised {
        let (k, d, n) = (
            self.problem.tree.joints(),
            self.problem.dimension(),
            self.basis.len(),
        );
        let (a, b) = &self.ends;
        let miss = point.flight.final_state[k] - self.problem.target[k];
        let mut c = DMatrix::zeros(k + 1, d);
        c.rows_mut(0, k).copy_from(a);
        c.row_mut(k).copy_from(&point.flight.gradient.transpose());
        let ends = a * &point.x - b;
        let residual = DVector::from_iterator(k + 1, ends.iter().copied().chain([miss]));
        let (e, f) = range_matrix(rows, n, d);
        Linearised {
            c,
            residual,
            e,
            f,
            gradient: self.energy_gradient(&point.x),
            miss,
        }
    }

    /// The Lagrangian's Hessian at `point` and its fallback, the energy's with the envelopes of `rows` weighted
    /// by `mu`. Far from theta_f the multiplier's estimate is poor and the Lagrangian's Hessian with it: the
    /// energy's alone steers there, the Lagrangian's near the optimum (for Newton's quadratic convergence).
    fn hessians(
        &self,
        point: &Point,
        miss: f64,
        multiplier: f64,
        (rows, mu): (&[RangeRow], &[f64]),
    ) -> Hessians {
        let (d, n) = (self.problem.dimension(), self.basis.len());
        let fallback = &self.energy_hessian + envelope_hessian(rows, mu, n, d);
        let lagrangian = match &point.flight.hessian {
            Some(hess_theta) if miss.abs() <= 1e-3 => &fallback + hess_theta * multiplier,
            _ => fallback.clone(),
        };
        Hessians {
            lagrangian,
            fallback,
        }
    }

    /// One iteration's step at `point` with the range rows `rows`: the program with the envelopes weighted by
    /// `carried` (the last iteration's multipliers), then the one with them weighted by that program's own
    /// multipliers and the rows it presses held as equalities where that leaves the Lagrangian's Hessian
    /// positive on what is left free (at a constrained optimum it need be so only there: on `theta(T)`'s and
    /// the ends' null space alone it is often not, and the program would fall back to the energy's Hessian
    /// and converge only linearly); the first where the second has none. `None` where the first has none.
    fn iteration_step(
        &self,
        point: &Point,
        multiplier: f64,
        rows: &[RangeRow],
        carried: &[f64],
    ) -> Option<Step> {
        let linear = self.linearised(point, rows);
        // Both programs without held rows have the same rows: their factors are formed once.
        let program_rows = ProgramRows::new(&linear.c, (&linear.e, &linear.f));
        let towards = |h: &Hessians| {
            step_towards(
                (&h.lagrangian, &h.fallback),
                &linear.gradient,
                (&linear.c, &linear.residual),
                ((&linear.e, &linear.f), program_rows.as_ref()),
                multiplier,
            )
        };
        let carried_hessians = self.hessians(point, linear.miss, multiplier, (rows, carried));
        let first = towards(&carried_hessians)?;
        let own: Vec<f64> = rows
            .iter()
            .zip(first.mu.iter())
            .map(|(row, &mu)| if row.envelope.is_some() { mu } else { 0.0 })
            .collect();
        let working: Vec<usize> = (0..rows.len()).filter(|&i| first.mu[i] > 0.0).collect();
        // Where the own weights are the carried ones to the bit, the second program without held rows is the
        // first one again: only the held rows' is new.
        let same = own
            .iter()
            .zip(carried)
            .all(|(a, b)| a.to_bits() == b.to_bits());
        let own_hessians =
            (!same).then(|| self.hessians(point, linear.miss, multiplier, (rows, &own)));
        let hessians = own_hessians.as_ref().unwrap_or(&carried_hessians);
        let held_step = (!working.is_empty() && linear.miss.abs() <= 1e-3)
            .then(|| {
                held(
                    &hessians.lagrangian,
                    &linear.gradient,
                    (&linear.c, &linear.residual),
                    (&linear.e, &linear.f),
                    &working,
                )
            })
            .flatten();
        let second = held_step.or_else(|| own_hessians.as_ref().and_then(towards));
        Some(second.unwrap_or(first))
    }

    /// The theta(T) row and the end rows at `point`, for the line search.
    fn rows(&self, point: &Point) -> DMatrix<f64> {
        let (k, d) = (self.problem.tree.joints(), self.problem.dimension());
        let mut c = DMatrix::zeros(k + 1, d);
        c.rows_mut(0, k).copy_from(&self.ends.0);
        c.row_mut(k).copy_from(&point.flight.gradient.transpose());
        c
    }
}

/// How a tree polish that may join a known optimum ended ([`polish_tree_until`]).
#[derive(Debug, Clone, PartialEq)]
pub enum TreeOutcome {
    /// It ran to its end.
    Polished(TreePolished),
    /// An iterate came within reach of the known optimum of this index.
    Joined(usize),
}

/// Polishes `start` (which meets the end rows) for `problem`.
pub fn polish_tree(problem: &TreeProblem, start: &[f64]) -> Result<TreePolished> {
    polish_tree_bounded(problem, start, MAX_ITERATIONS)
}

/// [`polish_tree`], stopped after `max_iterations` SQP iterations (a replan's real-time iteration): not
/// converged then, with `iterations == max_iterations`.
pub fn polish_tree_bounded(
    problem: &TreeProblem,
    start: &[f64],
    max_iterations: usize,
) -> Result<TreePolished> {
    match polished_until(problem, start, max_iterations, |_| None)? {
        TreeOutcome::Polished(polished) => Ok(polished),
        TreeOutcome::Joined(_) => unreachable!("no optimum to join"),
    }
}

/// [`polish_tree`], stopped as soon as an iterate after the first `joins` a known optimum (its index).
pub fn polish_tree_until(
    problem: &TreeProblem,
    start: &[f64],
    joins: impl Fn(&[f64]) -> Option<usize>,
) -> Result<TreeOutcome> {
    polished_until(problem, start, MAX_ITERATIONS, joins)
}

/// [`polish_tree_until`] within `max_iterations` SQP iterations.
fn polished_until(
    problem: &TreeProblem,
    start: &[f64],
    max_iterations: usize,
    joins: impl Fn(&[f64]) -> Option<usize>,
) -> Result<TreeOutcome> {
    let basis = problem.basis()?;
    let ends = problem.end_rows(&basis);
    let polish = Polish {
        projector: projector(&ends.0),
        ends,
        energy_hessian: problem.energy_hessian(&basis),
        energy_linear: problem.energy_linear(&basis),
        samples: RangeSamples::new(&basis, SAMPLES),
        basis,
        problem,
    };
    let k = problem.tree.joints();
    let theta_f = problem.target[k];
    let spacing = problem.duration / (problem.intervals * SAMPLES) as f64;
    // A full step bends a speed or acceleration bound's extremes (their envelopes) beyond the rows it was
    // linearised on; where it breaks one, the line search corrects it back within the limits before it
    // shortens it. Where it breaks none (no such bounds, or none near) the polish is as it was, ranges and all.
    let restore = |x: DVector<f64>| {
        let mut beyond = false;
        problem.motor_breaches(&polish.basis, x.as_slice(), |high, low| {
            beyond |= high > 0.0 || low > 0.0;
        });
        if !beyond {
            return None;
        }
        restored(
            problem,
            &polish.basis,
            (&polish.ends.0, &polish.energy_hessian),
            x,
            (CORRECTIONS, SAMPLES, CORRECTED),
        )
    };
    let mut point = polish.at(DVector::from_column_slice(start), true);
    let (mut multiplier, mut rho) = (0.0_f64, 1.0_f64);
    let mut last: Vec<Pressed> = Vec::new();
    for iteration in 0..max_iterations {
        if let Some(known) = joins(point.x.as_slice()).filter(|_| iteration > 0) {
            return Ok(TreeOutcome::Joined(known));
        }
        let miss = point.flight.final_state[k] - theta_f;
        let rows = problem.limit_rows_at(&polish.basis, point.x.as_slice(), &polish.samples);
        // The envelopes' weights are the bounds' multipliers: carried from the last iteration, then those of
        // this iteration's program once (an extreme that became active or left the set changes them).
        let carried_mu = carried(&rows, &last, spacing);
        let Some(step) = polish.iteration_step(&point, multiplier, &rows, &carried_mu) else {
            return Ok(TreeOutcome::Polished(finish(
                point, multiplier, iteration, false,
            )));
        };
        let gradient = polish.energy_gradient(&point.x);
        if miss.abs() <= THETA_TOLERANCE
            && point.breach <= BREACH_TOLERANCE
            && (step.d.amax() <= STEP_TOLERANCE * (1.0 + point.x.amax())
                || gradient.dot(&step.d).abs() <= ENERGY_TOLERANCE * (1.0 + point.flight.energy))
        {
            return Ok(TreeOutcome::Polished(finish(
                point, step.nu[k], iteration, true,
            )));
        }
        last = pressed(&rows, &step.mu);
        multiplier = step.nu[k];
        rho = rho.max(2.0 * (multiplier.abs() + step.mu.sum())).max(1.0);
        let c = polish.rows(&point);
        let Some(trial) = line_search(
            &point,
            &step.d,
            &gradient,
            (&c, &polish.projector),
            (theta_f, k, rho),
            (&|x, h| polish.at(x, h), &|x, bound| {
                polish.trial(x, rho, bound)
            }),
            &restore,
        ) else {
            return Ok(TreeOutcome::Polished(finish(
                point, multiplier, iteration, false,
            )));
        };
        point = polish.at(trial, true);
    }
    Ok(TreeOutcome::Polished(finish(
        point,
        multiplier,
        max_iterations,
        false,
    )))
}

/// The accepted point along `d` from `point`: the l1 merit's Armijo backtracking, after the full step with a
/// second-order correction of `theta(T)` (along its gradient in the end rows' null space) where the full step
/// alone is refused, and then the full step moved back within the limits by `restore` where it gives a point
/// (and that corrected in `theta(T)`); `None` where even a step of [`SHORTEST`] of it is refused (the polish has stalled).
#[allow(clippy::too_many_arguments)]
fn line_search(
    point: &Point,
    d: &DVector<f64>,
    gradient: &DVector<f64>,
    (c, projector): (&DMatrix<f64>, &DMatrix<f64>),
    (theta_f, k, rho): (f64, usize, f64),
    (at, trial): (
        &impl Fn(DVector<f64>, bool) -> Point,
        &impl Fn(DVector<f64>, f64) -> Option<Point>,
    ),
    restore: &dyn Fn(DVector<f64>) -> Option<DVector<f64>>,
) -> Option<DVector<f64>> {
    let merit =
        |p: &Point| p.flight.energy + rho * ((p.flight.final_state[k] - theta_f).abs() + p.breach);
    let now = merit(point);
    let slope =
        gradient.dot(d) - rho * ((point.flight.final_state[k] - theta_f).abs() + point.breach);
    let bound = |t: f64| now + 1e-4 * t * slope.min(0.0);
    let accepts = |p: &Point, t: f64| merit(p) <= bound(t);
    let full = at(&point.x + d, false);
    if accepts(&full, 1.0) {
        return Some(full.x);
    }
    let along = projector * c.row(k).transpose();
    let share = c.row(k).dot(&along.transpose());
    let corrected = |p: &Point| {
        (share > 0.0).then(|| {
            at(
                &p.x - &along * ((p.flight.final_state[k] - theta_f) / share),
                false,
            )
        })
    };
    if let Some(corrected) = corrected(&full).filter(|p| accepts(p, 1.0)) {
        return Some(corrected.x);
    }
    if let Some(within) = restore(full.x.clone()) {
        let within = at(within, false);
        if accepts(&within, 1.0) {
            return Some(within.x);
        }
        if let Some(corrected) = corrected(&within).filter(|p| accepts(p, 1.0)) {
            return Some(corrected.x);
        }
    }
    let mut t = 0.5;
    while t >= SHORTEST {
        // A trial `trial` leaves unflown is refused by `accepts` too: the same merit, less its miss.
        if let Some(trial) = trial(&point.x + d * t, bound(t)).filter(|p| accepts(p, t)) {
            return Some(trial.x);
        }
        t *= 0.5;
    }
    None
}

/// `I - A^T (A A^T)^-1 A` of the end rows `A` (the identity where `A A^T` is singular): the same at every
/// iteration of a polish, so formed once.
fn projector(ends: &DMatrix<f64>) -> DMatrix<f64> {
    let (k, d) = ends.shape();
    DMatrix::identity(d, d)
        - ends.transpose()
            * (ends * ends.transpose())
                .try_inverse()
                .unwrap_or_else(|| DMatrix::zeros(k, k))
            * ends
}

fn finish(point: Point, multiplier: f64, iterations: usize, converged: bool) -> TreePolished {
    TreePolished {
        breach: point.breach,
        params: point.x.as_slice().to_vec(),
        energy: point.flight.energy,
        final_state: point.flight.final_state,
        multiplier,
        iterations,
        converged,
    }
}
