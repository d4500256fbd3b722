//! What a request can reach where no motion within the robot's limits meets it: a motion reached by
//! continuation in `theta_f` from the extremes of `theta(T)`, or the refusal. A request beyond the extreme
//! toward its target is refused from those SQPs ([`extreme`]) alone.

use crate::error::{HoprsError, Result};
use crate::planning::problem::limits::{Bounded, LimitSet};
use crate::planning::problem::objective::Planner;
use crate::planning::solvers::continuation::{continuation, LEAD_MIN_STEP, MIN_STEP};
use crate::planning::solvers::extreme::{extreme, Extreme};
use crate::planning::solvers::feasibility::short;
use crate::planning::solvers::polish::{PolishSettings, Polished};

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
    use crate::dynamics::limits::Limits;
    use crate::planning::problem::definition::Problem;
    use crate::planning::solvers::feasibility::within_limits;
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
                    command_lead: None,
                },
                ..crate::Robot::default()
            },
            duration: 2.0 * 1.5 / 9.81,
            target: Vector3::new(0.49, 0.2, theta),
            ..Problem::default()
        };
        Planner::new(problem).unwrap()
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
