//! What every shrinking-horizon replanner keeps, whatever its robot: the plans put in force, the one found too
//! late (or out of iterations) that is the next tick's warm start, the rules that put a replan in force (only
//! where it came within its budget; one out of SQP iterations only where it already meets the target,
//! [`Ending`]), and each tick's record.

use std::time::Instant;

use crate::closed_loop::motion::Motion;
use crate::closed_loop::replanner::{Status, Tick};

/// The terminal residual `max |q(T) - q_f|` (rad, m) below which a replan that ran out of SQP iterations is
/// put in force all the same (the real-time iteration): it is the best plan there is from the measured
/// state, and the next tick improves it further. A stalled polish is never put in force.
pub const IN_FORCE_RESIDUAL: f64 = 1e-6;

/// How a replan's warm-started polish ended, for the rule of the real-time iteration (a bounded number of SQP
/// iterations per tick, the rest on the next), whatever the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    /// Converged, or out of iterations where it already meets the target within [`IN_FORCE_RESIDUAL`] and
    /// every limit within the polish's tolerance: put in force.
    InForce,
    /// Out of iterations short of that: out of force, the next tick's warm start ([`Horizon::carry`]).
    Carried,
    /// Stalled with iterations left (the measured state has left the plan's basin): the continuation in the
    /// limits, then the search.
    Stalled,
}

impl Ending {
    /// The ending of a polish that `converged` (or not) after `iterations` of at most `max_iterations`, its
    /// end `residual` from the target and its worst `violation` of a limit against `tolerance`.
    pub fn of(
        converged: bool,
        (iterations, max_iterations): (usize, usize),
        residual: f64,
        (violation, tolerance): (f64, f64),
    ) -> Self {
        let ran_out = iterations >= max_iterations;
        if converged || (ran_out && residual <= IN_FORCE_RESIDUAL && violation <= tolerance) {
            Self::InForce
        } else if ran_out {
            Self::Carried
        } else {
            Self::Stalled
        }
    }
}

/// A plan in force: its problem and knot values, and the joints' motion they make.
pub trait Planned {
    /// The joints' motion.
    fn motion(&self) -> &Motion;
}

/// The plans of one flight: those put in force, the first at time 0, and a later one not in force that the
/// next replan starts from.
#[derive(Debug, Clone)]
pub struct Horizon<S> {
    segments: Vec<S>,
    late: Option<S>,
}

impl<S: Planned> Horizon<S> {
    /// The flight with `first` in force from time 0.
    pub fn new(first: S) -> Self {
        Self {
            segments: vec![first],
            late: None,
        }
    }

    /// The plans put in force, the first at time 0.
    pub fn segments(&self) -> &[S] {
        &self.segments
    }

    /// The plan in force at flight time `t`: the one that began last at or before `t`.
    pub fn in_force(&self, t: f64) -> &S {
        self.segments
            .iter()
            .rev()
            .find(|s| s.motion().start <= t)
            .unwrap_or(&self.segments[0])
    }

    /// The warm start of a replan from `t` lasting `duration` on `intervals` knot intervals: the rates at its
    /// interior knots of the plan in force, or of a later one that was late or ran out of iterations.
    pub fn warm_start(&self, t: f64, duration: f64, intervals: usize) -> Vec<f64> {
        let n = intervals as f64;
        let times: Vec<f64> = (1..intervals)
            .map(|i| t + duration * i as f64 / n)
            .collect();
        self.late
            .as_ref()
            .unwrap_or_else(|| self.in_force(t))
            .motion()
            .controls_at(&times)
    }

    /// Keeps `late` (or none) as the next replan's warm start, out of force.
    pub fn carry(&mut self, late: Option<S>) {
        self.late = late;
    }

    /// Puts `found` in force where it came within `budget` of `began`; a late plan becomes the next
    /// replan's warm start. Returns the tick's status and the replan's SQP iterations; a tick over its
    /// budget says so, whatever it found.
    pub fn settle(
        &mut self,
        found: Result<(S, usize), (Status, usize)>,
        began: Instant,
        budget: Option<f64>,
    ) -> (Status, usize) {
        let spent = began.elapsed().as_secs_f64();
        let late = budget.filter(|&b| spent > b).map(|budget| {
            format!(
                "the replan took {:.3} ms, over the budget of {:.3} ms",
                spent * 1e3,
                budget * 1e3
            )
        });
        let (segment, iterations) = match found {
            Ok(found) => found,
            Err((Status::Kept(why), iterations)) => {
                let why = match late {
                    Some(late) => format!("{why}; {late}"),
                    None => why,
                };
                return (Status::Kept(why), iterations);
            }
            Err(kept) => return kept,
        };
        if let Some(why) = late {
            // Too late to be in force, but the best guess there is: the next replan starts from it.
            self.late = Some(segment);
            return (Status::Kept(why), iterations);
        }
        self.segments.push(segment);
        self.late = None;
        (Status::Replanned, iterations)
    }

    /// The energy of the plan in force from `t` on.
    pub fn energy_left(&self, t: f64) -> f64 {
        self.in_force(t).motion().energy_from(t)
    }

    /// The record of a tick at `t` that estimated `momentum`, spent `spent` s and `iterations` SQP iterations
    /// replanning, and did what `status` says, with the energy of the plan in force from `t` on.
    pub fn tick(
        &self,
        t: f64,
        momentum: f64,
        spent: f64,
        iterations: usize,
        status: Status,
    ) -> Tick {
        Tick {
            momentum,
            energy_left: self.energy_left(t),
            replan_time: spent,
            iterations,
            status,
        }
    }
}

/// `v` as Python writes a float (`nan`, `inf`, `0.5`, `1.0`), so that the messages read as the Python API's.
pub fn repr(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.into()
    } else if v.fract() == 0.0 && v.abs() < 1e16 {
        format!("{v:.1}")
    } else {
        format!("{v}")
    }
}

/// A measured joint `value` moved onto `bounds` where it lies within `tolerance` outside them (a sensor's
/// noise at a joint's stop); `Err((low, high))` where it lies farther out.
pub fn admit(value: f64, bounds: Option<(f64, f64)>, tolerance: f64) -> Result<f64, (f64, f64)> {
    match bounds {
        Some((low, high)) if !(low - tolerance..=high + tolerance).contains(&value) => {
            Err((low, high))
        }
        _ => Ok(within(value, bounds)),
    }
}

/// `value` within `bounds`, where there are any.
pub fn within(value: f64, bounds: Option<(f64, f64)>) -> f64 {
    bounds.map_or(value, |(low, high)| value.clamp(low, high))
}
