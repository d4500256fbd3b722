//! The robot in flight (paper Sec. 2): a body and one leg that rotates and extends, under conservation of
//! angular momentum.

use nalgebra::{Matrix3x2, Vector2, Vector3};

use crate::dynamics::limits::Limits;
use crate::dynamics::multibody::{Links, MomentumMap, RateJet};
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
    /// The mass distribution beyond the paper's point foot on an infinitely heavy body (SPEC "The robot as
    /// built"); [`Links::PAPER`] is Eq. 3.
    pub links: Links,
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
            links: Links::PAPER,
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
            links: Links::PAPER,
        })
    }

    /// Refuses a parameter out of its range, naming it: `I`, `m`, `d` finite and positive, `L0` finite, and
    /// the [`Links`]' masses and lengths.
    pub fn validate(&self) -> Result<()> {
        Self::new(
            self.body_inertia,
            self.leg_mass,
            self.upper_leg,
            self.momentum,
        )?;
        self.links.validate()
    }

    /// The robot of Eq. 3 whose motion is this robot's, where there is one: a point foot, no thigh and the
    /// hip at the base's centre of mass, with the foot's reduced mass for a finite body mass (the robot
    /// itself for the paper's). Planning takes the fast path of Eq. 3 for it.
    pub fn as_point_foot(&self) -> Option<Self> {
        self.links
            .point_foot_mass(self.leg_mass)
            .map(|leg_mass| Self {
                leg_mass,
                links: Links::PAPER,
                ..*self
            })
    }

    /// The momentum map `theta' = (L0 - a u1 - b u2) / J` of the whole robot.
    pub fn momentum_map(&self) -> MomentumMap {
        MomentumMap::new(
            self.body_inertia,
            self.leg_mass,
            self.upper_leg,
            self.momentum,
            &self.links,
        )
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

    /// `q' = B(q) u` of Eq. 3 for this robot's parameters, with the drift `L0 / (I + m (l+d)^2)` in `theta`
    /// when `L0 != 0`; [`BodyRate::velocity`] is the whole robot's.
    #[inline]
    pub fn velocity(&self, q: &Vector3<f64>, u: &Vector2<f64>) -> Vector3<f64> {
        Vector3::new(u.x, u.y, self.body_rate(q.y, u.x))
    }

    /// The body rate of the whole robot, ready to evaluate.
    pub fn rate_model(&self) -> BodyRate {
        match self.as_point_foot() {
            Some(point) => BodyRate::Eq3(point),
            None => BodyRate::Built(self.momentum_map()),
        }
    }
}

/// The body rate `theta' = g(psi, l, u1, u2)` of a robot: Eq. 3 (with the reduced mass where the body is
/// finite) for a point foot, the momentum map of [`crate::dynamics::multibody`] otherwise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BodyRate {
    /// Eq. 3 of the robot held.
    Eq3(Robot),
    /// The whole robot's momentum map.
    Built(MomentumMap),
}

impl BodyRate {
    /// `g(psi, l, u1, u2)`.
    #[inline]
    pub fn rate(&self, psi: f64, l: f64, u1: f64, u2: f64) -> f64 {
        match self {
            Self::Eq3(robot) => robot.body_rate(l, u1),
            Self::Built(map) => map.rate(psi, l, u1, u2),
        }
    }

    /// `(J, a, b)` of the angular momentum `L = J theta' + a u1 + b u2` at `(psi, l)` (SPEC "The robot as
    /// built"); for Eq. 3 `J = I + m (l + d)^2`, `a = m (l + d)^2`, `b = 0`.
    pub fn coefficients(&self, psi: f64, l: f64) -> (f64, f64, f64) {
        match self {
            Self::Eq3(robot) => {
                let r = l + robot.upper_leg;
                let j = robot.leg_mass * r * r;
                (robot.body_inertia + j, j, 0.0)
            }
            Self::Built(map) => map.coefficients(psi, l),
        }
    }

    /// `q' = (u1, u2, g)`.
    #[inline]
    pub fn velocity(&self, q: &Vector3<f64>, u: &Vector2<f64>) -> Vector3<f64> {
        Vector3::new(u.x, u.y, self.rate(q.x, q.y, u.x, u.y))
    }

    /// `g` and its gradient in `(psi, l, u1, u2)`.
    #[inline]
    pub fn gradient(&self, psi: f64, l: f64, u1: f64, u2: f64) -> (f64, [f64; 4]) {
        match self {
            Self::Eq3(robot) => {
                let r = l + robot.upper_leg;
                let j = robot.leg_mass * r * r;
                let inertia = robot.body_inertia + j;
                let rate = (robot.momentum - j * u1) / inertia;
                let rate_l = -2.0 * robot.leg_mass * r * (u1 * robot.body_inertia + robot.momentum)
                    / (inertia * inertia);
                (rate, [0.0, rate_l, -j / inertia, 0.0])
            }
            Self::Built(map) => {
                let jet = map.rate_jet(psi, l, u1, u2);
                (jet.value, jet.gradient)
            }
        }
    }

    /// `g` with its gradient and Hessian in `(psi, l, u1, u2)`.
    pub fn jet(&self, psi: f64, l: f64, u1: f64, u2: f64) -> RateJet {
        match self {
            Self::Eq3(robot) => {
                let (m, inertia) = (robot.leg_mass, robot.body_inertia);
                let r = l + robot.upper_leg;
                let jl = m * r * r;
                let (dj, ddj) = (2.0 * m * r, 2.0 * m);
                let total = inertia + jl;
                let push = u1 * inertia + robot.momentum;
                // g = (L0 - J u1) / (I + J): g_l = -(u1 I + L0) J' / (I + J)^2, g_lu = -I J' / (I + J)^2.
                let g_ll =
                    -push * (ddj / (total * total) - 2.0 * dj * dj / (total * total * total));
                let g_lu = -inertia * dj / (total * total);
                let g_l = -push * dj / (total * total);
                let g_u = -jl / total;
                let mut hessian = [[0.0; 4]; 4];
                hessian[1][1] = g_ll;
                hessian[1][2] = g_lu;
                hessian[2][1] = g_lu;
                RateJet {
                    value: (robot.momentum - jl * u1) / total,
                    gradient: [0.0, g_l, g_u, 0.0],
                    hessian,
                }
            }
            Self::Built(map) => map.rate_jet(psi, l, u1, u2),
        }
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
