//! The robot in flight (paper Sec. 2): a body and one leg that rotates and extends, under conservation of
//! angular momentum.

use nalgebra::{Matrix3x2, Vector2, Vector3};

use crate::dynamics::limits::Limits;
use crate::error::{finite, positive, Result};

/// Mass and geometry of the robot, and its (conserved) angular momentum.
///
/// Configuration `q = (psi, l, theta)`: leg angle relative to the body, leg extension, body angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Robot {
    /// Body inertia `I` in kg m^2.
    pub body_inertia: f64,
    /// Leg mass `m` in kg, concentrated at the foot.
    pub leg_mass: f64,
    /// Upper-leg length `d` in m.
    pub upper_leg: f64,
    /// Angular momentum `L0` in kg m^2/s, conserved in flight; the paper's Eq. 2 takes it as zero.
    pub momentum: f64,
    /// The limits of the leg and its motors, held at every instant of a planned motion.
    pub limits: Limits,
}

impl Default for Robot {
    /// The robot of the paper's Sec. 5.
    fn default() -> Self {
        Self {
            body_inertia: 16.66,
            leg_mass: 10.0,
            upper_leg: 0.5,
            momentum: 0.0,
            limits: Limits::default(),
        }
    }
}

impl Robot {
    /// A robot with validated parameters (`I`, `m`, `d` finite and positive, `L0` finite) and the default
    /// [`Limits`].
    pub fn new(body_inertia: f64, leg_mass: f64, upper_leg: f64, momentum: f64) -> Result<Self> {
        Ok(Self {
            body_inertia: positive("Robot.body_inertia", body_inertia)?,
            leg_mass: positive("Robot.leg_mass", leg_mass)?,
            upper_leg: positive("Robot.upper_leg", upper_leg)?,
            momentum: finite("Robot.momentum", momentum)?,
            limits: Limits::default(),
        })
    }

    /// The leg's inertia about the hip, `m (l + d)^2`.
    #[inline]
    pub fn leg_inertia(&self, l: f64) -> f64 {
        let r = l + self.upper_leg;
        self.leg_mass * r * r
    }

    /// Body rate `dtheta/dt` for leg extension `l` and leg rate `u1` (Eq. 3, generalised to momentum `L0`):
    /// `(L0 - m (l+d)^2 u1) / (I + m (l+d)^2)`.
    #[inline]
    pub fn body_rate(&self, l: f64, u1: f64) -> f64 {
        let j = self.leg_inertia(l);
        (self.momentum - j * u1) / (self.body_inertia + j)
    }

    /// The coupling `k(l) = m (l+d)^2 / (I + m (l+d)^2)` of Eq. 3.
    #[inline]
    pub fn coupling(&self, l: f64) -> f64 {
        let j = self.leg_inertia(l);
        j / (self.body_inertia + j)
    }

    /// `dk/dl`, for the sensitivities of Eq. 3.
    #[inline]
    pub fn coupling_slope(&self, l: f64) -> f64 {
        let r = l + self.upper_leg;
        let j = self.leg_mass * r * r;
        let s = self.body_inertia + j;
        2.0 * self.leg_mass * r * self.body_inertia / (s * s)
    }

    /// `B(q)` of Eq. 3 (the momentum-free part): `q' = B(q) u + (0, 0, L0 / (I + m (l+d)^2))`.
    pub fn input_matrix(&self, q: &Vector3<f64>) -> Matrix3x2<f64> {
        Matrix3x2::new(1.0, 0.0, 0.0, 1.0, -self.coupling(q.y), 0.0)
    }

    /// `q' = B(q) u` (Eq. 3), with the drift `L0 / (I + m (l+d)^2)` in `theta` when `L0 != 0`.
    #[inline]
    pub fn velocity(&self, q: &Vector3<f64>, u: &Vector2<f64>) -> Vector3<f64> {
        Vector3::new(u.x, u.y, self.body_rate(q.y, u.x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn velocity_conserves_momentum() {
        let robot = Robot::new(16.66, 10.0, 0.5, 0.3).unwrap();
        let q = Vector3::new(0.2, 0.1, -0.4);
        let u = Vector2::new(0.7, -0.2);
        let v = robot.velocity(&q, &u);
        // Eq. 1: I theta' + m (l+d)^2 (theta' + psi') = L0.
        let momentum = robot.body_inertia * v.z + robot.leg_inertia(q.y) * (v.z + v.x);
        assert!((momentum - 0.3).abs() < 1e-14);
        let b = robot.input_matrix(&q);
        let zero_momentum = Robot {
            momentum: 0.0,
            ..robot
        };
        assert!((b * u - zero_momentum.velocity(&q, &u)).norm() < 1e-15);
    }

    #[test]
    fn coupling_slope_matches_difference() {
        let robot = Robot::default();
        let h = 1e-6;
        for l in [-0.2, 0.0, 0.25, 0.5] {
            let fd = (robot.coupling(l + h) - robot.coupling(l - h)) / (2.0 * h);
            assert!((fd - robot.coupling_slope(l)).abs() < 1e-9);
        }
    }

    #[test]
    fn refuses_bad_parameters() {
        assert!(Robot::new(0.0, 10.0, 0.5, 0.0).is_err());
        assert!(Robot::new(16.0, f64::NAN, 0.5, 0.0).is_err());
        assert!(Robot::new(16.0, 10.0, 0.5, f64::INFINITY).is_err());
    }
}
