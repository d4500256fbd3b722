//! The shrinking-horizon replanner of a planar tree (SPEC, "Any planar tree"): the two-joint
//! [`Replanner`](crate::closed_loop::replanner::Replanner)'s tick for k joints, every tick in the core.
//!
//! Each [`TreeReplanner::step`] takes what the robot measures (every joint's position and rate, `theta` and
//! its rate), fits the tree's masses and inertias to the ticks so far ([`MassFit`]: the scales on them
//! that keep the measured momentum constant), estimates the angular momentum with that tree (`J(r) theta' +
//! a(r) . u`, averaged over the ticks), and polishes the rest of the flight from there to the target in the
//! time left, starting from the rates of the plan in force (`TreeProblem::start_controls`) so that the
//! motors go on from where they are, warm-started from the plan in force at the new knots, within a bound on
//! its SQP iterations (the real-time iteration: a replan that runs out is put in force where it already meets the target and every range, otherwise carried
//! to the next tick as its warm start, [`Ending`]). Where that polish stalls, the continuation in the ranges
//! from the free optimum ([`replanned_tree_within`]), then a search plans it from scratch (where asked for).
//! A replan that fails, or takes longer than the budget, leaves the plan in force (a late plan is the next
//! tick's warm start). Near the end the plan in force is held. The servos' command leads their lag, each
//! joint's fitted from the ticks ([`LagFit`]).

use std::time::Instant;

use crate::closed_loop::horizon::{admit, repr, within, Ending, Horizon};
use crate::closed_loop::lag::LagFit;
use crate::closed_loop::mass_fit::MassFit;
use crate::closed_loop::replanner::{Status, Tick, REPLAN_POLISH};
use crate::closed_loop::tree_segment::TreeSegment;
use crate::dynamics::tree::PlanarTree;
use crate::error::{finite_slice, HoprsError, Result};
use crate::planning::problem::tree::TreeProblem;
use crate::planning::run::tree_plan::{plan_tree, polish_tree_from, TreeOptions};
use crate::planning::run::tree_replan::replanned_tree_within;

/// How a tree's replanner works; every field checked by the caller.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeSettings {
    /// The joints' names, for the messages.
    pub joints: Vec<String>,
    /// The time left (s) below which the plan in force is held to the end.
    pub hold: f64,
    /// Measured joint positions within this of a range are taken as on it; farther outside they are refused.
    pub tolerance: f64,
    /// True: a replan starts the joints where the plan in force has them; false: at the measured ones.
    pub from_reference: bool,
    /// The replans' fixed RK4 steps.
    pub rk4_steps: usize,
    /// The servos' first-order lag (s) as believed (0: servos that follow their command at once).
    pub servo_lag: f64,
    /// True: each joint's lag is fitted from the ticks.
    pub fit_lag: bool,
    /// True: the links' masses and inertias are fitted from the ticks ([`MassFit`]), and the replans plan
    /// with them and the momentum they give; false: with the problem's tree and each tick's own estimate.
    pub fit_masses: bool,
    /// The time (s) a replan may take; `None`: never late.
    pub budget: Option<f64>,
    /// The SQP iterations of one tick's polish (each of the continuation's polishes too); the tree polish's
    /// own bound, [`MAX_ITERATIONS`](crate::planning::solvers::tree_polish::MAX_ITERATIONS), for none.
    pub iterations: usize,
    /// Where the warm-started polish and the continuation stall, a plan searched from scratch with these options; `None`: the
    /// plan in force is kept.
    pub search: Option<TreeOptions>,
}

/// The closed loop of one tree's flight: the plans in force so far and the servos' lags as fitted.
#[derive(Debug, Clone)]
pub struct TreeReplanner {
    problem: TreeProblem,
    settings: TreeSettings,
    horizon: Horizon<TreeSegment>,
    last: Option<f64>,
    lags: LagFit,
    masses: MassFit,
}

impl TreeReplanner {
    /// The replanner of `problem`'s whole flight with `params` (a plan of `problem`) in force at time 0.
    pub fn new(problem: TreeProblem, params: Vec<f64>, settings: TreeSettings) -> Result<Self> {
        problem.validate()?;
        finite_slice("params", &params, problem.dimension())?;
        let k = problem.tree.joints();
        if settings.joints.len() != k {
            return Err(HoprsError::Shape {
                field: "joints".into(),
                expected: k,
                got: settings.joints.len(),
            });
        }
        let first = TreeSegment::new(0.0, &problem, params)?;
        let (inertia, _) = problem.tree.momentum_map(&problem.start[..k]);
        Ok(Self {
            lags: LagFit::new(settings.servo_lag, k),
            masses: MassFit::new(k + 1, inertia),
            problem,
            settings,
            horizon: Horizon::new(first),
            last: None,
        })
    }

    /// The plans put in force, the first at time 0.
    pub fn segments(&self) -> &[TreeSegment] {
        self.horizon.segments()
    }

    /// The joints' positions and rates `(r, u)` of the plan in force at flight time `t`.
    pub fn reference(&self, t: f64) -> (Vec<f64>, Vec<f64>) {
        self.horizon.in_force(t).motion.at(t)
    }

    /// The lags (s) the commands lead each joint's servo by.
    pub fn servo_lags(&self) -> Vec<f64> {
        if self.settings.fit_lag {
            self.lags.lags()
        } else {
            vec![self.settings.servo_lag; self.problem.tree.joints()]
        }
    }

    /// The scales on the problem's link masses (the base's 1), then on their inertias, as fitted so far (all
    /// 1 where they are not fitted).
    pub fn link_scales(&self) -> &[f64] {
        self.masses.scales()
    }

    /// The servos' position command at `t`: the plan in force led by each servo's lag, `r + tau r'`, within
    /// each joint's range (a first-order lag's output is a running average of its input, so a command within
    /// a range keeps the joint within it). Without a lag, the reference's `r`.
    pub fn command(&self, t: f64) -> Vec<f64> {
        let (r, u) = self.reference(t);
        if self.settings.servo_lag == 0.0 {
            return r;
        }
        let lags = self.servo_lags();
        (0..r.len())
            .map(|j| within(r[j] + lags[j] * u[j], self.problem.ranges[j]))
            .collect()
    }

    /// One tick at flight time `t` (in `[0, T]`, after the last tick's) with the measured state
    /// `(r, theta, u, theta')` (`2k + 2` values).
    pub fn step(&mut self, t: f64, measured: &[f64]) -> Result<Tick> {
        let k = self.problem.tree.joints();
        if measured.len() != 2 * k + 2 {
            return Err(HoprsError::Shape {
                field: "measured".into(),
                expected: 2 * k + 2,
                got: measured.len(),
            });
        }
        if self.last.is_some_and(|last| t <= last) || !(0.0..=self.problem.duration).contains(&t) {
            return Err(HoprsError::invalid(
                "t",
                "a flight time after the last tick's",
                t,
            ));
        }
        let since = t - self.last.unwrap_or(0.0);
        self.last = Some(t);
        let (position, rates) = (&measured[..k], &measured[k + 1..=2 * k]);
        let (theta, theta_rate) = (measured[k], measured[2 * k + 1]);
        if self.settings.fit_lag
            && self.settings.servo_lag > 0.0
            && measured.iter().all(|v| v.is_finite())
        {
            let command = self.command(t);
            self.lags.add(since, &command, position, rates);
        }
        let r = match self.admitted(measured) {
            Ok(r) => r,
            Err(why) => return Ok(self.horizon.tick(t, f64::NAN, 0.0, 0, Status::Refused(why))),
        };
        // The tick's time counts the fit of the masses too: it is the tick's work as much as the replan.
        let began = Instant::now();
        let (tree, momentum) = self.estimated(since, position, rates, theta_rate);
        let (inertia, coupling) = tree.momentum_map(&r);
        let momentum = momentum.unwrap_or_else(|| inertia * theta_rate + dot(&coupling, rates));
        let left = self.problem.duration - t;
        if left < self.settings.hold {
            return Ok(self.horizon.tick(t, momentum, 0.0, 0, Status::Held));
        }
        let (r_ref, u_ref) = self.reference(t);
        let mut start = r.clone();
        start.push(theta);
        if self.settings.from_reference {
            // The body where it will be once the servos have caught up with the reference: at a constant
            // momentum, moving the joints by dr turns it by -a . dr / J, to first order.
            let moved: Vec<f64> = r_ref.iter().zip(&r).map(|(a, b)| a - b).collect();
            start = (0..k)
                .map(|j| within(r_ref[j], self.problem.ranges[j]))
                .collect();
            start.push(theta - dot(&coupling, &moved) / inertia);
        }
        // The plan in force holds each speed bound; its rate at `t` may stand a rounding beyond it.
        let u_ref = u_ref
            .iter()
            .zip(&self.problem.speeds)
            .map(|(&u, bound)| bound.map_or(u, |s| u.clamp(-s, s)))
            .collect();
        let problem = TreeProblem {
            tree,
            momentum,
            duration: left,
            start,
            start_controls: u_ref,
            steps: self.settings.rk4_steps,
            ..self.problem.clone()
        };
        let (status, iterations) = self.replan(t, &problem, began);
        let spent = began.elapsed().as_secs_f64();
        Ok(self.horizon.tick(t, momentum, spent, iterations, status))
    }

    /// The tree the replans plan with and the momentum it gives where the masses are fitted
    /// ([`TreeSettings::fit_masses`]), this tick's measurement (standing for `since` s) added to the fit;
    /// the problem's tree and `None` (the tick's own estimate) where they are not, or where the base is
    /// infinitely heavy.
    fn estimated(
        &mut self,
        since: f64,
        position: &[f64],
        rates: &[f64],
        theta_rate: f64,
    ) -> (PlanarTree, Option<f64>) {
        let features = self
            .settings
            .fit_masses
            .then(|| self.problem.tree.link_momenta(position, rates, theta_rate))
            .flatten();
        let Some(features) = features else {
            return (self.problem.tree.clone(), None);
        };
        self.masses.add(since, features);
        // Scales within their range keep every mass and inertia >= 0: the tree is valid.
        match self.problem.tree.scaled(self.masses.scales()) {
            Ok(tree) => (tree, self.masses.momentum()),
            Err(_) => (self.problem.tree.clone(), None),
        }
    }

    /// The measured joints, moved onto a range they are within `tolerance` of; why not, in words, where the
    /// measurement is not finite or a joint is farther outside its range.
    fn admitted(&self, measured: &[f64]) -> std::result::Result<Vec<f64>, String> {
        let k = self.problem.tree.joints();
        let names = &self.settings.joints;
        for (i, &v) in measured.iter().enumerate() {
            if !v.is_finite() {
                let name = match i {
                    i if i < k => names[i].clone(),
                    i if i == k => "theta".into(),
                    i if i < 2 * k + 1 => format!("{}_rate", names[i - k - 1]),
                    _ => "theta_rate".into(),
                };
                return Err(format!("{name} = {} is not finite", repr(v)));
            }
        }
        let tolerance = self.settings.tolerance;
        let mut out = measured[..k].to_vec();
        for (j, value) in out.iter_mut().enumerate() {
            *value = admit(*value, self.problem.ranges[j], tolerance).map_err(|(low, high)| {
                format!(
                    "{} = {} is outside its range ({}, {})",
                    names[j],
                    repr(*value),
                    repr(low),
                    repr(high)
                )
            })?;
        }
        Ok(out)
    }

    /// Polishes `problem`, the rest of the flight from `t`, and puts it in force where it converged in time.
    fn replan(&mut self, t: f64, problem: &TreeProblem, began: Instant) -> (Status, usize) {
        let found = self.planned(t, problem);
        self.horizon.settle(found, began, self.settings.budget)
    }

    /// The plan of `problem` from flight time `t` and its SQP iterations: the warm-started polish; where that
    /// stalls, the continuation in the ranges from the free optimum ([`replanned_tree_within`]), then the
    /// search ([`TreeSettings::search`]); or what to log where none gives a plan to put in force.
    fn planned(
        &mut self,
        t: f64,
        problem: &TreeProblem,
    ) -> std::result::Result<(TreeSegment, usize), (Status, usize)> {
        let refused = |e: HoprsError| (Status::Kept(format!("the replan was refused ({e})")), 0);
        problem.validate().map_err(refused)?;
        let initial = self
            .horizon
            .warm_start(t, problem.duration, problem.intervals);
        let bound = self.settings.iterations;
        let polished = polish_tree_from(problem, &initial, bound).map_err(refused)?;
        let iterations = polished.iterations;
        let residual = polished
            .final_state
            .iter()
            .zip(&problem.target)
            .fold(0.0_f64, |worst, (q, target)| worst.max((q - target).abs()));
        let ending = Ending::of(
            polished.converged,
            (iterations, bound),
            residual,
            (polished.breach, REPLAN_POLISH.constraint_tolerance),
        );
        match ending {
            Ending::InForce => {
                let segment = TreeSegment::new(t, problem, polished.params).map_err(refused)?;
                return Ok((segment, iterations));
            }
            // Out of iterations, not stalled: the next tick goes on from here.
            Ending::Carried => {
                self.horizon
                    .carry(TreeSegment::new(t, problem, polished.params).ok());
            }
            Ending::Stalled => {
                if let Some(found) = replanned_tree_within(problem, &initial, bound)
                    .map_err(refused)?
                    .filter(|p| p.converged)
                {
                    let segment = TreeSegment::new(t, problem, found.params).map_err(refused)?;
                    return Ok((segment, iterations));
                }
                if let Some(options) = self.settings.search {
                    let plan = plan_tree(problem, options).map_err(refused)?;
                    let segment =
                        TreeSegment::new(t, problem, plan.polished.params).map_err(refused)?;
                    return Ok((segment, iterations + plan.polished.iterations));
                }
            }
        }
        Err((
            Status::Kept("the replan did not converge".into()),
            iterations,
        ))
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
