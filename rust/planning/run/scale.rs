//! The flight's own time scale: every problem is planned as the same motion stretched to the paper's
//! duration, so a flight of 0.2 s searches the landscape of one of 5 s.
//!
//! With `t' = s t` and `u' = u / s` every path in `(psi, l, theta)`, the start, the target and the position
//! limits (leg, hip) stay the same; the knot values (the given first ones too) become `lambda / s`, the energy
//! `E / s`, speed limits `v / s`, acceleration limits `a / s^2` and the momentum `L0 / s` (SPEC "Structure
//! worth exploiting"); a servo's lag is a time, and the command `r + tau u` the same with the lead `s tau`.
//! The planner takes `s = T_ref / T`, so the flight it plans always lasts [`REFERENCE_DURATION`], and maps
//! what it found back to the user's units. Invariant under the change, so stated for the reference flight:
//! the swarm's box and velocity clamp (knot values of `u'`), the penalty `mu` (weighing the reference
//! flight's energy, so the search's cost is `E / s + mu ||q(T) - q_f||^2`) and the integrator's steps and
//! tolerance (the paths are the same). At `T = T_ref`, `s = 1` and nothing is changed at all.

use crate::error::HoprsError;
use crate::planning::problem::definition::Problem;
use crate::planning::problem::limits::{bounded, Limit};
use crate::planning::run::plan::Plan;
use crate::planning::solvers::feasibility::short;
use crate::planning::solvers::polish::Polished;

/// The duration every problem is planned at: the paper's Sec. 5 flight, in s.
pub const REFERENCE_DURATION: f64 = 5.0;

/// The change of time scale `t' = s t` that takes a problem to the reference duration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeScale {
    /// `s = T_ref / T`.
    pub factor: f64,
}

impl TimeScale {
    /// The change that stretches `problem`'s flight to [`REFERENCE_DURATION`].
    pub fn of(problem: &Problem) -> Self {
        Self {
            factor: REFERENCE_DURATION / problem.duration,
        }
    }

    /// True where the flight already lasts the reference duration: then nothing is changed.
    #[allow(clippy::float_cmp)] // exactly 1: only then is the scaled problem the problem, bit for bit
    pub fn is_identity(self) -> bool {
        self.factor == 1.0
    }

    /// `problem` seen in the reference flight's time: the duration `T_ref`, speed limits, the first knot
    /// values (`start_controls`, speeds) and the momentum divided by `s`, acceleration limits by `s^2`, the
    /// command leads multiplied by `s`.
    pub fn problem(self, problem: &Problem) -> Problem {
        let s = self.factor;
        let mut scaled = problem.clone();
        scaled.duration = REFERENCE_DURATION;
        scaled.robot.momentum = problem.robot.momentum / s;
        scaled.start_controls = problem.start_controls / s;
        let limits = &mut scaled.robot.limits;
        limits.speed = limits.speed.map(|(a, b)| (a / s, b / s));
        limits.acceleration = limits.acceleration.map(|(a, b)| (a / (s * s), b / (s * s)));
        limits.command_lead = limits.command_lead.map(|(a, b)| (a * s, b * s));
        scaled
    }

    /// The user's knot values `lambda` as the reference flight's, `lambda / s`.
    pub fn params_in(self, params: &[f64]) -> Vec<f64> {
        params.iter().map(|x| x / self.factor).collect()
    }

    /// The reference flight's knot values as the user's, `s lambda'`.
    pub fn params_out(self, params: &[f64]) -> Vec<f64> {
        params.iter().map(|x| x * self.factor).collect()
    }

    /// A cost or energy of the reference flight in the user's units, `s J'`.
    pub fn energy_out(self, energy: f64) -> f64 {
        energy * self.factor
    }

    /// A polish of the reference flight in the user's units. The terminal multipliers and those of the
    /// position limits scale like the energy; a speed limit's multiplier (energy per unit of speed) is
    /// unchanged and an acceleration limit's divided by `s`; times are divided by `s`. The KKT residual is
    /// a gradient in `lambda` and unchanged; `violation` is the user problem's own (`violation` of the
    /// user's limits at the returned knot values).
    pub fn polished_out(self, polished: Polished, violation: f64) -> Polished {
        let s = self.factor;
        Polished {
            params: self.params_out(&polished.params),
            energy: self.energy_out(polished.energy),
            multipliers: polished.multipliers * s,
            active: polished
                .active
                .into_iter()
                .map(|mut a| {
                    a.time /= s;
                    a.multiplier *= match a.limit {
                        Limit::Hip | Limit::Leg | Limit::Command(_) => s,
                        Limit::Speed(_) => 1.0,
                        Limit::Acceleration(_) => 1.0 / s,
                    };
                    a
                })
                .collect(),
            violation,
            ..polished
        }
    }

    /// A plan of the reference flight in the user's units, but for the motion's own figures (the cost, the
    /// energy and `q(T)`), which the caller recomputes on the user's problem.
    pub fn plan_out(self, plan: Plan, polished: Option<Polished>) -> Plan {
        Plan {
            params: self.params_out(&plan.params),
            history: plan
                .history
                .into_iter()
                .map(|c| self.energy_out(c))
                .collect(),
            polish: polished,
            ..plan
        }
    }

    /// An error of the reference flight's problem as the user's: an infeasible or undecided request names the
    /// user's limits and duration (a refusal's verdict does not depend on the time scale; its words do).
    pub fn error_out(self, problem: &Problem, error: HoprsError) -> HoprsError {
        let (message, undecided) = match error {
            HoprsError::Infeasible(message) => (message, false),
            HoprsError::Undecided(message) => (message, true),
            other => return other,
        };
        let scaled = self.problem(problem);
        let mut message = message;
        for (theirs, ours) in bounded(&scaled.robot.limits)
            .iter()
            .zip(bounded(&problem.robot.limits).iter())
        {
            message = message.replace(&theirs.describe(), &ours.describe());
        }
        let duration = |t: f64| format!(" in {} s", short(t));
        let message = message.replace(&duration(REFERENCE_DURATION), &duration(problem.duration));
        if undecided {
            HoprsError::Undecided(message)
        } else {
            HoprsError::Infeasible(message)
        }
    }
}
