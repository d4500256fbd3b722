//! The robot as it is built (beyond the paper; SPEC "The robot as built"): a base of finite mass, the hip at a
//! point of the base, a thigh with its own mass and inertia, and a foot with its own inertia.
//!
//! With zero linear momentum, the angular momentum about the system's centre of mass is, in the base's frame,
//! `L = J(psi, l) theta' + a(psi, l) u1 + b(psi, l) u2`, so
//!
//! ```text
//! theta' = g(psi, l, u1, u2) = (L0 - a u1 - b u2) / J
//! J = I_0 + I_1 + I_2 + sum_i m_i |r_i - r_c|^2
//! a = I_1 + I_2 + sum_i m_i (r_i - r_c) x d(r_i - r_c)/dpsi
//! b =             sum_i m_i (r_i - r_c) x d(r_i - r_c)/dl
//! ```
//!
//! In the base's frame, with `e = (cos psi, sin psi)` the leg's axis and `f = (-sin psi, cos psi)` across it,
//! the base's centre of mass is the origin, the thigh's is `r_1 = h + c_a e + c_c f` and the foot's
//! `r_2 = h + (d + l) e`. Writing `S = m_1 r_1 + m_2 r_2` and `kappa = 1 / (M + m_1 + m_2)` (zero for an
//! infinitely heavy base), `sum_i m_i |r_i - r_c|^2 = sum_i m_i |r_i|^2 - kappa |S|^2` and the same for the
//! cross products, and with `p = h . e`, `q = h . f` each of `J`, `a`, `b` is a [`Form`]: a quadratic in
//! `alpha = d + l` plus `p` and `q` times linear ones. Its partial derivatives are exact in closed form, and
//! so are `g`'s, which the polish needs to second order.

use crate::error::{finite, number, HoprsError, Result};

/// How the robot's mass is distributed beyond the paper's point foot on an infinitely heavy body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Links {
    /// The base's mass `M` in kg; `f64::INFINITY` is the paper's infinitely heavy body.
    pub body_mass: f64,
    /// The hip relative to the base's centre of mass in the base's frame, `(along, across)` the leg's axis at
    /// `psi = 0`, in m.
    pub hip: [f64; 2],
    /// The thigh's mass `m_1` in kg.
    pub thigh_mass: f64,
    /// The thigh's inertia `I_1` about its own centre of mass in kg m^2.
    pub thigh_inertia: f64,
    /// The thigh's centre of mass relative to the hip in the thigh's frame, `(along, across)` its axis, in m.
    pub thigh_com: [f64; 2],
    /// The foot's inertia `I_2` about its own centre of mass in kg m^2.
    pub foot_inertia: f64,
}

impl Default for Links {
    /// The paper's robot: an infinitely heavy body, the hip at its centre of mass, no thigh, a point foot.
    fn default() -> Self {
        Self::PAPER
    }
}

/// Largest magnitude accepted for a length of the robot, in m.
const LONGEST: f64 = 1e3;

impl Links {
    /// The paper's robot (Eq. 3).
    pub const PAPER: Self = Self {
        body_mass: f64::INFINITY,
        hip: [0.0, 0.0],
        thigh_mass: 0.0,
        thigh_inertia: 0.0,
        thigh_com: [0.0, 0.0],
        foot_inertia: 0.0,
    };

    /// Refuses a mass or inertia that is negative or not a number, a body mass that is not positive, and a
    /// length that is not finite.
    pub fn validate(&self) -> Result<()> {
        if self.body_mass.is_nan() || self.body_mass <= 0.0 {
            return Err(HoprsError::invalid(
                "Robot.body_mass",
                "None (infinitely heavy) or a float > 0",
                number(self.body_mass),
            ));
        }
        for (name, value) in [
            ("thigh_mass", self.thigh_mass),
            ("thigh_inertia", self.thigh_inertia),
            ("foot_inertia", self.foot_inertia),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(HoprsError::invalid(
                    &format!("Robot.{name}"),
                    "a finite float >= 0",
                    number(value),
                ));
            }
        }
        for (name, pair) in [("hip", self.hip), ("thigh_com", self.thigh_com)] {
            for (k, value) in pair.into_iter().enumerate() {
                finite(&format!("Robot.{name}[{k}]"), value)?;
                if value.abs() > LONGEST {
                    return Err(HoprsError::invalid(
                        &format!("Robot.{name}[{k}]"),
                        &format!("in [-{LONGEST}, {LONGEST}] m"),
                        number(value),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The mass of a point foot that gives the same motion under Eq. 3 when the rest is the paper's, up to a
    /// finite body mass: the reduced mass `m M / (m + M)` (SPEC "The robot as built"), or `m` itself for an
    /// infinitely heavy body. `None` where the thigh, the foot's inertia or the hip's offset count.
    pub fn point_foot_mass(&self, leg_mass: f64) -> Option<f64> {
        let point = Self {
            body_mass: self.body_mass,
            ..Self::PAPER
        };
        // The thigh's centre of mass is irrelevant without its mass.
        let this = Self {
            thigh_com: [0.0, 0.0],
            ..*self
        };
        (this == point).then(|| {
            if self.body_mass.is_finite() {
                leg_mass * self.body_mass / (leg_mass + self.body_mass)
            } else {
                leg_mass
            }
        })
    }
}

/// `c0 + c_a alpha + c_aa alpha^2 + (c_p + c_pa alpha) p + (c_q + c_qa alpha) q`, with `alpha = d + l`,
/// `p = h . e(psi)`, `q = h . f(psi)`: the shape of each of `J`, `a` and `b`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Form {
    c0: f64,
    ca: f64,
    caa: f64,
    cp: f64,
    cpa: f64,
    cq: f64,
    cqa: f64,
}

/// A function of `(psi, l)` with its first and second partial derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Jet {
    value: f64,
    psi: f64,
    l: f64,
    psi_psi: f64,
    psi_l: f64,
    l_l: f64,
}

impl Form {
    fn value(&self, alpha: f64, p: f64, q: f64) -> f64 {
        self.c0
            + (self.ca + self.caa * alpha) * alpha
            + (self.cp + self.cpa * alpha) * p
            + (self.cq + self.cqa * alpha) * q
    }

    /// The form and its derivatives; `dp/dpsi = q`, `dq/dpsi = -p`, `dalpha/dl = 1`.
    fn jet(&self, alpha: f64, p: f64, q: f64) -> Jet {
        let (sp, sq) = (self.cp + self.cpa * alpha, self.cq + self.cqa * alpha);
        Jet {
            value: self.value(alpha, p, q),
            psi: sp * q - sq * p,
            l: self.ca + 2.0 * self.caa * alpha + self.cpa * p + self.cqa * q,
            psi_psi: -sp * p - sq * q,
            psi_l: self.cpa * q - self.cqa * p,
            l_l: 2.0 * self.caa,
        }
    }
}

/// The body rate `g` and its exact derivatives in `x = (psi, l, u1, u2)` at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateJet {
    /// `g`.
    pub value: f64,
    /// `dg/dx`.
    pub gradient: [f64; 4],
    /// `d^2 g / dx^2` (`g_{u u} = 0`).
    pub hessian: [[f64; 4]; 4],
}

/// The momentum map of a robot, `theta' = (L0 - a u1 - b u2) / J`, ready to evaluate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MomentumMap {
    j: Form,
    a: Form,
    b: Form,
    upper_leg: f64,
    hip: [f64; 2],
    momentum: f64,
    /// False where `J`, `a`, `b` do not depend on `psi` (the hip at the base's centre of mass).
    turns: bool,
}

impl MomentumMap {
    /// The map of a robot with body inertia `I_0`, foot mass `m_2`, upper leg `d`, momentum `L0` and `links`.
    pub fn new(
        body_inertia: f64,
        leg_mass: f64,
        upper_leg: f64,
        momentum: f64,
        links: &Links,
    ) -> Self {
        let (m1, m2) = (links.thigh_mass, leg_mass);
        let [ca, cc] = links.thigh_com;
        let [h1, h2] = links.hip;
        let hh = h1 * h1 + h2 * h2;
        let m12 = m1 + m2;
        let kappa = if links.body_mass.is_finite() {
            1.0 / (links.body_mass + m12)
        } else {
            0.0
        };
        // S = m12 h + A e + B f with A = m1 c_a + m2 alpha, B = m1 c_c.
        let (a0, bb) = (m1 * ca, m1 * cc);
        let rotor = links.thigh_inertia + links.foot_inertia;
        let j = Form {
            c0: body_inertia + rotor + m1 * (hh + ca * ca + cc * cc) + m2 * hh
                - kappa * (m12 * m12 * hh + a0 * a0 + bb * bb),
            ca: -2.0 * kappa * a0 * m2,
            caa: m2 - kappa * m2 * m2,
            cp: 2.0 * (m1 * ca - kappa * m12 * a0),
            cpa: 2.0 * (m2 - kappa * m12 * m2),
            cq: 2.0 * (m1 * cc - kappa * m12 * bb),
            cqa: 0.0,
        };
        let a = Form {
            c0: rotor + m1 * (ca * ca + cc * cc) - kappa * (a0 * a0 + bb * bb),
            ca: -2.0 * kappa * a0 * m2,
            caa: m2 - kappa * m2 * m2,
            cp: m1 * ca - kappa * m12 * a0,
            cpa: m2 - kappa * m12 * m2,
            cq: m1 * cc - kappa * m12 * bb,
            cqa: 0.0,
        };
        let b = Form {
            c0: kappa * m2 * bb,
            cq: -m2 + kappa * m2 * m12,
            ..Form::default()
        };
        Self {
            j,
            a,
            b,
            upper_leg,
            hip: links.hip,
            momentum,
            turns: hh > 0.0,
        }
    }

    /// `(alpha, p, q)` at `(psi, l)`.
    #[inline]
    fn coordinates(&self, psi: f64, l: f64) -> (f64, f64, f64) {
        let alpha = l + self.upper_leg;
        if !self.turns {
            return (alpha, 0.0, 0.0);
        }
        let (s, c) = psi.sin_cos();
        let [h1, h2] = self.hip;
        (alpha, h1 * c + h2 * s, h2 * c - h1 * s)
    }

    /// `J`, `a`, `b` at `(psi, l)`.
    #[inline]
    pub fn coefficients(&self, psi: f64, l: f64) -> (f64, f64, f64) {
        let (alpha, p, q) = self.coordinates(psi, l);
        (
            self.j.value(alpha, p, q),
            self.a.value(alpha, p, q),
            self.b.value(alpha, p, q),
        )
    }

    /// `theta' = (L0 - a u1 - b u2) / J`.
    #[inline]
    pub fn rate(&self, psi: f64, l: f64, u1: f64, u2: f64) -> f64 {
        let (j, a, b) = self.coefficients(psi, l);
        (self.momentum - a * u1 - b * u2) / j
    }

    /// `g` with its exact gradient and Hessian in `(psi, l, u1, u2)`.
    pub fn rate_jet(&self, psi: f64, l: f64, u1: f64, u2: f64) -> RateJet {
        let (alpha, p, q) = self.coordinates(psi, l);
        let (j, a, b) = (
            self.j.jet(alpha, p, q),
            self.a.jet(alpha, p, q),
            self.b.jet(alpha, p, q),
        );
        // N = L0 - a u1 - b u2 and its derivatives in (psi, l, u1, u2); J does not depend on u.
        let n = self.momentum - a.value * u1 - b.value * u2;
        let dn = [
            -a.psi * u1 - b.psi * u2,
            -a.l * u1 - b.l * u2,
            -a.value,
            -b.value,
        ];
        let dj = [j.psi, j.l, 0.0, 0.0];
        let mut ddn = [[0.0; 4]; 4];
        ddn[0][0] = -a.psi_psi * u1 - b.psi_psi * u2;
        ddn[0][1] = -a.psi_l * u1 - b.psi_l * u2;
        ddn[1][1] = -a.l_l * u1 - b.l_l * u2;
        ddn[0][2] = -a.psi;
        ddn[0][3] = -b.psi;
        ddn[1][2] = -a.l;
        ddn[1][3] = -b.l;
        let mut ddj = [[0.0; 4]; 4];
        ddj[0][0] = j.psi_psi;
        ddj[0][1] = j.psi_l;
        ddj[1][1] = j.l_l;
        for r in 0..4 {
            for c in 0..r {
                ddn[r][c] = ddn[c][r];
                ddj[r][c] = ddj[c][r];
            }
        }
        let inv = 1.0 / j.value;
        let value = n * inv;
        // g = N / J: g_x = (N_x - g J_x) / J; g_xy = (N_xy - g_x J_y - g_y J_x - g J_xy) / J.
        let gradient: [f64; 4] = std::array::from_fn(|k| (dn[k] - value * dj[k]) * inv);
        let hessian = std::array::from_fn(|r| {
            std::array::from_fn(|c| {
                (ddn[r][c] - gradient[r] * dj[c] - gradient[c] * dj[r] - value * ddj[r][c]) * inv
            })
        });
        RateJet {
            value,
            gradient,
            hessian,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A robot with every part of the model at work.
    fn built() -> (MomentumMap, Links) {
        let links = Links {
            body_mass: 20.0,
            hip: [0.12, -0.05],
            thigh_mass: 3.0,
            thigh_inertia: 0.04,
            thigh_com: [0.2, 0.03],
            foot_inertia: 0.01,
        };
        (MomentumMap::new(16.66, 10.0, 0.5, 0.3, &links), links)
    }

    /// The angular momentum about the system's centre of mass straight from the definition, by differences of
    /// the centres of mass' positions.
    fn momentum_by_definition(links: &Links, psi: f64, l: f64, rates: [f64; 3]) -> f64 {
        let [theta_rate, u1, u2] = rates;
        let (m0, m1, m2) = (links.body_mass, links.thigh_mass, 10.0);
        let centres = |psi: f64, l: f64| {
            let (s, c) = psi.sin_cos();
            let (e, f) = ([c, s], [-s, c]);
            let [h1, h2] = links.hip;
            let [ca, cc] = links.thigh_com;
            let r1 = [h1 + ca * e[0] + cc * f[0], h2 + ca * e[1] + cc * f[1]];
            let r2 = [h1 + (0.5 + l) * e[0], h2 + (0.5 + l) * e[1]];
            let total = m0 + m1 + m2;
            let rc = [
                (m1 * r1[0] + m2 * r2[0]) / total,
                (m1 * r1[1] + m2 * r2[1]) / total,
            ];
            [
                [-rc[0], -rc[1]],
                [r1[0] - rc[0], r1[1] - rc[1]],
                [r2[0] - rc[0], r2[1] - rc[1]],
            ]
        };
        let h = 1e-6;
        let now = centres(psi, l);
        let ahead = centres(psi + h * u1, l + h * u2);
        let behind = centres(psi - h * u1, l - h * u2);
        let mut total =
            16.66 * theta_rate + (links.thigh_inertia + links.foot_inertia) * (theta_rate + u1);
        for (i, m) in [m0, m1, m2].into_iter().enumerate() {
            let r = now[i];
            // Relative velocity in the base's frame, then the base's rotation theta' k x r.
            let v = [
                (ahead[i][0] - behind[i][0]) / (2.0 * h) - theta_rate * r[1],
                (ahead[i][1] - behind[i][1]) / (2.0 * h) + theta_rate * r[0],
            ];
            total += m * (r[0] * v[1] - r[1] * v[0]);
        }
        total
    }

    #[test]
    fn rate_conserves_the_momentum_about_the_centre_of_mass() {
        let (map, links) = built();
        for (psi, l, u1, u2) in [
            (0.3, 0.1, 0.7, -0.2),
            (-1.2, 0.4, -0.3, 0.5),
            (2.5, 0.0, 1.1, 0.9),
        ] {
            let rate = map.rate(psi, l, u1, u2);
            let momentum = momentum_by_definition(&links, psi, l, [rate, u1, u2]);
            assert!((momentum - 0.3).abs() < 1e-8, "{momentum}");
        }
    }

    #[test]
    fn jet_matches_differences() {
        let (map, _) = built();
        let x = [0.4, 0.2, -0.6, 0.35];
        let g = |x: [f64; 4]| map.rate(x[0], x[1], x[2], x[3]);
        let jet = map.rate_jet(x[0], x[1], x[2], x[3]);
        assert!((jet.value - g(x)).abs() < 1e-15);
        let h = 1e-5;
        for r in 0..4 {
            let shifted = |dx: f64| {
                let mut y = x;
                y[r] += dx;
                y
            };
            let fd = (g(shifted(h)) - g(shifted(-h))) / (2.0 * h);
            assert!(
                (fd - jet.gradient[r]).abs() < 1e-9,
                "g_{r}: {fd} vs {}",
                jet.gradient[r]
            );
            let (up, down) = (shifted(h), shifted(-h));
            let (ju, jd) = (
                map.rate_jet(up[0], up[1], up[2], up[3]),
                map.rate_jet(down[0], down[1], down[2], down[3]),
            );
            for c in 0..4 {
                let fd = (ju.gradient[c] - jd.gradient[c]) / (2.0 * h);
                assert!(
                    (fd - jet.hessian[r][c]).abs() < 1e-8,
                    "g_{r}{c}: {fd} vs {}",
                    jet.hessian[r][c]
                );
            }
        }
    }

    #[test]
    fn a_point_foot_on_a_finite_body_is_eq3_with_the_reduced_mass() {
        let links = Links {
            body_mass: 20.0,
            ..Links::PAPER
        };
        let map = MomentumMap::new(16.66, 10.0, 0.5, 0.0, &links);
        let reduced = links.point_foot_mass(10.0).unwrap();
        assert!((reduced - 200.0 / 30.0).abs() < 1e-15);
        let paper = MomentumMap::new(16.66, reduced, 0.5, 0.0, &Links::PAPER);
        for (psi, l, u1, u2) in [(0.3, 0.1, 0.7, -0.2), (-1.2, 0.4, -0.3, 0.5)] {
            let (a, b) = (map.rate(psi, l, u1, u2), paper.rate(psi, l, u1, u2));
            assert!((a - b).abs() < 1e-15 * a.abs().max(1.0), "{a} vs {b}");
            // Eq. 3 itself: -m r^2 u1 / (I + m r^2).
            let j = reduced * (l + 0.5) * (l + 0.5);
            assert!((b + j * u1 / (16.66 + j)).abs() < 1e-15);
        }
        assert!(built().1.point_foot_mass(10.0).is_none());
    }

    #[test]
    fn a_huge_body_is_the_paper_model() {
        let links = Links {
            body_mass: 1e12,
            ..Links::PAPER
        };
        let heavy = MomentumMap::new(16.66, 10.0, 0.5, 0.0, &links);
        let paper = MomentumMap::new(16.66, 10.0, 0.5, 0.0, &Links::PAPER);
        let (a, b) = (
            heavy.rate(0.2, 0.3, 0.5, 0.1),
            paper.rate(0.2, 0.3, 0.5, 0.1),
        );
        assert!((a - b).abs() < 1e-11 * b.abs(), "{a} vs {b}");
    }

    #[test]
    fn the_map_depends_on_psi_only_through_the_hip() {
        let links = Links {
            hip: [0.0, 0.0],
            ..built().1
        };
        let map = MomentumMap::new(16.66, 10.0, 0.5, 0.0, &links);
        let a = map.coefficients(0.1, 0.2);
        let b = map.coefficients(1.7, 0.2);
        assert!(
            (a.0 - b.0).abs() < 1e-14 && (a.1 - b.1).abs() < 1e-14 && (a.2 - b.2).abs() < 1e-14
        );
        let (_, turned) = built();
        let map = MomentumMap::new(16.66, 10.0, 0.5, 0.0, &turned);
        assert!((map.coefficients(0.1, 0.2).0 - map.coefficients(1.7, 0.2).0).abs() > 1e-3);
    }

    #[test]
    fn refuses_bad_links() {
        let bad = |links: Links| links.validate().unwrap_err().to_string();
        assert!(bad(Links {
            body_mass: 0.0,
            ..Links::PAPER
        })
        .contains("Robot.body_mass"));
        assert!(bad(Links {
            thigh_mass: -1.0,
            ..Links::PAPER
        })
        .contains("Robot.thigh_mass"));
        assert!(bad(Links {
            foot_inertia: f64::NAN,
            ..Links::PAPER
        })
        .contains("Robot.foot_inertia"));
        assert!(bad(Links {
            hip: [0.0, f64::INFINITY],
            ..Links::PAPER
        })
        .contains("Robot.hip[1]"));
        assert!(Links::PAPER.validate().is_ok());
    }
}
