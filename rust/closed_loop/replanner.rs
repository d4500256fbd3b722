//! The shrinking-horizon replanner (model predictive control with one warm-started exact polish per tick, as
//! acados' real-time iteration does with one SQP step), every tick in the core.
//!
//! Each [`Replanner::step`] takes what the robot measures, estimates the angular momentum with the planner's
//! model (`L = J theta' + a psi' + b l'`, SPEC "The robot as built"), and polishes the rest of the flight from
//! there to the target in the time left, starting from the control of the plan in force
//! (`Problem::start_controls`) so that the motors go on from where they are, warm-started from the plan in
//! force at the new knots, with no search. Its work stops at the tick's deadline ([`DEADLINE_SHARE`] of the
//! budget; [`replan`](crate::planning::run::replan)). A replan that fails, or takes longer than the budget,
//! leaves the plan in force (a late plan, or one whose SQP iterations or time ran out, is the next tick's warm
//! start, so that a large change converges over a few ticks: the real-time iteration); one that finds nothing
//! says why, and no tick proves a target out of reach. Near the end, where too little time is
//! left to turn the body, the plan in force is held to the end. The servos' command leads their lag
//! ([`lag`](crate::closed_loop::lag)), and every replan keeps that command within the joints' ranges
//! (`Limits::command_lead`), so that the lagging servos follow the plan to its end.

use std::time::{Duration, Instant};

use crate::closed_loop::horizon::{admit, repr, within, Ending, Horizon};
use crate::closed_loop::lag::LagFit;
use crate::closed_loop::segment::Segment;
use crate::dynamics::limits::Limits;
use crate::dynamics::ode::Accuracy;
use crate::error::{HoprsError, Result};
use crate::optim::pso::SwarmConfig;
use crate::planning::problem::definition::Problem;
use crate::planning::problem::objective::Planner;
use crate::planning::run::replan::{replanned, replanned_within, searched, Attempt};
use crate::planning::solvers::polish::PolishSettings;

/// The tolerances of a replan's polish: the target met to 1e-9 (rad, m), five orders of magnitude below any
/// sensor's noise, and the KKT residual to 1e-6 of the gradient, which leaves the energy within about 1e-12 of
/// its optimum; a plan's own polish asks for 1e-12 and 1e-10, which cost a replan one more SQP iteration in
/// two (median 3 instead of 2 on a 0.4 s hop at 500 Hz). The line search corrects refused steps for the limits
/// too ([`PolishSettings::limit_corrections`]), and the replan ends at the point its last Newton step reaches
/// once that meets the target and every limit, unchecked ([`PolishSettings::last_step_checked`]); the merit's
/// penalty makes every step a descent direction ([`PolishSettings::descent_penalty`]).
pub const REPLAN_POLISH: PolishSettings = PolishSettings {
    constraint_tolerance: 1e-9,
    kkt_tolerance: 1e-6,
    max_iterations: 100,
    limit_corrections: true,
    last_step_checked: false,
    descent_penalty: true,
};

/// The share of a tick's budget its replan may work for: the rest is left for what follows the last SQP
/// iteration (the plan put in force) and for an iteration longer than the longest before it, so that a
/// replan the deadline stops still ends within its budget.
pub const DEADLINE_SHARE: f64 = 0.8;

/// The ticks' budgets a stalled replan's continuation in the limits may work for past the tick's own
/// deadline. A continuation cut at the deadline is dropped (its last motion, carried as the next warm start,
/// stalled again tick after tick on `examples/heavy_thigh.xml`'s 0.6 s hop), and on `examples/hopper.xml`'s
/// 0.6 s hop behind lagging servos no continuation then ever finished within a tick: the first plan was kept
/// to the end, 0.6 deg off. One that finishes late is the next tick's warm start (the tick reported late);
/// bounded, so that no tick blocks the loop for more than a few ticks.
pub const CONTINUATION_BUDGETS: f64 = 4.0;

/// The SQP iterations a stalled replan's continuation in the limits may always spend, whatever the clock says
/// ([`CONTINUATION_BUDGETS`] past the deadline bounds it only beyond these): measured by the wall clock alone,
/// another process's slices took its work away, and under the test suite's load `examples/hopper.xml`'s 0.6 s
/// hop behind lagging servos kept its first plan to the end (9.5 deg off) where, alone, its continuations of
/// 17-52 iterations within the leash had rescued it.
pub const CONTINUATION_FLOOR: usize = 40;

/// How the replanner works; every field checked by the caller.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// The time left (s) below which the plan in force is held to the end.
    pub hold: f64,
    /// Measured joint positions within this of a hip or leg limit are taken as on it; farther outside they
    /// are refused.
    pub tolerance: f64,
    /// True: a replan starts the joints where the plan in force has them (the servos' reference stays
    /// continuous); false: at the measured ones.
    pub from_reference: bool,
    /// The replans' fixed RK4 steps.
    pub rk4_steps: usize,
    /// The servos' first-order lag (s) as believed (0: servos that follow their command at once).
    pub servo_lag: f64,
    /// True: each joint's lag is fitted from the ticks ([`LagFit`]).
    pub fit_lag: bool,
    /// The time (s) a replan may take; `None`: never late.
    pub budget: Option<f64>,
    /// The polish's tolerances and the SQP iterations of one tick.
    pub polish: PolishSettings,
    /// Where the warm-started polish and the continuation in the limits stall (the measured state has left
    /// the basin of the plan in force), a plan searched from scratch by these swarms (`hoprs.optimize`'s
    /// swarms and polishes on one core, seed 0, without its refusal; the swarms stopped at the deadline), put
    /// in force as any replan is; `None`: the plan in force is kept.
    pub search: Option<SwarmConfig>,
}

/// What a tick did.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    /// A new plan is in force from this tick on.
    Replanned,
    /// Too close to the end: the plan in force is held.
    Held,
    /// The replan failed or was late; the plan in force stays. Why, in words.
    Kept(String),
    /// The measurement was kept out of the plan. Why, in words.
    Refused(String),
}

/// One tick.
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    /// The angular momentum estimated from the measurement (NaN where it was refused).
    pub momentum: f64,
    /// The energy of the plan in force from the tick on.
    pub energy_left: f64,
    /// The seconds the replan took (0 where none ran).
    pub replan_time: f64,
    /// The SQP iterations of the replan.
    pub iterations: usize,
    /// What the tick did.
    pub status: Status,
}

/// How [`Replanner::planned`] begins the reason of a replan that was refused (no motion meets its problem).
const REFUSED: &str = "the replan was refused";

/// A replan that put no plan in force: what the tick logs, its SQP iterations, and whether the tick's deadline
/// stopped it (where it did not, the replan found nothing in the time it had).
struct Unplanned {
    status: Status,
    iterations: usize,
    due: bool,
}

impl Unplanned {
    /// A replan that found nothing it could put in force, for the reason `why`, after `iterations`.
    fn kept(why: impl Into<String>, iterations: usize) -> Self {
        Self {
            status: Status::Kept(why.into()),
            iterations,
            due: false,
        }
    }
}

/// The names of a measurement's six values, in order.
const MEASURED: [&str; 6] = ["psi", "l", "theta", "psi_rate", "l_rate", "theta_rate"];

/// The closed loop of one flight: the plans in force so far and the servos' lag as fitted.
#[derive(Debug, Clone)]
pub struct Replanner {
    problem: Problem,
    settings: Settings,
    horizon: Horizon<Segment>,
    last: Option<f64>,
    lags: LagFit,
}

impl Replanner {
    /// The replanner of `problem`'s whole flight with `params` (a plan of `problem`) in force at time 0; with
    /// a servo lag, its replans keep the servos' commands within the joints' ranges ([`command_lead`]).
    pub fn new(mut problem: Problem, params: Vec<f64>, settings: Settings) -> Result<Self> {
        let planner = Planner::new(problem.clone())?;
        planner.check_params(&params)?;
        problem.robot.limits.command_lead = command_lead(&problem, [settings.servo_lag; 2]);
        problem.validate()?;
        // The first plan led too, before the flight (no tick's deadline): a plan in force that does not
        // lead the commands leaves every replan's warm start outside the led limits, where on
        // `examples/hopper.xml` behind 10 ms servos each tick's polish stalled and its continuation ran out of
        // time to the end. Where no led motion is found, the first plan is in force as it was planned.
        let first = match led(&problem, &params, &settings.polish) {
            Some(first) => first,
            None => Segment::new(0.0, &planner, params)?,
        };
        Ok(Self {
            lags: LagFit::new(settings.servo_lag, 2),
            problem,
            settings,
            horizon: Horizon::new(first),
            last: None,
        })
    }

    /// The plans put in force, the first at time 0.
    pub fn segments(&self) -> &[Segment] {
        self.horizon.segments()
    }

    /// `(psi, l, u1, u2)` of the plan in force at flight time `t`.
    pub fn reference(&self, t: f64) -> [f64; 4] {
        self.horizon.in_force(t).at(t)
    }

    /// The lags (s) the commands lead the hip's and the leg's servos by.
    pub fn servo_lags(&self) -> [f64; 2] {
        if self.settings.fit_lag {
            let lags = self.lags.lags();
            [lags[0], lags[1]]
        } else {
            [self.settings.servo_lag; 2]
        }
    }

    /// The servos' position command `(psi, l)` at `t`: the plan in force led by the servos' lag,
    /// `r + tau r'`, within the hip's and the leg's limits (a first-order lag's output is a running average
    /// of its input, so a command within a joint's range keeps the joint within it). A replan holds the
    /// command within them itself ([`command_lead`]), and so does the first plan, led before the flight; the
    /// clamp acts only on a plan in force without the lead (a first plan no led motion was found for, or a
    /// replan that went without it), on a joint whose target is on a bound, and on a lag fitted since the
    /// plan in force began.
    /// Without a lag, the reference's `(psi, l)`.
    pub fn command(&self, t: f64) -> [f64; 2] {
        let [psi, l, u1, u2] = self.reference(t);
        if self.settings.servo_lag == 0.0 {
            return [psi, l];
        }
        let [hip, leg] = self.servo_lags();
        let limits = &self.problem.robot.limits;
        [
            within(psi + hip * u1, limits.hip),
            within(l + leg * u2, limits.leg),
        ]
    }

    /// One tick at flight time `t` (in `[0, T]`, after the last tick's) with the measured `psi, l, theta`
    /// and their rates.
    pub fn step(&mut self, t: f64, measured: [f64; 6]) -> Result<Tick> {
        if self.last.is_some_and(|last| t <= last) || !(0.0..=self.problem.duration).contains(&t) {
            return Err(HoprsError::invalid(
                "t",
                "a flight time after the last tick's",
                t,
            ));
        }
        let since = t - self.last.unwrap_or(0.0);
        self.last = Some(t);
        if self.settings.fit_lag
            && self.settings.servo_lag > 0.0
            && measured.iter().all(|v| v.is_finite())
        {
            let command = self.command(t);
            self.lags.add(
                since,
                &command,
                &[measured[0], measured[1]],
                &[measured[3], measured[4]],
            );
            self.problem.robot.limits.command_lead = command_lead(&self.problem, self.servo_lags());
        }
        let (psi, l) = match self.admitted(measured) {
            Ok(joints) => joints,
            Err(why) => return Ok(self.horizon.tick(t, f64::NAN, 0.0, 0, Status::Refused(why))),
        };
        let (j, a, b) = self.problem.robot.rate_model().coefficients(psi, l);
        let momentum = j * measured[5] + a * measured[3] + b * measured[4];
        let left = self.problem.duration - t;
        if left < self.settings.hold {
            return Ok(self.horizon.tick(t, momentum, 0.0, 0, Status::Held));
        }
        let [psi_ref, l_ref, u1, u2] = self.reference(t);
        let mut start = [psi, l, measured[2]];
        if self.settings.from_reference {
            // The body where it will be once the servos have caught up with the reference: at a constant
            // momentum, moving the joints by (dpsi, dl) turns it by -(a dpsi + b dl) / J, to first order.
            // The plan in force holds the limits to its polish's tolerance, so its joints may stand a
            // rounding outside one, where a start is refused: onto the limit.
            let limits = &self.problem.robot.limits;
            start = [
                within(psi_ref, limits.hip),
                within(l_ref, limits.leg),
                measured[2] - (a * (psi_ref - psi) + b * (l_ref - l)) / j,
            ];
        }
        let began = Instant::now();
        let mut problem = self.problem.clone();
        problem.robot.momentum = momentum;
        problem.duration = left;
        problem.start = start.into();
        problem.start_controls = into_limits(start, [u1, u2], &self.problem.robot.limits).into();
        problem.accuracy = Accuracy::Steps(self.settings.rk4_steps);
        let (status, iterations) = self.replan(t, &problem, began);
        let spent = began.elapsed().as_secs_f64();
        Ok(self.horizon.tick(t, momentum, spent, iterations, status))
    }

    /// The measured joints, moved onto a limit they are within `tolerance` of; why not, in words, where the
    /// measurement is not finite or a joint is farther outside its limits.
    fn admitted(&self, measured: [f64; 6]) -> std::result::Result<(f64, f64), String> {
        if let Some((name, v)) = MEASURED.iter().zip(measured).find(|(_, v)| !v.is_finite()) {
            return Err(format!("{name} = {} is not finite", repr(v)));
        }
        let limits = &self.problem.robot.limits;
        let tolerance = self.settings.tolerance;
        let mut out = [measured[0], measured[1]];
        for (k, (name, bounds, unit)) in [("psi", limits.hip, "rad"), ("l", limits.leg, "m")]
            .into_iter()
            .enumerate()
        {
            out[k] = admit(out[k], bounds, tolerance).map_err(|(low, high)| {
                format!(
                    "{name} = {} {unit} is outside Robot.limits ({}, {})",
                    repr(out[k]),
                    repr(low),
                    repr(high)
                )
            })?;
        }
        Ok((out[0], out[1]))
    }

    /// Polishes `problem`, the rest of the flight from `t`, warm-started from the plan in force (or from a
    /// later one that was late or ran out of iterations), and puts it in force where it converged in time.
    /// The work stops at the tick's deadline, [`DEADLINE_SHARE`] of the budget after `began`. Where the replan
    /// finds no motion that keeps the servos' commands within the ranges from here, with time left before the
    /// deadline (the lags too long for the strokes, as 16 ms is on `examples/hopper.xml`'s 0.15 m leg after an
    /// untold takeoff rate), and the plan in force is the first plan (led for a flight that did not happen) or
    /// does not lead them either (such a replan), this tick's replan goes without the lead, its commands
    /// clamped near a stop (the joints trail the plan there, where the first plan would otherwise be kept to
    /// the end); the next tick tries the lead again. A later plan in force that leads them is kept instead:
    /// replacing it by one that does not, late in a hop, leaves the servos clamped to the end (dropping the
    /// lead for the rest of the flight after one such tick early in a 0.6 s hop behind 10 ms servos landed
    /// the hopper's leg 3.8e-3 m off).
    fn replan(&mut self, t: f64, problem: &Problem, began: Instant) -> (Status, usize) {
        let deadline = self
            .settings
            .budget
            .map(|b| began + Duration::from_secs_f64(DEADLINE_SHARE * b));
        let mut found = self.planned(t, problem, deadline);
        // No tick proves that no led motion exists (the deadline leaves the proof out): a led replan that
        // found nothing with time left is taken as one.
        let failed = matches!(&found, Err(Unplanned { due: false, .. }))
            && deadline.is_none_or(|d| Instant::now() < d);
        let unled = |p: &Problem| p.robot.limits.command_lead.is_none();
        let first = self.horizon.segments().len() == 1;
        if failed && !unled(problem) && (first || unled(&self.horizon.in_force(t).problem)) {
            let mut unled = problem.clone();
            unled.robot.limits.command_lead = None;
            found = self.planned(t, &unled, deadline);
        }
        let found = found.map_err(|u| (u.status, u.iterations));
        self.horizon.settle(found, began, self.settings.budget)
    }

    /// The plan of `problem` from flight time `t` and the tick's SQP iterations: the warm-started polish,
    /// where that stalls the rescue ([`Replanner::rescued`]); or what to log where none gives a plan to put
    /// in force. A polish the deadline stopped is carried to the next tick as one out of iterations is, or
    /// put in force where it already meets the target (the real-time iteration).
    fn planned(
        &mut self,
        t: f64,
        problem: &Problem,
        deadline: Option<Instant>,
    ) -> std::result::Result<(Segment, usize), Unplanned> {
        problem.validate().map_err(refused)?;
        let initial = self
            .horizon
            .warm_start(t, problem.duration, problem.intervals);
        let (planner, polished, due) =
            replanned(problem, &initial, &self.settings.polish, deadline).map_err(refused)?;
        let iterations = polished.iterations;
        let max_iterations = self.settings.polish.max_iterations;
        let ending = Ending::of(
            polished.converged,
            // Stopped by the deadline counts as out of iterations: the next tick goes on from here.
            (
                if due { max_iterations } else { iterations },
                max_iterations,
            ),
            (polished.final_state - problem.target).amax(),
            (
                polished.violation,
                self.settings.polish.constraint_tolerance,
            ),
        );
        match ending {
            Ending::InForce => Ok((
                in_force(t, &planner, polished.params, iterations)?,
                iterations,
            )),
            Ending::Carried => {
                self.horizon
                    .carry(Segment::new(t, &planner, polished.params).ok());
                let why = if due {
                    format!(
                        "the replan reached its deadline after {iterations} SQP iterations (carried to the \
                         next tick)"
                    )
                } else {
                    "the replan did not converge".into()
                };
                Err(Unplanned {
                    due,
                    ..Unplanned::kept(why, iterations)
                })
            }
            Ending::Stalled => self.rescued(t, problem, &initial, (iterations, deadline)),
        }
    }

    /// A replan whose warm-started polish stalled after `iterations`: the continuation in the limits from it
    /// ([`replanned_within`]), then the search ([`Settings::search`], for a basin the measured state has
    /// left), the search stopped at `deadline` ([`searched`]), the continuation [`CONTINUATION_BUDGETS`] later;
    /// the tick's SQP iterations, all of them counted.
    fn rescued(
        &self,
        t: f64,
        problem: &Problem,
        initial: &[f64],
        (iterations, deadline): (usize, Option<Instant>),
    ) -> std::result::Result<(Segment, usize), Unplanned> {
        let polish = &self.settings.polish;
        let mut spent = iterations;
        let leash = deadline
            .zip(self.settings.budget)
            .map(|(d, budget)| d + Duration::from_secs_f64(CONTINUATION_BUDGETS * budget));
        let within = replanned_within(problem, initial, polish, (leash, CONTINUATION_FLOOR))
            .map_err(refused)?;
        let mut attempts = vec![("continuation in the limits", within)];
        let time_left = deadline.is_none_or(|d| Instant::now() < d);
        if let Some(swarm) = self.settings.search.as_ref().filter(|_| time_left) {
            let search = searched(problem, swarm, deadline).map_err(refused)?;
            attempts.push(("search", search));
        }
        for (name, attempt) in attempts {
            let Attempt {
                found,
                iterations,
                due,
            } = attempt;
            spent += iterations;
            if let Some((planner, polished)) = found {
                return Ok((in_force(t, &planner, polished.params, spent)?, spent));
            }
            if due {
                let why = format!(
                    "the replan stalled and its {name} reached the deadline after {spent} SQP iterations"
                );
                return Err(Unplanned {
                    due: true,
                    ..Unplanned::kept(why, spent)
                });
            }
        }
        Err(Unplanned::kept("the replan did not converge", spent))
    }
}

/// The plan `params` of the whole flight re-planned under `problem`'s command lead from it (the polish,
/// then the continuation in the limits, neither bounded in time), `None` without a lead or where neither
/// converges.
fn led(problem: &Problem, params: &[f64], polish: &PolishSettings) -> Option<Segment> {
    problem.robot.limits.command_lead?;
    let polished = replanned(problem, params, polish, None)
        .ok()
        .filter(|(_, p, _)| p.converged)
        .map(|(planner, p, _)| (planner, p));
    let (planner, polished) = match polished {
        Some(found) => found,
        None => {
            replanned_within(problem, params, polish, (None, 0))
                .ok()?
                .found?
        }
    };
    Segment::new(0.0, &planner, polished.params).ok()
}

/// A replan refused by the core, as the tick logs it (a `map_err` hands the error over by value).
#[allow(clippy::needless_pass_by_value)]
fn refused(e: HoprsError) -> Unplanned {
    Unplanned::kept(format!("{REFUSED} ({e})"), 0)
}

/// The plan `params` of `planner`'s problem from `t`, to put in force; what to log where it is not a spline
/// plan, after `iterations`.
fn in_force(
    t: f64,
    planner: &Planner,
    params: Vec<f64>,
    iterations: usize,
) -> std::result::Result<Segment, Unplanned> {
    Segment::new(t, planner, params)
        .map_err(|_| Unplanned::kept("the replan is not a spline plan", iterations))
}

/// The servos' lags as the replans' command leads (`Limits::command_lead`): `None` without a lag, and no
/// lead for a joint without a range or whose target is on a bound of it, which a servo with its command
/// within the range reaches only as `t -> infinity` (`Problem` refuses it); there the command is clamped.
fn command_lead(problem: &Problem, lags: [f64; 2]) -> Option<(f64, f64)> {
    if lags.iter().all(|&lag| lag <= 0.0) {
        return None;
    }
    let limits = &problem.robot.limits;
    let lead = |k: usize, range: Option<(f64, f64)>| {
        let target = problem.target[k];
        range
            .filter(|&(low, high)| low < target && target < high)
            .map_or(0.0, |_| lags[k])
    };
    Some((lead(0, limits.hip), lead(1, limits.leg)))
}

/// The first knot values `rates` of a replan from `start`, but for a joint on a bound with a rate out of it:
/// the plan in force arrived there at rest to its polish's tolerance (a rate of 1e-6), and a rate out of the
/// bound a joint sits on would be refused; it is zero. With a command lead `tau`, a rate that leads the
/// command `start + tau rate` out of the range (the plan in force held it for the lag it was planned with,
/// to its polish's tolerance) is cut to lead it a billionth of the way short of the bound.
fn into_limits(start: [f64; 3], rates: [f64; 2], limits: &Limits) -> [f64; 2] {
    let mut out = rates;
    let leads = limits.leads();
    for (k, bounds) in [limits.hip, limits.leg].into_iter().enumerate() {
        if let Some((low, high)) = bounds {
            if (start[k] <= low && out[k] < 0.0) || (start[k] >= high && out[k] > 0.0) {
                out[k] = 0.0;
            }
            let lead = leads[k];
            if lead > 0.0 && !(low..=high).contains(&(start[k] + lead * out[k])) {
                let room = if out[k] > 0.0 { high } else { low } - start[k];
                out[k] = room / lead * (1.0 - 1e-9);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::run::optimize::warm_start;

    fn settings() -> Settings {
        Settings {
            hold: 0.25,
            tolerance: 1e-3,
            from_reference: true,
            rk4_steps: 50,
            servo_lag: 0.0,
            fit_lag: false,
            budget: None,
            polish: REPLAN_POLISH,
            search: None,
        }
    }

    /// The paper's problem and a plan of it, polished from a nearby motion.
    fn replanner() -> Replanner {
        let problem = Problem::default();
        let guess = [0.1, -0.3, -0.3, -0.1, 0.05, 0.05, 0.05, 0.05];
        let plan = warm_start(&problem, &guess, &PolishSettings::default())
            .expect("the paper's problem")
            .expect("a converged plan");
        Replanner::new(problem, plan.params, settings()).expect("a good plan")
    }

    #[test]
    fn a_replan_from_a_turned_body_ends_on_target_from_the_reference() {
        let mut rp = replanner();
        let [psi, l, u1, u2] = rp.reference(1.0);
        let tick = rp
            .step(1.0, [psi, l, 0.05, u1, u2, 0.0])
            .expect("a flight time");
        assert_eq!(tick.status, Status::Replanned);
        assert_eq!(rp.segments().len(), 2);
        // The reference stays continuous at the tick, and the new plan ends on the target at rest.
        let after = rp.reference(1.0);
        for (a, b) in after.iter().zip([psi, l, u1, u2]) {
            assert!((a - b).abs() < 1e-12, "{after:?}");
        }
        let end = rp.reference(5.0);
        let target = Problem::default().target;
        assert!((end[0] - target.x).abs() < 1e-9 && (end[1] - target.y).abs() < 1e-9);
        assert!(end[2].abs() < 1e-12 && end[3].abs() < 1e-12);
    }

    #[test]
    fn a_tick_past_its_deadline_carries_its_polish_and_says_it_was_late() {
        let mut rp = replanner();
        rp.settings.budget = Some(1e-9);
        let [psi, l, u1, u2] = rp.reference(1.0);
        let tick = rp
            .step(1.0, [psi, l, 0.05, u1, u2, 0.0])
            .expect("a flight time");
        let Status::Kept(why) = &tick.status else {
            panic!("{tick:?}")
        };
        assert!(
            why.starts_with("the replan reached its deadline after 0 SQP iterations")
                && why.contains("over the budget of 0.000 ms"),
            "{why}"
        );
        assert_eq!((tick.iterations, rp.segments().len()), (0, 1));
        // The next tick, with time to spare, goes on from the carried polish and puts its plan in force.
        rp.settings.budget = None;
        let [psi, l, u1, u2] = rp.reference(1.01);
        let tick = rp
            .step(1.01, [psi, l, 0.05, u1, u2, 0.0])
            .expect("a flight time");
        assert_eq!(tick.status, Status::Replanned);
        assert!(tick.iterations > 0);
    }

    #[test]
    fn a_replan_that_finds_nothing_keeps_the_plan_with_no_proof_in_the_tick() {
        // A body turning at 5 rad/s with 4 s left: 20 rad more than the plan, far beyond any motion that the
        // polish, the continuation or a short search finds within the leg's stroke and the hip's range. The
        // plan in force is kept, and no refusal is tried in the tick (where `optimize` would go on to one).
        let mut problem = Problem::default();
        problem.robot.limits.hip = Some((-1.5, 1.5));
        let guess = [0.1, -0.3, -0.3, -0.1, 0.05, 0.05, 0.05, 0.05];
        let plan = warm_start(&problem, &guess, &PolishSettings::default())
            .expect("the paper's problem within a hip's range")
            .expect("a converged plan");
        let mut rp = Replanner::new(problem, plan.params, settings()).expect("a good plan");
        let dimension = 6;
        rp.settings.search = Some(SwarmConfig {
            iterations: 10,
            ..SwarmConfig::paper(dimension, 0.5, 0.1)
        });
        let [psi, l, u1, u2] = rp.reference(1.0);
        let tick = rp
            .step(1.0, [psi, l, 0.0, u1, u2, 5.0])
            .expect("a flight time");
        assert_eq!(
            tick.status,
            Status::Kept("the replan did not converge".into())
        );
        assert!(tick.iterations > 0);
        assert_eq!(rp.segments().len(), 1);
    }

    #[test]
    #[allow(clippy::float_cmp)] // leads copied, rates left as they are
    fn the_servos_lags_lead_the_replans_commands_within_the_ranges() {
        let mut problem = Problem::default();
        // The paper's robot: no hip range (no lead there), the leg's target inside its stroke.
        assert_eq!(command_lead(&problem, [0.01, 0.02]), Some((0.0, 0.02)));
        assert_eq!(command_lead(&problem, [0.0; 2]), None);
        // A target on the stroke's end: no lead, the command clamped instead.
        problem.target.y = 0.5;
        assert_eq!(command_lead(&problem, [0.01, 0.02]), Some((0.0, 0.0)));
        // A start whose rate leads the command past the stroke's end is cut to lead it just short of it.
        let limits = Limits {
            command_lead: Some((0.0, 0.01)),
            ..Limits::default()
        };
        let rates = into_limits([0.0, 0.495, 0.0], [0.3, 1.0], &limits);
        assert_eq!(rates[0], 0.3);
        assert!(
            0.495 + 0.01 * rates[1] <= 0.5 && rates[1] > 0.5 - 1e-6,
            "{rates:?}"
        );
        assert_eq!(
            into_limits([0.0, 0.2, 0.0], [0.3, 1.0], &limits),
            [0.3, 1.0]
        );
    }

    #[test]
    fn bad_measurements_are_refused_and_the_end_is_held() {
        let mut rp = replanner();
        let tick = rp
            .step(0.5, [0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0])
            .expect("a flight time");
        assert_eq!(
            tick.status,
            Status::Refused("theta = nan is not finite".into())
        );
        let tick = rp
            .step(0.6, [0.0, 0.7, 0.0, 0.0, 0.0, 0.0])
            .expect("a flight time");
        assert_eq!(
            tick.status,
            Status::Refused("l = 0.7 m is outside Robot.limits (0.0, 0.5)".into())
        );
        assert!(tick.momentum.is_nan());
        let tick = rp
            .step(4.9, [0.0, 0.2, 0.0, 0.0, 0.0, 0.0])
            .expect("a flight time");
        assert_eq!(tick.status, Status::Held);
        assert_eq!(rp.segments().len(), 1);
        assert!(rp.step(4.8, [0.0; 6]).is_err());
    }
}
