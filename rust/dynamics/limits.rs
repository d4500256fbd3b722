//! The robot's limits (beyond the paper): the leg's stroke, the hip's range, the motors' speed and
//! acceleration, and the servos' position commands within the ranges. Each holds at every instant of the
//! flight; the planning layer turns them into linear inequalities in the knot values.

use crate::error::{number, HoprsError, Result};

/// A closed range `[low, high]`.
pub type Range = (f64, f64);

/// The robot's limits; `None` is no limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Leg extension in m: `leg.0 <= l(t) <= leg.1`. The paper's `l = 0.5 m` read as the stroke.
    pub leg: Option<Range>,
    /// Leg angle in rad: `hip.0 <= psi(t) <= hip.1`.
    pub hip: Option<Range>,
    /// Motor speeds: `|u1(t)| <= speed.0` rad/s, `|u2(t)| <= speed.1` m/s.
    pub speed: Option<Range>,
    /// Motor accelerations, the torque proxy: `|du1/dt| <= acceleration.0` rad/s^2,
    /// `|du2/dt| <= acceleration.1` m/s^2.
    pub acceleration: Option<Range>,
    /// The servos' lags `(tau_1, tau_2)` in s that their position commands lead the motion by: the hip's
    /// command `psi(t) + tau_1 u1(t)` within `hip` and the leg's `l(t) + tau_2 u2(t)` within `leg`. A
    /// first-order lag `p' = (c - p) / tau` follows the motion itself under that command (the lag's exact
    /// inverse), and only while the command stays within the range: clamped, the servo falls behind. A lag of
    /// zero, or a joint without a range, adds nothing.
    pub command_lead: Option<Range>,
}

impl Default for Limits {
    /// The paper's robot: the leg within its 0.5 m stroke, nothing else.
    fn default() -> Self {
        Self {
            leg: Some((0.0, 0.5)),
            ..Self::NONE
        }
    }
}

/// Largest magnitude of a limit's value: beyond it the knot values that meet it overflow the energy.
const LARGEST: f64 = 1e6;

/// Longest command lead, in s: a servo a minute behind its command is not one a flight can use.
const MAX_LEAD: f64 = 60.0;

impl Limits {
    /// No limit at all.
    pub const NONE: Self = Self {
        leg: None,
        hip: None,
        speed: None,
        acceleration: None,
        command_lead: None,
    };

    /// True when no limit is set.
    pub fn is_empty(&self) -> bool {
        *self == Self::NONE
    }

    /// The command leads `(tau_1, tau_2)` (zero where none is set).
    pub fn leads(&self) -> [f64; 2] {
        self.command_lead.map_or([0.0; 2], |(a, b)| [a, b])
    }

    /// Refuses contradictory or non-finite limits: a range needs `low < high`, a speed or acceleration
    /// bound is `> 0`, a command lead is `>= 0`.
    pub fn validate(&self) -> Result<()> {
        for (name, range) in [("leg", self.leg), ("hip", self.hip)] {
            if let Some((low, high)) = range {
                if !(low.is_finite() && high.is_finite() && low < high)
                    || low.abs().max(high.abs()) > LARGEST
                {
                    return Err(HoprsError::invalid(
                        &format!("Robot.limits.{name}"),
                        &format!(
                            "(low, high) with finite low < high in [-{LARGEST:e}, {LARGEST:e}]"
                        ),
                        format!("({}, {})", number(low), number(high)),
                    ));
                }
            }
        }
        if let Some((t1, t2)) = self.command_lead {
            for (k, t) in [t1, t2].into_iter().enumerate() {
                if !(t.is_finite() && (0.0..=MAX_LEAD).contains(&t)) {
                    return Err(HoprsError::invalid(
                        &format!("Robot.limits.command_lead[{k}]"),
                        &format!("finite and in [0, {MAX_LEAD}] s"),
                        t,
                    ));
                }
            }
        }
        for (name, bounds) in [("speed", self.speed), ("acceleration", self.acceleration)] {
            if let Some((b1, b2)) = bounds {
                for (k, b) in [b1, b2].into_iter().enumerate() {
                    if !(b.is_finite() && b > 0.0 && b <= LARGEST) {
                        return Err(HoprsError::invalid(
                            &format!("Robot.limits.{name}[{k}]"),
                            &format!("finite and in (0, {LARGEST:e}]"),
                            b,
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contradictions_are_refused_by_name() {
        let cases = [
            (
                Limits {
                    leg: Some((0.5, 0.0)),
                    ..Limits::NONE
                },
                "Robot.limits.leg",
            ),
            (
                Limits {
                    hip: Some((f64::NAN, 1.0)),
                    ..Limits::NONE
                },
                "Robot.limits.hip",
            ),
            (
                Limits {
                    speed: Some((1.0, -0.1)),
                    ..Limits::NONE
                },
                "Robot.limits.speed[1]",
            ),
            (
                Limits {
                    acceleration: Some((0.0, 1.0)),
                    ..Limits::NONE
                },
                "Robot.limits.acceleration[0]",
            ),
            (
                Limits {
                    command_lead: Some((0.01, -1e-3)),
                    ..Limits::NONE
                },
                "Robot.limits.command_lead[1]",
            ),
            (
                Limits {
                    command_lead: Some((f64::INFINITY, 0.0)),
                    ..Limits::NONE
                },
                "Robot.limits.command_lead[0]",
            ),
        ];
        for (limits, field) in cases {
            let message = limits.validate().unwrap_err().to_string();
            assert!(message.starts_with(field), "{message}");
        }
        assert!(Limits::default().validate().is_ok());
    }
}
