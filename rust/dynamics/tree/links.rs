//! Each link's share of a measured angular momentum, as a function of the links' masses (SPEC, "Any planar
//! tree"): what identifies a model's masses from a flight, since the true momentum stays constant while a
//! model's estimate of it, `J(r) theta' + a(r) . u`, swings with the joints wherever a mass is off.
//!
//! With link `i`'s mass scaled by `s_i` and its inertia by `sigma_i`, the momentum about the centre of mass
//! `c` at one instant is, in the base's frame (`p_i` link `i`'s centre, `p_i'` its velocity there, `omega_i`
//! its absolute rate),
//!
//! ```text
//! L(s, sigma) = sum_i (sigma_i I_i omega_i + s_i B_i) - (theta' |P(s)|^2 + P(s) x V(s)) / M(s)
//! B_i = m_i theta' |p_i|^2 + m_i p_i x p_i',   P(s) = sum_i s_i m_i p_i,
//! V(s) = sum_i s_i m_i p_i',   M(s) = sum_i s_i m_i
//! ```
//!
//! (`sum_i m_i (p_i - c) x (p_i' + theta' (p_i - c)^perp)` expanded about the base's origin): the features
//! `I_i omega_i`, `B_i`, `m_i p_i`, `m_i p_i'` are fixed by one measurement, so `L` and its gradient cost
//! `O(links)`.

use super::{JointKind, Link, PlanarTree, Pose};
use crate::error::Result;

/// One instant's features of the momentum ([module docs](self)), per link, at the tree's own masses.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkMomenta {
    /// `I_i omega_i`.
    spin: Vec<f64>,
    /// `B_i`.
    orbit: Vec<f64>,
    /// `m_i p_i`.
    moment: Vec<[f64; 2]>,
    /// `m_i p_i'`.
    motion: Vec<[f64; 2]>,
    /// `m_i`.
    masses: Vec<f64>,
    /// `theta'`.
    theta_rate: f64,
}

fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

impl LinkMomenta {
    /// The momentum with each link's mass and inertia scaled by `scales`: the links' mass scales `s` (the
    /// base first), then their inertia scales `sigma`.
    pub fn momentum(&self, scales: &[f64]) -> f64 {
        self.momentum_into(scales, &mut vec![0.0; scales.len()])
    }

    /// `L(s, sigma)` and its gradient in `(s, sigma)`, exact.
    pub fn momentum_gradient(&self, scales: &[f64]) -> (f64, Vec<f64>) {
        let mut gradient = vec![0.0; scales.len()];
        (self.momentum_into(scales, &mut gradient), gradient)
    }

    /// `L(s, sigma)`, with its gradient in `(s, sigma)` written into `gradient`: the fit's pass over its
    /// ticks, which allocates nothing.
    pub fn momentum_into(&self, scales: &[f64], gradient: &mut [f64]) -> f64 {
        let (scales, inertias) = scales.split_at(self.spin.len());
        let sum = |v: &[[f64; 2]]| {
            v.iter().zip(scales).fold([0.0, 0.0], |acc, (x, s)| {
                [acc[0] + s * x[0], acc[1] + s * x[1]]
            })
        };
        let (p, v) = (sum(&self.moment), sum(&self.motion));
        let mass: f64 = self.masses.iter().zip(scales).map(|(m, s)| m * s).sum();
        let w = self.theta_rate;
        let quadratic = w * (p[0] * p[0] + p[1] * p[1]) + cross(p, v);
        let own: f64 = (self.orbit.iter().zip(scales))
            .chain(self.spin.iter().zip(inertias))
            .map(|(a, s)| a * s)
            .sum();
        let (by_mass, by_inertia) = gradient.split_at_mut(self.spin.len());
        for (i, slot) in by_mass.iter_mut().enumerate() {
            let (pi, vi) = (self.moment[i], self.motion[i]);
            let d = 2.0 * w * (p[0] * pi[0] + p[1] * pi[1]) + cross(pi, v) + cross(p, vi);
            *slot = self.orbit[i] - d / mass + quadratic * self.masses[i] / (mass * mass);
        }
        by_inertia.copy_from_slice(&self.spin);
        own - quadratic / mass
    }
}

impl PlanarTree {
    /// The features of the momentum at joint positions `r` and rates `u` with the body turning at
    /// `theta_rate`, for a tree whose base's mass is finite (`None` for an infinitely heavy base, whose
    /// momentum no mass of the others changes the frame of).
    pub fn link_momenta(&self, r: &[f64], u: &[f64], theta_rate: f64) -> Option<LinkMomenta> {
        if !self.links[0].mass.is_finite() {
            return None;
        }
        let k = self.joints.len();
        let mut poses: Vec<Pose<f64>> = vec![Pose::identity()];
        // Each joint's anchor (a hinge) or direction (a slide) where the joints above put it.
        let mut moved = Vec::with_capacity(k);
        for (j, joint) in self.joints.iter().enumerate() {
            let above = poses[joint.parent.map_or(0, |p| p + 1)].clone();
            let own = match joint.kind {
                JointKind::Hinge { anchor, sign } => {
                    let angle = r[j] * sign;
                    let (sin, cos) = angle.sin_cos();
                    let turn = Pose {
                        cos,
                        sin,
                        angle,
                        shift: [0.0, 0.0],
                    };
                    let [ta, tb] = turn.turn(anchor);
                    moved.push(above.apply(anchor));
                    Pose {
                        shift: [anchor[0] - ta, anchor[1] - tb],
                        ..turn
                    }
                }
                JointKind::Slide { direction } => {
                    moved.push(above.turn(direction));
                    Pose {
                        shift: [r[j] * direction[0], r[j] * direction[1]],
                        ..Pose::identity()
                    }
                }
            };
            poses.push(above.then(&own));
        }
        let mut features = LinkMomenta {
            spin: Vec::with_capacity(k + 1),
            orbit: Vec::with_capacity(k + 1),
            moment: Vec::with_capacity(k + 1),
            motion: Vec::with_capacity(k + 1),
            masses: self.links.iter().map(|l| l.mass).collect(),
            theta_rate,
        };
        for (i, (link, pose)) in self.links.iter().zip(&poses).enumerate() {
            let p = pose.apply(link.centre);
            let (mut velocity, mut omega) = ([0.0, 0.0], theta_rate);
            for j in (0..k).filter(|&j| self.on_path[i][j]) {
                let dp = match self.joints[j].kind {
                    JointKind::Hinge { sign, .. } => {
                        omega += sign * u[j];
                        [-(p[1] - moved[j][1]) * sign, (p[0] - moved[j][0]) * sign]
                    }
                    JointKind::Slide { .. } => moved[j],
                };
                velocity = [velocity[0] + dp[0] * u[j], velocity[1] + dp[1] * u[j]];
            }
            let m = link.mass;
            features.spin.push(link.inertia * omega);
            features
                .orbit
                .push(m * theta_rate * (p[0] * p[0] + p[1] * p[1]) + m * cross(p, velocity));
            features.moment.push([m * p[0], m * p[1]]);
            features.motion.push([m * velocity[0], m * velocity[1]]);
        }
        Some(features)
    }

    /// The links, the base first.
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// This tree with link `i`'s mass scaled by `scales[i]` and its inertia by `scales[links + i]` (the base
    /// first; each `> 0`).
    pub fn scaled(&self, scales: &[f64]) -> Result<Self> {
        let (masses, inertias) = scales.split_at(self.links.len());
        let links = self
            .links
            .iter()
            .zip(masses.iter().zip(inertias))
            .map(|(link, (s, sigma))| Link {
                mass: link.mass * s,
                inertia: link.inertia * sigma,
                centre: link.centre,
            })
            .collect();
        Self::new(self.joints.clone(), links)
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::mixed_tree;

    #[test]
    fn the_features_give_the_maps_momentum_at_any_masses() {
        let tree = mixed_tree(7.0);
        let (r, u, w) = (
            [0.13, -0.6, 0.21, 1.1, -0.4],
            [0.2, -1.0, 0.5, 0.3, 2.0],
            -0.4,
        );
        let features = tree.link_momenta(&r, &u, w).expect("a finite base");
        let scales = [
            1.0, 0.9, 1.2, 1.05, 0.8, 1.1, 0.95, 1.1, 0.9, 1.3, 1.0, 0.85,
        ];
        let scaled = tree.scaled(&scales).expect("a tree");
        let (inertia, coupling) = scaled.momentum_map(&r);
        let map = inertia * w + coupling.iter().zip(&u).map(|(a, v)| a * v).sum::<f64>();
        let (momentum, gradient) = features.momentum_gradient(&scales);
        assert!(
            (momentum - map).abs() <= 1e-12 * map.abs().max(1.0),
            "{momentum} vs {map}"
        );
        // The gradient against central differences of the scaled trees' own maps.
        for i in 0..scales.len() {
            let at = |h: f64| {
                let mut s = scales;
                s[i] += h;
                let (j, a) = tree.scaled(&s).expect("a tree").momentum_map(&r);
                j * w + a.iter().zip(&u).map(|(a, v)| a * v).sum::<f64>()
            };
            let numeric = (at(1e-6) - at(-1e-6)) / 2e-6;
            assert!(
                (gradient[i] - numeric).abs() <= 1e-7,
                "{i}: {} vs {numeric}",
                gradient[i]
            );
        }
        assert!(mixed_tree(f64::INFINITY).link_momenta(&r, &u, w).is_none());
    }
}
