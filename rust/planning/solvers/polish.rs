//! The polish: the exact constrained optimum of the planning problem near a start point,
//! `min E(lambda)  s.t.  q(T; lambda) = q_f` and every limit of the robot at every instant, by sequential
//! quadratic programming.
//!
//! Each iteration linearises the terminal condition with the exact derivatives of the RK4 map and takes the limits as
//! the exact linear inequalities at the current extremes ([`LimitSet`]). The step is a null-space Newton
//! step on the KKT system (the energy's Hessian is the exact `2 H`, `theta(T)`'s the exact one of
//! [`derivatives`], and an active extreme adds the curvature of its envelope); where it breaks a
//! linearised limit, the quadratic program with the inequalities is solved exactly as a least distance
//! program ([`least_distance`](crate::optim::nnls::least_distance)), and near the solution the active limits
//! are kept as equalities (the step: `polish_step`). A backtracking line search on the l1 merit function
//! `E + rho (||c||_1 + violation)`, with second-order corrections against the Maratos effect (onto the terminal
//! rows, then onto the bounds the full step breaks) and the step re-solved with the extremes a refused full step
//! breaks (`Polisher::recut`), globalises it. It stops when the terminal residual, the limits' violation and the KKT
//! residual `|| grad E + A^T nu + G^T mu ||` (`mu >= 0` on the active limits) are all at the tolerance.

use std::cell::Cell;
use std::time::{Duration, Instant};

use nalgebra::{DMatrix, DVector, Vector3};

use crate::dynamics::ode::Accuracy;
use crate::error::{HoprsError, Result};
use crate::planning::derivatives::curvature::{derivatives, Derivatives};
use crate::planning::problem::limits::{Constraint, Limit, LimitSet};
use crate::planning::problem::objective::Planner;
use crate::planning::solvers::polish_step::step;
use crate::planning::solvers::sqp::{first_order, FirstOrder, ACTIVE};

/// Stopping rule of the polish.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolishSettings {
    /// Largest terminal residual `max |q(T) - q_f|` accepted.
    pub constraint_tolerance: f64,
    /// Largest KKT residual `max |grad E + A^T nu|` accepted, relative to `max(1, |grad E|)`. With adaptive
    /// RK4 the sensitivities are those of a frozen step grid, accurate to the integrator's tolerance, so no
    /// residual below `100 x rk4_tolerance` can be certified and that is used where it is larger.
    pub kkt_tolerance: f64,
    /// Most SQP iterations.
    pub max_iterations: usize,
    /// True: a full step the merit refuses is corrected for the limits as well, re-solved with the extremes it
    /// breaks and put back onto their bounds (`Polisher::recut`, issue 25). A replan's warm start sits where a
    /// flat extreme grows a second hump or the leg starts a hair from its bound, where the polish stalled
    /// without them; a plan's polish, from a search's best, is left as it was.
    pub limit_corrections: bool,
    /// True: the polish ends where an iteration's check finds every residual at its tolerance. False: also at
    /// the point a step reaches from a point whose KKT residual was within a tenth of its tolerance
    /// (`UNCHECKED_KKT`), where the terminal residual and the limits' exact violation the line search
    /// computed there meet theirs, without the derivatives and multipliers there (the step is then Newton's
    /// near its solution, and those would only confirm it). A replan saves that last evaluation, a fifth of a
    /// tick's four iterations where it applies; the multipliers, active limits and KKT residual it reports are
    /// then those of the point before.
    pub last_step_checked: bool,
    /// True: the merit's penalty is raised, where the multipliers' rule (`merit_penalty`) leaves it too
    /// small, until the step is a descent direction of the merit with room to spare (Nocedal & Wright,
    /// Eq. 18.36). Where a step far from the target buys its reach with much energy, as a replan's first tick
    /// after a takeoff rate the plan was not told of, the merit with the multipliers' penalty rises along the
    /// step and the line search halves it to nothing: the polish stalled, and its rescue took 17-32 SQP
    /// iterations, 2-3.5 ms, where the raised penalty converges in 9. A plan's polish is left as it was.
    pub descent_penalty: bool,
}

impl Default for PolishSettings {
    fn default() -> Self {
        Self {
            constraint_tolerance: 1e-12,
            kkt_tolerance: 1e-10,
            max_iterations: 100,
            limit_corrections: false,
            last_step_checked: true,
            descent_penalty: false,
        }
    }
}

/// A polished motion and its optimality certificate.
#[derive(Debug, Clone, PartialEq)]
pub struct Polished {
    /// The knot values.
    pub params: Vec<f64>,
    /// Their energy.
    pub energy: f64,
    /// `q(T)`.
    pub final_state: Vector3<f64>,
    /// The multipliers `nu` of `q(T) = q_f`, with `grad E + A^T nu + G^T mu = 0` at the optimum.
    pub multipliers: Vector3<f64>,
    /// The limits active at the returned point, with their multipliers `mu >= 0` (as `kkt_residual`).
    pub active: Vec<ActiveLimit>,
    /// `max |grad E + A^T nu + G^T mu|` at the returned point (at the point before it where its last step
    /// was not checked, [`PolishSettings::last_step_checked`]).
    pub kkt_residual: f64,
    /// The largest amount by which a limit is broken at the returned point (0 where all hold).
    pub violation: f64,
    /// SQP iterations taken.
    pub iterations: usize,
    /// True when both residuals met their tolerances.
    pub converged: bool,
}

/// A limit at its bound at one instant of the polished motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActiveLimit {
    /// Which limit.
    pub limit: Limit,
    /// True at the upper bound, false at the lower.
    pub upper: bool,
    /// When.
    pub time: f64,
    /// Its multiplier `mu >= 0`: the energy saved per unit the bound is relaxed.
    pub multiplier: f64,
}

/// How a polish that may join a known optimum ended ([`polish_until`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// It ran to its end.
    Polished(Polished),
    /// An iterate came within reach of the known optimum of this index.
    Joined(usize),
}

/// Polishes `start` into the nearest constrained optimum of `planner`'s problem.
pub fn polish(planner: &Planner, start: &[f64], settings: &PolishSettings) -> Result<Polished> {
    match polish_until(planner, start, settings, |_| None)? {
        Outcome::Polished(polished) => Ok(polished),
        Outcome::Joined(_) => unreachable!("a polish that joins nothing runs to its end"),
    }
}

/// [`polish`], stopped as soon as an iterate `joins` a known optimum (the optimum's index): the polish of a
/// search's best only has to tell which optimum it leads to, and once within Newton's reach of one it
/// converges there.
pub fn polish_until(
    planner: &Planner,
    start: &[f64],
    settings: &PolishSettings,
    joins: impl Fn(&[f64]) -> Option<usize>,
) -> Result<Outcome> {
    polish_within(planner, start, settings, joins, None).map(|(outcome, _)| outcome)
}

/// [`polish`] within a tick: no SQP iteration begins that would, as long as the longest one so far took,
/// end after `deadline` (`None`: no deadline). Returns the polish and true where it stopped for the
/// deadline (neither converged nor stalled nor out of iterations: the next tick may go on from it).
pub fn polish_before(
    planner: &Planner,
    start: &[f64],
    settings: &PolishSettings,
    deadline: Option<Instant>,
) -> Result<(Polished, bool)> {
    match polish_within(planner, start, settings, |_| None, deadline)? {
        (Outcome::Polished(polished), due) => Ok((polished, due)),
        (Outcome::Joined(_), _) => unreachable!("a polish that joins nothing runs to its end"),
    }
}

/// [`polish_until`] and [`polish_before`] in one: the SQP iterations, with the deadline's verdict.
fn polish_within(
    planner: &Planner,
    start: &[f64],
    settings: &PolishSettings,
    joins: impl Fn(&[f64]) -> Option<usize>,
    deadline: Option<Instant>,
) -> Result<(Outcome, bool)> {
    planner.check_params(start)?;
    let d = start.len();
    if d < 3 {
        return Err(HoprsError::invalid(
            "Problem.intervals",
            "at least 3 to polish (the terminal condition has 3 components)",
            planner.problem().intervals,
        ));
    }
    let polisher = Polisher::new(planner, settings, deadline);
    let mut x = DVector::from_column_slice(start);
    // `q(T)` and the limits' violation at `x` where the line search that found `x` computed them.
    let mut known: Option<(Vector3<f64>, Option<f64>)> = None;
    let mut rho = 1.0;
    let mut iterations = 0;
    let mut stalled = false;
    let mut began = Instant::now();
    let mut longest = Duration::ZERO;
    loop {
        if let Some(known) = joins(x.as_slice()).filter(|_| iterations > 0) {
            return Ok((Outcome::Joined(known), false));
        }
        let (q, known_violation) = match known.take() {
            Some(found) => found,
            None => (planner.final_state(x.as_slice())?, None),
        };
        let Derivatives {
            jacobian: a,
            theta_hessian,
        } = derivatives(planner, x.as_slice())?;
        let c = DVector::from_column_slice((q - polisher.target).as_slice());
        let g = polisher.gradient(&x);
        let constraints = polisher.constraints(&x);
        let first = first_order(&a, &g, &constraints);
        // The exact violation at `x` once: the check and the line search's merit at `x` both need it.
        let violation = known_violation.unwrap_or_else(|| polisher.violation(&x));
        let check = polisher.check(violation, &c, &g, &first);
        let now = Instant::now();
        longest = longest.max(now - began);
        began = now;
        let due = polisher.due.get()
            || (!(check.converged || stalled || iterations >= settings.max_iterations)
                && deadline.is_some_and(|d| now + longest > d));
        if check.converged || stalled || due || iterations >= settings.max_iterations {
            return Ok((
                Outcome::Polished(polisher.polished(&x, q, &first, &check, iterations)),
                due,
            ));
        }
        iterations += 1;
        let w = polisher.lagrangian_hessian(theta_hessian, &first);
        let Some((p, step_mu)) = step(&a, &c, &g, &w, &first, &constraints) else {
            stalled = true;
            continue;
        };
        rho = merit_penalty(rho, &first, step_mu);
        if settings.descent_penalty {
            let infeasibility = c.lp_norm(1) + violation;
            if infeasibility > settings.constraint_tolerance {
                rho = rho.max(descent_penalty(&p, &g, &w, infeasibility));
            }
        }
        let recut =
            |trial: &DVector<f64>| polisher.recut(&x, trial, &a, &c, &g, &w, &first, &constraints);
        match polisher.line_search(&x, violation, &p, &a, &c, &g, rho, recut)? {
            Some(Trial {
                x: next,
                q,
                violation,
            }) => {
                if let Some(done) = polisher.unchecked_end(q, violation, &check) {
                    let polished = polisher.polished(&next, q, &first, &done, iterations);
                    return Ok((Outcome::Polished(polished), false));
                }
                x = next;
                known = Some((q, violation));
            }
            None => stalled = true,
        }
    }
}

/// A point the line search accepted, with what it computed there: `q(T)`, and the limits' exact violation
/// where the merit needed it.
struct Trial {
    x: DVector<f64>,
    q: Vector3<f64>,
    violation: Option<f64>,
}

/// The polish of `planner`'s problem: its energy, its terminal condition and its limits, and the
/// tolerances it stops at.
struct Polisher<'a> {
    planner: &'a Planner,
    settings: &'a PolishSettings,
    target: Vector3<f64>,
    limits: Option<LimitSet>,
    /// The energy's Hessian half `H`.
    h: DMatrix<f64>,
    /// The energy's linear term, where a control starts at a first knot value.
    linear: Option<DVector<f64>>,
    /// The KKT residual accepted: the settings', or what adaptive RK4 can certify.
    kkt_tolerance: f64,
    /// Where no trial of a line search begins after it ([`polish_before`]).
    deadline: Option<Instant>,
    /// Set where a line search stopped for the deadline.
    due: Cell<bool>,
}

/// How near an iterate is to the optimum.
struct Check {
    /// `max |grad E + A^T nu + G^T mu|`.
    kkt: f64,
    /// True when `kkt` is within a tenth of its tolerance ([`Polisher::unchecked_end`]).
    kkt_well_met: bool,
    /// The largest amount by which a limit is broken.
    worst: f64,
    /// True when the residuals meet their tolerances.
    converged: bool,
}

impl<'a> Polisher<'a> {
    fn new(planner: &'a Planner, settings: &'a PolishSettings, deadline: Option<Instant>) -> Self {
        let kkt_tolerance = match planner.problem().accuracy {
            Accuracy::Tolerance(tol) => settings.kkt_tolerance.max(100.0 * tol),
            Accuracy::Steps(_) => settings.kkt_tolerance,
        };
        Self {
            planner,
            settings,
            target: planner.problem().target,
            limits: planner.limit_set(),
            h: planner.energy_matrix(),
            linear: planner.energy_linear(),
            kkt_tolerance,
            deadline,
            due: Cell::new(false),
        }
    }

    /// The energy at `x`.
    fn energy(&self, x: &DVector<f64>) -> f64 {
        match &self.linear {
            None => x.dot(&(&self.h * x)),
            Some(_) => self.planner.energy(x.as_slice()),
        }
    }

    /// The point `x` as a line search's trial: its `q(T)` and its terminal residual, its violation left for
    /// the merit to compute where it needs it.
    fn trial(&self, x: DVector<f64>) -> Result<(Trial, DVector<f64>)> {
        let q = self.planner.final_state(x.as_slice())?;
        let c = DVector::from_column_slice((q - self.target).as_slice());
        let violation = None;
        Ok((Trial { x, q, violation }, c))
    }

    /// The limits' exact violation at `x`, the pinned slopes at the ends included.
    fn violation(&self, x: &DVector<f64>) -> f64 {
        self.limits.as_ref().map_or(0.0, |l| {
            l.violation(x.as_slice()) + l.end_slope_violation(x.as_slice())
        })
    }

    /// The energy's gradient at `x`.
    fn gradient(&self, x: &DVector<f64>) -> DVector<f64> {
        let mut g = &self.h * x * 2.0;
        if let Some(linear) = &self.linear {
            g += linear;
        }
        g
    }

    /// The limits' inequalities at `x`.
    fn constraints(&self, x: &DVector<f64>) -> Vec<Constraint> {
        self.limits
            .as_ref()
            .map_or_else(Vec::new, |l| l.constraints(x.as_slice()))
    }

    /// The residuals at a point where the limits' exact violation is `violation`, the terminal residual `c`,
    /// the gradient `g` and the first-order conditions `first`.
    fn check(
        &self,
        violation: f64,
        c: &DVector<f64>,
        g: &DVector<f64>,
        first: &FirstOrder<'_>,
    ) -> Check {
        let kkt = first.stationarity.amax();
        // The rows leave out extremes beside a pinned end (`LimitSet::constraints`); the exact violation
        // counts them, so that no motion is called converged while one breaks a limit.
        let worst = first.worst.max(violation);
        let kkt_tolerance = self.kkt_tolerance * g.amax().max(1.0);
        let converged = c.amax() <= self.settings.constraint_tolerance
            && worst <= self.settings.constraint_tolerance
            && kkt <= kkt_tolerance;
        Check {
            kkt,
            kkt_well_met: kkt <= UNCHECKED_KKT * kkt_tolerance,
            worst,
            converged,
        }
    }

    /// The check of the point a step reached from a point whose check was `before`, where the polish may end
    /// there unchecked ([`PolishSettings::last_step_checked`]): the KKT residual within [`UNCHECKED_KKT`] of
    /// its tolerance before the step, and the new point's terminal residual (from its `q(T)`) and exact
    /// `violation` (where the line search computed it) within theirs. The exact violation, not the rows at the
    /// point before, says every limit holds.
    fn unchecked_end(
        &self,
        q: Vector3<f64>,
        violation: Option<f64>,
        before: &Check,
    ) -> Option<Check> {
        let tolerance = self.settings.constraint_tolerance;
        let violation =
            violation.filter(|_| !self.settings.last_step_checked && before.kkt_well_met)?;
        ((q - self.target).amax() <= tolerance && violation <= tolerance).then_some(Check {
            worst: violation,
            converged: true,
            ..*before
        })
    }

    /// The polished motion `x`, whose final state is `q`.
    fn polished(
        &self,
        x: &DVector<f64>,
        q: Vector3<f64>,
        first: &FirstOrder<'_>,
        check: &Check,
        iterations: usize,
    ) -> Polished {
        let FirstOrder { active, nu, mu, .. } = first;
        let bounds = self
            .limits
            .as_ref()
            .map_or(&[][..], |l| l.bounds.as_slice());
        Polished {
            energy: self.energy(x),
            final_state: q,
            multipliers: Vector3::new(nu[0], nu[1], nu[2]),
            active: active
                .iter()
                .zip(mu.iter())
                .filter(|(_, &m)| m > 0.0)
                .map(|(r, &m)| ActiveLimit {
                    limit: bounds[r.limit].limit,
                    upper: r.upper,
                    time: r.time,
                    multiplier: m,
                })
                .collect(),
            kkt_residual: check.kkt,
            violation: check.worst,
            iterations,
            converged: check.converged,
            params: x.as_slice().to_vec(),
        }
    }

    /// The Lagrangian's Hessian W = 2 H + nu_theta Hess theta(T) + the active extremes' envelopes: only
    /// theta(T) is nonlinear in lambda, and an extreme's time moves with lambda.
    fn lagrangian_hessian(
        &self,
        theta_hessian: DMatrix<f64>,
        first: &FirstOrder<'_>,
    ) -> DMatrix<f64> {
        let mut w = &self.h * 2.0 + theta_hessian * first.nu[2];
        for (k, r) in first.active.iter().enumerate() {
            if let Some((slope, scale)) = &r.turn {
                w += slope * slope.transpose() * (first.mu[k] * scale);
            }
        }
        w
    }

    /// The step from `x` re-solved where the full step's `trial` point breaks a limit: the rows of the extremes
    /// broken there (exact linear inequalities at their fixed times, valid at every `lambda`) join the
    /// program at `x`, for a few rounds, until the re-solved step's trial breaks none (issue 25). Where the
    /// quantity is nearly flat over a stretch, as a stroke against its bound, a step that presses its
    /// extreme down lifts a hump beside it that no row at `x` sees: a second extreme is born, and the
    /// violation, a sum over the extremes, jumps by its size, which the line search only avoids by steps
    /// halved to nothing. `None` where the trial breaks nothing (or no step is found).
    #[allow(clippy::too_many_arguments)]
    fn recut(
        &self,
        x: &DVector<f64>,
        trial: &DVector<f64>,
        a: &DMatrix<f64>,
        c: &DVector<f64>,
        g: &DVector<f64>,
        w: &DMatrix<f64>,
        first: &FirstOrder<'_>,
        constraints: &[Constraint],
    ) -> Option<DVector<f64>> {
        let mut rows = constraints.to_vec();
        let mut trial = trial.clone();
        let mut recut = None;
        for _ in 0..RECUT_ROUNDS {
            let broken: Vec<Constraint> = self
                .constraints(&trial)
                .into_iter()
                .filter(|r| r.margin < -ACTIVE)
                .map(|r| Constraint {
                    margin: r.rhs - r.row.dot(x),
                    turn: None,
                    ..r
                })
                .collect();
            if broken.is_empty() {
                break;
            }
            rows.extend(broken);
            let (p, _) = step(a, c, g, w, first, &rows)?;
            trial = x + &p;
            recut = Some(p);
        }
        recut
    }

    /// The nearest point to `point` (whose terminal residual is `c`) on the terminal rows `a` and on the
    /// bounds of the limits it breaks, or `None` where it breaks none: the second-order correction of the
    /// limits. Beside a start on its bound an extreme's row is tiny and its multiplier, and the merit's
    /// penalty with it, huge, so that the rounding a step leaves on that row outweighs the energy it saves.
    fn onto_limits(
        &self,
        point: &DVector<f64>,
        a: &DMatrix<f64>,
        c: &DVector<f64>,
    ) -> Option<DVector<f64>> {
        let broken: Vec<Constraint> = self
            .constraints(point)
            .into_iter()
            .filter(|r| r.margin < 0.0)
            .collect();
        if broken.is_empty() {
            return None;
        }
        let m = a.nrows() + broken.len();
        let mut rows = DMatrix::zeros(m, point.len());
        let mut rhs = DVector::zeros(m);
        rows.view_mut((0, 0), (a.nrows(), point.len())).copy_from(a);
        rhs.rows_mut(0, a.nrows()).copy_from(&(-c));
        for (k, r) in broken.iter().enumerate() {
            rows.set_row(a.nrows() + k, &r.row.transpose());
            rhs[a.nrows() + k] = r.margin;
        }
        let y = (&rows * rows.transpose()).lu().solve(&rhs)?;
        Some(point + rows.transpose() * y)
    }

    /// The point of the backtracking line search on the l1 merit function with penalty `rho` along `p` from
    /// `x`, where the limits' violation is `violation`, the terminal rows are `a`, the residual `c` and the
    /// gradient `g`; `None` where no step moves `x`.
    #[allow(clippy::too_many_arguments)]
    fn line_search(
        &self,
        x: &DVector<f64>,
        violation: f64,
        p: &DVector<f64>,
        a: &DMatrix<f64>,
        c: &DVector<f64>,
        g: &DVector<f64>,
        rho: f64,
        recut: impl Fn(&DVector<f64>) -> Option<DVector<f64>>,
    ) -> Result<Option<Trial>> {
        let merit_with = |x: &DVector<f64>, c: &DVector<f64>, violation: f64| {
            self.energy(x) + rho * (c.lp_norm(1) + violation)
        };
        let merit = |t: &mut Trial, c: &DVector<f64>| {
            let violation = self.violation(&t.x);
            t.violation = Some(violation);
            merit_with(&t.x, c, violation)
        };
        let here = merit_with(x, c, violation);
        let slope_along = |p: &DVector<f64>| g.dot(p) - rho * (c.lp_norm(1) + violation);
        let mut p = p.clone();
        let mut slope = slope_along(&p);
        // Where the predicted decrease is below the merit's rounding, the line search cannot tell a good step
        // from a bad one: take the Newton step as it is (it is then tiny, and Newton converges there). The
        // merit rounds as the energy does and as the penalty on `q(T)` does, which dominates where the penalty
        // is huge (the tiny row of an extreme beside a start on its bound, issue 25).
        let rounding = 1e-13 * here.abs().max(1.0) + rho * RESIDUAL_ROUNDING;
        let below_rounding = |slope: f64| slope.abs() <= rounding;
        let mut alpha = 1.0;
        let mut recut = self.settings.limit_corrections.then_some(recut);
        let mut full: Option<DVector<f64>> = None;
        let mut accepted = None;
        for _ in 0..40 {
            // A line search of a stalling polish halves the step some 40 times, a simulation each: the
            // deadline is checked at every trial, not only between iterations.
            if self.deadline.is_some_and(|d| Instant::now() >= d) {
                self.due.set(true);
                return Ok(None);
            }
            let (mut trial, ct) = self.trial(x + &p * alpha)?;
            if below_rounding(slope) || merit(&mut trial, &ct) <= here + 1e-4 * alpha * slope {
                accepted = Some(trial);
                break;
            }
            #[allow(clippy::float_cmp)]
            // exactly 1 and exactly a quarter: before any halving and after two
            if alpha == 1.0 {
                // Second-order correction: pull the full step back onto the linearised constraint.
                let correction = a.transpose()
                    * (a * a.transpose())
                        .lu()
                        .solve(&ct)
                        .unwrap_or_else(|| ct.clone());
                let (mut corrected, cc) = self.trial(&trial.x - correction)?;
                if merit(&mut corrected, &cc) <= here + 1e-4 * slope {
                    accepted = Some(corrected);
                    break;
                }
                // And onto the bounds of the limits it breaks, where the rounding of a tiny row does.
                let projected = self
                    .settings
                    .limit_corrections
                    .then(|| self.onto_limits(&corrected.x, a, &cc))
                    .flatten();
                if let Some(projected) = projected {
                    let (mut projected, cp) = self.trial(projected)?;
                    if merit(&mut projected, &cp) <= here + 1e-4 * slope {
                        accepted = Some(projected);
                        break;
                    }
                }
                full.get_or_insert(trial.x);
            } else if alpha == RECUT_BELOW {
                // A step halved twice that breaks the limits still is one the rows at `x` misjudge: the
                // step re-solved with the rows of the extremes the full step breaks, searched from its
                // full length in turn.
                if let Some(recut) = recut.take().zip(full.as_ref()).and_then(|(r, f)| r(f)) {
                    p = recut;
                    slope = slope_along(&p);
                    alpha = 1.0;
                    continue;
                }
            }
            alpha *= 0.5;
        }
        // A step that does not move `x` (halved into rounding) is no step: the point is then as good as the
        // linearisation can tell, so the polish stops there.
        let floor = f64::EPSILON * (1.0 + x.amax());
        Ok(accepted.filter(|t| (&t.x - x).amax() > floor))
    }
}

/// The l1 merit function needs a penalty above the multipliers' size. It grows as they do, and falls
/// back once it is ten times what they need: a penalty left at the size of one early step's
/// multipliers (a nearly dependent row's can be 1e7) turns the rounding of `q(T)` into a merit change
/// larger than the energy's, and no step near the optimum passes the line search.
fn merit_penalty(rho: f64, first: &FirstOrder<'_>, step_mu: f64) -> f64 {
    let needed = 2.0 * first.nu.amax().max(first.mu.amax().max(step_mu)) + 1e-3;
    if rho > 10.0 * needed {
        needed
    } else {
        rho.max(needed)
    }
}

/// The share of the KKT tolerance a point's residual must be within for the polish to end unchecked at the
/// point its next step reaches ([`PolishSettings::last_step_checked`]). The residual falls quadratically over
/// such a step as a rule, but where the step changes which limits are active, the multipliers fitted at the
/// new point can leave it larger: over `hoprs hop examples/hopper.xml --speed 0.5`'s 231 such ends, the two
/// whose residual rose past its tolerance (to 1.2 and 1.5 times it) began at 2.4e-7 and 2.6e-7 of a tolerance
/// of 1e-6; from within a tenth of it (109 of them) the residual ended below 1.7e-11.
const UNCHECKED_KKT: f64 = 0.1;

/// The smallest penalty with which the step `p` from a point whose gradient is `g`, Lagrangian's Hessian `w`
/// and infeasibility `||c||_1 + violation` is a descent direction of the l1 merit with half the
/// infeasibility's decrease to spare: `(g^T p + max(p^T W p, 0) / 2) / (infeasibility / 2)` (Nocedal &
/// Wright, Eq. 18.36). Only asked for where the point is infeasible beyond the tolerance: at a feasible one
/// the quotient is a rounding over a rounding.
fn descent_penalty(
    p: &DVector<f64>,
    g: &DVector<f64>,
    w: &DMatrix<f64>,
    infeasibility: f64,
) -> f64 {
    let curvature = 0.5 * p.dot(&(w * p)).max(0.0);
    (g.dot(p) + curvature) / (0.5 * infeasibility)
}

/// The rounding of the terminal residual's l1 norm, `q(T)` computed to some tens of ulps.
const RESIDUAL_ROUNDING: f64 = 1e-14;

/// The step length after which the line search turns to [`Polisher::recut`]: a full step the merit refuses
/// twice halved.
const RECUT_BELOW: f64 = 0.25;

/// Rounds of [`Polisher::recut`]: each adds the extremes its last step breaks.
const RECUT_ROUNDS: usize = 4;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::problem::definition::Problem;

    #[test]
    fn reaches_the_target_and_a_kkt_point() {
        let planner = Planner::new(Problem::default()).unwrap();
        let start = [-0.05, -0.25, -0.25, -0.2, 0.3, 0.1, 0.0, -0.2];
        let p = polish(&planner, &start, &PolishSettings::default()).unwrap();
        assert!(p.converged, "{p:?}");
        assert!((p.final_state - planner.problem().target).amax() < 1e-12);
        // The best motion as found by SciPy's SLSQP from 30 random starts on the same model.
        assert!((p.energy - 0.317_827_972_2).abs() < 1e-9, "{}", p.energy);
        assert!(p.kkt_residual < 1e-10);
    }

    #[test]
    fn a_polish_before_a_deadline_is_the_polish_until_the_deadline_comes() {
        let planner = Planner::new(Problem::default()).unwrap();
        let start = [-0.05, -0.25, -0.25, -0.2, 0.3, 0.1, 0.0, -0.2];
        let settings = PolishSettings::default();
        let whole = polish(&planner, &start, &settings).unwrap();
        let later = Instant::now() + Duration::from_secs(3600);
        for deadline in [None, Some(later)] {
            let (p, due) = polish_before(&planner, &start, &settings, deadline).unwrap();
            assert!(!due);
            assert_eq!(p, whole);
        }
        // A deadline already past: no SQP iteration begins, and the start is returned as it was.
        let (p, due) = polish_before(&planner, &start, &settings, Some(Instant::now())).unwrap();
        assert!(due && !p.converged && p.iterations == 0);
        assert_eq!(p.params, start);
    }

    #[test]
    fn converges_where_the_line_search_meets_rounding() {
        // Adaptive RK4 puts the terminal residual at its noise floor while the KKT residual is still large:
        // a stale Hessian used to end in steps halved into rounding, never moving x.
        let problem = Problem {
            robot: crate::Robot {
                momentum: -0.7,
                ..crate::Robot::default()
            },
            accuracy: crate::Accuracy::Tolerance(1e-8),
            target: nalgebra::Vector3::new(
                0.249_561_546_190_983_7,
                0.374_425_416_777_567_24,
                0.533_246_667_574_028_9,
            ),
            ..Problem::default()
        };
        let planner = Planner::new(problem).unwrap();
        let start = [
            0.039_241_2,
            -0.015_877_9,
            -0.079_618,
            0.032_046_7,
            0.029_174,
            -0.092_679_6,
            0.090_956_6,
            0.096_109_5,
        ];
        let p = polish(&planner, &start, &PolishSettings::default()).unwrap();
        assert!(p.converged && p.iterations < 30, "{p:?}");
    }

    #[test]
    fn a_polish_that_ends_unchecked_ends_at_a_point_its_check_certifies() {
        // The paper's task with its leg's stroke past its ends cut by half, so that a limit is active (the
        // polish of an active extreme converges more slowly than the terminal rows): ended unchecked, the
        // point meets the target and every limit, and the check there (a polish from it) finds the optimum
        // at once, with no step.
        let free = Planner::new(Problem::default()).unwrap();
        let start = [-0.05, -0.25, -0.25, -0.2, 0.3, 0.1, 0.0, -0.2];
        let free_optimum = polish(&free, &start, &PolishSettings::default()).unwrap();
        let swing = free.trajectory(&free_optimum.params, 2001).unwrap();
        let highest = swing.q.iter().fold(f64::MIN, |h, q| h.max(q.y));
        let mut problem = Problem::default();
        let ends = problem.start.y.max(problem.target.y);
        assert!(
            highest > ends + 0.01,
            "the leg strokes past its ends: {highest} {ends}"
        );
        problem.robot.limits.leg = Some((-1.0, ends + 0.5 * (highest - ends)));
        let planner = Planner::new(problem).unwrap();
        let limits = planner.limit_set().unwrap();
        let optimum = polish(&planner, &free_optimum.params, &PolishSettings::default()).unwrap();
        assert!(
            optimum.converged && !optimum.active.is_empty(),
            "{optimum:?}"
        );
        let checked = PolishSettings {
            constraint_tolerance: 1e-9,
            kkt_tolerance: 1e-6,
            limit_corrections: true,
            ..PolishSettings::default()
        };
        let unchecked = PolishSettings {
            last_step_checked: false,
            ..checked
        };
        let mut ended_unchecked = 0;
        for k in 0..8 {
            // As a replan's: the optimum of the same task with its body's target moved a little.
            let mut moved = planner.problem().clone();
            moved.target.z += 2e-3 * (f64::from(k) * 0.9).sin();
            let moved = Planner::new(moved).unwrap();
            let a = polish(&moved, &optimum.params, &checked).unwrap();
            let b = polish(&moved, &optimum.params, &unchecked).unwrap();
            assert!(
                a.converged && b.converged && b.iterations <= a.iterations,
                "{a:?} {b:?}"
            );
            assert!((b.final_state - moved.problem().target).amax() <= 1e-9);
            assert!(b.violation <= 1e-9 && limits.violation(&b.params) <= 1e-9);
            let again = polish(&moved, &b.params, &checked).unwrap();
            assert!(again.converged && again.iterations == 0, "{again:?}");
            assert!((again.energy - a.energy).abs() < 1e-9 * a.energy);
            // The same steps to the same point, the last check left out: the residual reported is the one
            // before the last step.
            assert_eq!(b.params, a.params);
            ended_unchecked += usize::from(b.kkt_residual > a.kkt_residual);
        }
        // Not a vacuous check: one of these polishes (k = 6) ended before its last check.
        assert!(ended_unchecked >= 1, "{ended_unchecked}");
    }
}
