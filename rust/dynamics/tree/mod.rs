//! Any planar tree of rigid bodies (beyond the paper; SPEC "Any planar tree"): a base and `k` actuated joints,
//! each a hinge about the plane's normal or a slide along a direction in the plane, each carrying the link
//! below it.
//!
//! With zero linear momentum the angular momentum about the centre of mass is
//!
//! ```text
//! L = J(r) theta' + sum_j a_j(r) r_j'
//! J   = sum_i (I_i + m_i |p_i - c|^2)
//! a_j = sum_i (I_i dphi_i/dr_j + m_i (p_i - c) x dp_i/dr_j)
//! theta' = g(r, u) = (L0 - a(r) . u) / J(r),   u = r'
//! ```
//!
//! in the base's frame, `p_i` and `phi_i` link `i`'s centre of mass and angle, `c` the centre of mass of all
//! (the `dc/dr_j` terms cancel since `sum_i m_i (p_i - c) = 0`). The tree is given at its reference
//! configuration (`r = 0`, the base's frame the plane's), and each joint moves what it carries by a rigid motion
//! of the plane written in those reference coordinates: a hinge turns by `s_j r_j` about its anchor `w_j`, a
//! slide shifts by `r_j d_j`. A link's pose is the composition of its path's motions from the base down (the
//! product of exponentials), so `dp_i/dr_j = s_j (p_i - w_j(r))^perp` for a hinge `j` on `i`'s path, with
//! `w_j(r)` the anchor where the joints above put it, and `R(phi_j's parent) d_j` for a slide. The map
//! (`map`) and its derivatives (`closed`) are computed in closed form in a lane type (`lanes`: one
//! evaluation, or a step's four RK4 stages side by side), through buffers sized once (the public entry points
//! and their [`TreeWorkspace`] in `workspace`); the same map written once generic in the number type and
//! evaluated with second-order dual numbers (`num-dual`) is the reference they are checked against.

mod closed;
pub mod flight;
mod lanes;
mod links;
mod map;
mod workspace;

pub use links::LinkMomenta;
pub use workspace::TreeWorkspace;

use nalgebra::{DMatrix, DVector, Dyn};
use num_dual::{hessian, Dual2Vec, DualNum};

use crate::error::{number, HoprsError, Result};

/// How a joint moves the link it carries, in the tree's reference coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointKind {
    /// A turn by `sign * r` about `anchor`; `sign` is `+1` for a hinge about the plane's normal, `-1` against.
    Hinge {
        /// The axis's point in the plane.
        anchor: [f64; 2],
        /// `+1` or `-1`.
        sign: f64,
    },
    /// A shift by `r * direction`, a unit vector of the plane.
    Slide {
        /// The unit direction.
        direction: [f64; 2],
    },
}

/// A joint: what it moves, and which joint carries it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TreeJoint {
    /// The joint above (its index, smaller than this joint's), or `None` where the base carries it.
    pub parent: Option<usize>,
    /// How it moves.
    pub kind: JointKind,
}

/// A rigid link at the reference configuration: its mass, its inertia about the plane's normal through its
/// centre of mass, and that centre of mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// In kg; the base's may be `f64::INFINITY` (the paper's infinitely heavy body).
    pub mass: f64,
    /// In kg m^2.
    pub inertia: f64,
    /// In m, in the plane.
    pub centre: [f64; 2],
}

/// A planar tree: the base (link 0) and link `j + 1` carried by joint `j`.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanarTree {
    joints: Vec<TreeJoint>,
    links: Vec<Link>,
    /// `on_path[i][j]`: joint `j` moves link `i`.
    on_path: Vec<Vec<bool>>,
    /// The joints that move each link, from the base down (so in increasing order), link after link: the
    /// pairs `(link, joint on its path)` that the closed form's per-pair terms follow.
    path_joints: Vec<usize>,
    /// `path_starts[i]..path_starts[i + 1]`: link `i`'s run of `path_joints` (`k + 2` entries).
    path_starts: Vec<usize>,
    /// Per joint, the link that carries it (`0` the base, `p + 1` for joint `p`).
    parent_links: Vec<usize>,
    /// Per joint, `s_j` for a hinge and `0` for a slide: how fast what it carries turns per unit of its rate.
    spins: Vec<f64>,
    /// Per joint, `s_j` times the inertias of the links it carries (`0` for a slide): `a_j`'s constant part.
    spin_inertias: Vec<f64>,
    /// `sum_i I_i`: `J`'s constant part.
    total_inertia: f64,
    /// Per link, its weight in the sums over `m_i q_i` (zero for an infinitely heavy base, whose `q` is zero).
    weights: Vec<f64>,
    /// `1 / sum_i m_i`, or zero with an infinitely heavy base (whose centre of mass stays put: every term of
    /// `c`'s derivatives is scaled by it).
    inverse_mass: f64,
}

/// Most joints of a tree: far beyond a robot's, and small enough that a Hessian of `2k x 2k` is cheap.
pub const MAX_JOINTS: usize = 64;

/// A planar rigid motion `x -> R(angle) x + shift`, with `R`'s cosine and sine kept.
#[derive(Debug, Clone)]
struct Pose<T> {
    cos: T,
    sin: T,
    angle: T,
    shift: [T; 2],
}

impl<T: DualNum<Primitive = f64>> Pose<T> {
    fn identity() -> Self {
        Self {
            cos: T::from(1.0),
            sin: T::from(0.0),
            angle: T::from(0.0),
            shift: [T::from(0.0), T::from(0.0)],
        }
    }

    /// `R(angle) v`.
    fn turn(&self, v: [T; 2]) -> [T; 2] {
        let [x, y] = v;
        [
            self.cos.clone() * x.clone() - self.sin.clone() * y.clone(),
            self.sin.clone() * x + self.cos.clone() * y,
        ]
    }

    /// The motion applied to the point `x`.
    fn apply(&self, x: [T; 2]) -> [T; 2] {
        let [a, b] = self.turn(x);
        [a + self.shift[0].clone(), b + self.shift[1].clone()]
    }

    /// `self` after `inner`: `x -> self(inner(x))`.
    fn then(&self, inner: &Self) -> Self {
        Self {
            cos: self.cos.clone() * inner.cos.clone() - self.sin.clone() * inner.sin.clone(),
            sin: self.sin.clone() * inner.cos.clone() + self.cos.clone() * inner.sin.clone(),
            angle: self.angle.clone() + inner.angle.clone(),
            shift: self.apply(inner.shift.clone()),
        }
    }
}

fn constant<T: DualNum<Primitive = f64>>(v: [f64; 2]) -> [T; 2] {
    [T::from(v[0]), T::from(v[1])]
}

fn cross<T: DualNum<Primitive = f64>>(a: &[T; 2], b: &[T; 2]) -> T {
    a[0].clone() * b[1].clone() - a[1].clone() * b[0].clone()
}

impl PlanarTree {
    /// The tree of `joints` and `links` (`links[0]` the base, `links[j + 1]` carried by `joints[j]`), checked:
    /// a joint's parent comes before it; masses and inertias are finite and `>= 0` (the base's mass `> 0`, or
    /// infinite); a hinge's sign is `+-1`; a slide's direction is a unit vector; the inertias sum to more than
    /// zero (so that `J(r) > 0` everywhere).
    pub fn new(joints: Vec<TreeJoint>, links: Vec<Link>) -> Result<Self> {
        let k = joints.len();
        if !(1..=MAX_JOINTS).contains(&k) {
            return Err(HoprsError::invalid(
                "PlanarTree.joints",
                &format!("between 1 and {MAX_JOINTS} joints"),
                k,
            ));
        }
        if links.len() != k + 1 {
            return Err(HoprsError::Shape {
                field: "PlanarTree.masses".into(),
                expected: k + 1,
                got: links.len(),
            });
        }
        for (j, joint) in joints.iter().enumerate() {
            validate_joint(j, joint)?;
        }
        for (i, link) in links.iter().enumerate() {
            validate_link(i, link)?;
        }
        // J = sum_i (I_i + m_i |p_i - c|^2) is then positive at every r, and the body's rate finite.
        if links.iter().map(|l| l.inertia).sum::<f64>() <= 0.0 {
            return Err(HoprsError::invalid(
                "PlanarTree.inertias",
                "a tree that resists turning: a sum of the links' inertias > 0",
                0.0,
            ));
        }
        let mut on_path = vec![vec![false; k]; k + 1];
        for j in 0..k {
            let mut row = joints[j]
                .parent
                .map_or(vec![false; k], |p| on_path[p + 1].clone());
            row[j] = true;
            on_path[j + 1] = row;
        }
        let mut path_joints = Vec::new();
        let mut path_starts = vec![0];
        for row in &on_path {
            path_joints.extend((0..k).filter(|&j| row[j]));
            path_starts.push(path_joints.len());
        }
        let spins: Vec<f64> = joints
            .iter()
            .map(|joint| match joint.kind {
                JointKind::Hinge { sign, .. } => sign,
                JointKind::Slide { .. } => 0.0,
            })
            .collect();
        let spin_inertias = (0..k)
            .map(|j| {
                let carried: f64 = (0..=k)
                    .filter(|&i| on_path[i][j])
                    .map(|i| links[i].inertia)
                    .sum();
                spins[j] * carried
            })
            .collect();
        let weights: Vec<f64> = links
            .iter()
            .map(|l| if l.mass.is_finite() { l.mass } else { 0.0 })
            .collect();
        let inverse_mass = if links[0].mass.is_finite() {
            1.0 / weights.iter().sum::<f64>()
        } else {
            0.0
        };
        Ok(Self {
            parent_links: joints
                .iter()
                .map(|j| j.parent.map_or(0, |p| p + 1))
                .collect(),
            total_inertia: links.iter().map(|l| l.inertia).sum(),
            joints,
            links,
            on_path,
            path_joints,
            path_starts,
            spins,
            spin_inertias,
            weights,
            inverse_mass,
        })
    }

    /// The joints that move link `i`, from the base down, and where their run starts in `path_joints`.
    fn path(&self, i: usize) -> (usize, &[usize]) {
        let start = self.path_starts[i];
        (start, &self.path_joints[start..self.path_starts[i + 1]])
    }

    /// The number of joints `k`.
    pub fn joints(&self) -> usize {
        self.joints.len()
    }

    /// [`PlanarTree::momentum_derivatives`] by forward-mode second-order dual numbers through the generic map:
    /// the reference the closed form is checked against, at about a hundred times its cost.
    pub fn dual_momentum_derivatives(&self, r: &[f64]) -> MapDerivatives {
        let x = DVector::from_column_slice(r);
        let (value, gradient, hessian_j) = hessian(
            |v: DVector<Dual2Vec<f64, Dyn>>| self.map_in(v.as_slice()).0,
            &x,
        );
        let k = r.len();
        let mut a = Vec::with_capacity(k);
        let mut da = DMatrix::zeros(k, k);
        let mut d2a = Vec::with_capacity(k);
        for j in 0..k {
            let (aj, gj, hj) = hessian(
                |v: DVector<Dual2Vec<f64, Dyn>>| self.map_in(v.as_slice()).1[j].clone(),
                &x,
            );
            a.push(aj);
            da.set_row(j, &gj.transpose());
            d2a.push(hj);
        }
        MapDerivatives {
            inertia: value,
            inertia_gradient: gradient,
            inertia_hessian: hessian_j,
            coupling: DVector::from_vec(a),
            coupling_jacobian: da,
            coupling_hessians: d2a,
        }
    }

    /// [`PlanarTree::rate_jet`] by dual numbers (the reference of the closed form).
    pub fn dual_rate_jet(
        &self,
        r: &[f64],
        u: &[f64],
        momentum: f64,
    ) -> (f64, DVector<f64>, DMatrix<f64>) {
        let k = r.len();
        let x = DVector::from_iterator(2 * k, r.iter().chain(u).copied());
        hessian(
            |v: DVector<Dual2Vec<f64, Dyn>>| {
                let (inertia, coupling) = self.map_in(&v.as_slice()[..k]);
                let mut transfer = Dual2Vec::from(0.0);
                for (a, u) in coupling.into_iter().zip(&v.as_slice()[k..]) {
                    transfer += a * u.clone();
                }
                (Dual2Vec::from(momentum) - transfer) / inertia
            },
            &x,
        )
    }

    /// Checks `r` and `u` for the joints: `k` finite values each.
    pub fn check_state(&self, r: &[f64], u: &[f64]) -> Result<()> {
        self.check_positions(r)?;
        crate::error::finite_slice("u", u, self.joints())
    }

    /// Checks `r` for the joints: `k` finite values.
    pub fn check_positions(&self, r: &[f64]) -> Result<()> {
        crate::error::finite_slice("r", r, self.joints())
    }

    /// `J` and `a` at `r`, in any number type (`r.len()` must be `k`).
    fn map_in<T: DualNum<Primitive = f64>>(&self, r: &[T]) -> (T, Vec<T>) {
        let k = self.joints.len();
        // Poses of the links (index 0 the base), each joint's anchor or direction where the joints above put it.
        let mut poses: Vec<Pose<T>> = Vec::with_capacity(k + 1);
        poses.push(Pose::identity());
        let mut moved: Vec<[T; 2]> = Vec::with_capacity(k);
        for (j, joint) in self.joints.iter().enumerate() {
            let above = poses[joint.parent.map_or(0, |p| p + 1)].clone();
            let own = match joint.kind {
                JointKind::Hinge { anchor, sign } => {
                    let angle = r[j].clone() * sign;
                    let (sin, cos) = angle.sin_cos();
                    let turn = Pose {
                        cos,
                        sin,
                        angle,
                        shift: [T::from(0.0), T::from(0.0)],
                    };
                    let a = constant(anchor);
                    let [ta, tb] = turn.turn(a.clone());
                    moved.push(above.apply(a.clone()));
                    Pose {
                        shift: [a[0].clone() - ta, a[1].clone() - tb],
                        ..turn
                    }
                }
                JointKind::Slide { direction } => {
                    let d = constant(direction);
                    moved.push(above.turn(d.clone()));
                    Pose {
                        shift: [r[j].clone() * direction[0], r[j].clone() * direction[1]],
                        ..Pose::identity()
                    }
                }
            };
            poses.push(above.then(&own));
        }
        let centres: Vec<[T; 2]> = self
            .links
            .iter()
            .zip(&poses)
            .map(|(link, pose)| pose.apply(constant(link.centre)))
            .collect();
        let centre = self.centre_of_mass(&centres);
        let mut inertia = T::from(0.0);
        let mut coupling = vec![T::from(0.0); k];
        for (i, link) in self.links.iter().enumerate() {
            let m = if link.mass.is_finite() {
                link.mass
            } else {
                0.0
            };
            let arm = [
                centres[i][0].clone() - centre[0].clone(),
                centres[i][1].clone() - centre[1].clone(),
            ];
            inertia += T::from(link.inertia)
                + (arm[0].clone() * arm[0].clone() + arm[1].clone() * arm[1].clone()) * m;
            for j in (0..k).filter(|&j| self.on_path[i][j]) {
                let velocity = match self.joints[j].kind {
                    JointKind::Hinge { sign, .. } => {
                        coupling[j] += T::from(link.inertia * sign);
                        let w = &moved[j];
                        [
                            -(centres[i][1].clone() - w[1].clone()) * sign,
                            (centres[i][0].clone() - w[0].clone()) * sign,
                        ]
                    }
                    JointKind::Slide { .. } => moved[j].clone(),
                };
                coupling[j] += cross(&arm, &velocity) * m;
            }
        }
        (inertia, coupling)
    }

    /// `c`, the centre of mass of all links; an infinitely heavy base's own.
    fn centre_of_mass<T: DualNum<Primitive = f64>>(&self, centres: &[[T; 2]]) -> [T; 2] {
        if !self.links[0].mass.is_finite() {
            return centres[0].clone();
        }
        let total: f64 = self.links.iter().map(|l| l.mass).sum();
        let mut c = [T::from(0.0), T::from(0.0)];
        for (link, p) in self.links.iter().zip(centres) {
            c[0] += p[0].clone() * (link.mass / total);
            c[1] += p[1].clone() * (link.mass / total);
        }
        c
    }
}

/// `J`, `a` and their exact derivatives in `r` ([`PlanarTree::momentum_derivatives`]).
#[derive(Debug, Clone, PartialEq)]
pub struct MapDerivatives {
    /// `J(r)`.
    pub inertia: f64,
    /// `dJ/dr`.
    pub inertia_gradient: DVector<f64>,
    /// `d2J/dr2`.
    pub inertia_hessian: DMatrix<f64>,
    /// `a(r)`.
    pub coupling: DVector<f64>,
    /// `da_j/dr_l` at row `j`, column `l`.
    pub coupling_jacobian: DMatrix<f64>,
    /// `d2a_j/dr2`, one matrix per joint.
    pub coupling_hessians: Vec<DMatrix<f64>>,
}

fn validate_joint(j: usize, joint: &TreeJoint) -> Result<()> {
    if joint.parent.is_some_and(|p| p >= j) {
        return Err(HoprsError::invalid(
            &format!("PlanarTree joint {j} parent"),
            &format!("None (the base) or a joint before it, in [0, {j})"),
            joint.parent.unwrap_or(0),
        ));
    }
    match joint.kind {
        JointKind::Hinge { anchor, sign } => {
            if anchor.iter().any(|v| !v.is_finite()) {
                return Err(HoprsError::invalid(
                    &format!("PlanarTree joint {j} anchor"),
                    "finite",
                    format!("{anchor:?}"),
                ));
            }
            if (sign.abs() - 1.0).abs() > 0.0 || sign.is_nan() {
                return Err(HoprsError::invalid(
                    &format!("PlanarTree joint {j} sign"),
                    "1 or -1",
                    number(sign),
                ));
            }
        }
        JointKind::Slide { direction } => {
            let norm = direction[0].hypot(direction[1]);
            if (norm - 1.0).abs() > 1e-9 || norm.is_nan() {
                return Err(HoprsError::invalid(
                    &format!("PlanarTree joint {j} direction"),
                    "a unit vector of the plane",
                    format!("{direction:?}"),
                ));
            }
        }
    }
    Ok(())
}

fn validate_link(i: usize, link: &Link) -> Result<()> {
    let heavy_base = i == 0 && link.mass == f64::INFINITY;
    if !(heavy_base || (link.mass.is_finite() && link.mass >= 0.0)) || (i == 0 && link.mass <= 0.0)
    {
        let allowed = if i == 0 {
            "a float > 0, or infinite (an infinitely heavy base)"
        } else {
            "finite and >= 0"
        };
        return Err(HoprsError::invalid(
            &format!("PlanarTree link {i} mass"),
            allowed,
            number(link.mass),
        ));
    }
    if !(link.inertia.is_finite() && link.inertia >= 0.0) {
        return Err(HoprsError::invalid(
            &format!("PlanarTree link {i} inertia"),
            "finite and >= 0",
            number(link.inertia),
        ));
    }
    if link.centre.iter().any(|v| !v.is_finite()) {
        return Err(HoprsError::invalid(
            &format!("PlanarTree link {i} centre"),
            "finite",
            format!("{:?}", link.centre),
        ));
    }
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::dynamics::model::Robot;
    use crate::dynamics::multibody::Links;

    /// A hip hinge at `hip` on the base and a leg slide along the first axis below it, carrying `base`,
    /// `thigh` and `foot`: the two-joint robots of Eq. 3 and of the robot as built.
    pub(crate) fn hip_and_leg(hip: [f64; 2], links: [Link; 3]) -> PlanarTree {
        let hinge = JointKind::Hinge {
            anchor: hip,
            sign: 1.0,
        };
        let slide = JointKind::Slide {
            direction: [1.0, 0.0],
        };
        let joints = vec![
            TreeJoint {
                parent: None,
                kind: hinge,
            },
            TreeJoint {
                parent: Some(0),
                kind: slide,
            },
        ];
        PlanarTree::new(joints, links.to_vec()).unwrap()
    }

    /// The paper's robot as a tree: an infinitely heavy body of inertia I, the hip at its centre, the foot a
    /// point mass at `(l_0 + l) e` (SPEC Eq. 3's `J = I + m (l_0 + l)^2`, `a = m (l_0 + l)^2`, `b = 0`).
    pub(crate) fn paper_tree(robot: &Robot) -> PlanarTree {
        let link = |mass, inertia, centre| Link {
            mass,
            inertia,
            centre,
        };
        hip_and_leg(
            [0.0, 0.0],
            [
                link(f64::INFINITY, robot.body_inertia, [0.0, 0.0]),
                link(0.0, 0.0, [0.0, 0.0]),
                link(robot.leg_mass, 0.0, [robot.upper_leg, 0.0]),
            ],
        )
    }

    #[test]
    fn the_paper_robot_is_the_two_joint_tree() {
        let robot = Robot::default();
        assert_eq!(robot.links, Links::PAPER);
        let tree = paper_tree(&robot);
        for (psi, l) in [(0.0, 0.0), (0.7, 0.3), (-1.2, 0.45)] {
            let (inertia, coupling) = tree.momentum_map(&[psi, l]);
            let (j, a, b) = robot.rate_model().coefficients(psi, l);
            assert!((inertia - j).abs() <= 1e-13 * j, "{inertia} {j}");
            assert!((coupling[0] - a).abs() <= 1e-13 * j.max(1.0));
            assert!((coupling[1] - b).abs() <= 1e-13 * j.max(1.0));
        }
    }

    #[test]
    fn the_robot_as_built_is_the_two_joint_tree() {
        let links = Links {
            body_mass: 7.0,
            hip: [0.05, -0.02],
            thigh_mass: 1.2,
            thigh_inertia: 0.03,
            thigh_com: [0.12, 0.01],
            foot_inertia: 0.002,
        };
        let robot = Robot {
            links,
            ..Robot::default()
        };
        let hip = links.hip;
        let tree = hip_and_leg(
            hip,
            [
                Link {
                    mass: links.body_mass,
                    inertia: robot.body_inertia,
                    centre: [0.0, 0.0],
                },
                Link {
                    mass: links.thigh_mass,
                    inertia: links.thigh_inertia,
                    centre: [hip[0] + links.thigh_com[0], hip[1] + links.thigh_com[1]],
                },
                Link {
                    mass: robot.leg_mass,
                    inertia: links.foot_inertia,
                    centre: [hip[0] + robot.upper_leg, hip[1]],
                },
            ],
        );
        for (psi, l) in [(0.0, 0.0), (0.7, 0.3), (-1.2, 0.45)] {
            let (inertia, coupling) = tree.momentum_map(&[psi, l]);
            let (j, a, b) = robot.rate_model().coefficients(psi, l);
            assert!((inertia - j).abs() <= 1e-12 * j, "{inertia} {j}");
            assert!((coupling[0] - a).abs() <= 1e-12 * j, "{} {a}", coupling[0]);
            assert!((coupling[1] - b).abs() <= 1e-12 * j, "{} {b}", coupling[1]);
        }
    }

    #[test]
    fn derivatives_match_central_differences() {
        // A hinge, a slide below it, and a second hinge on the base (a tail).
        let tree = PlanarTree::new(
            vec![
                TreeJoint {
                    parent: None,
                    kind: JointKind::Hinge {
                        anchor: [0.1, -0.05],
                        sign: 1.0,
                    },
                },
                TreeJoint {
                    parent: Some(0),
                    kind: JointKind::Slide {
                        direction: [0.6, 0.8],
                    },
                },
                TreeJoint {
                    parent: None,
                    kind: JointKind::Hinge {
                        anchor: [-0.2, 0.0],
                        sign: -1.0,
                    },
                },
            ],
            vec![
                Link {
                    mass: 3.0,
                    inertia: 0.2,
                    centre: [0.0, 0.01],
                },
                Link {
                    mass: 0.5,
                    inertia: 0.01,
                    centre: [0.2, 0.1],
                },
                Link {
                    mass: 0.3,
                    inertia: 0.002,
                    centre: [0.5, 0.3],
                },
                Link {
                    mass: 0.4,
                    inertia: 0.004,
                    centre: [-0.4, 0.05],
                },
            ],
        )
        .unwrap();
        let r = [0.4, 0.12, -0.7];
        let u = [0.3, -0.2, 0.9];
        let (g, gradient, hessian) = tree.rate_jet(&r, &u, 0.25);
        assert!((g - tree.rate(&r, &u, 0.25)).abs() < 1e-14);
        let h = 1e-5;
        let x: Vec<f64> = r.iter().chain(&u).copied().collect();
        let at = |x: &[f64]| tree.rate_jet(&x[..3], &x[3..], 0.25);
        for i in 0..6 {
            let (mut up, mut down) = (x.clone(), x.clone());
            up[i] += h;
            down[i] -= h;
            let (gu, grad_u, _) = at(&up);
            let (gd, grad_d, _) = at(&down);
            assert!(((gu - gd) / (2.0 * h) - gradient[i]).abs() < 1e-8);
            for l in 0..6 {
                assert!(((grad_u[l] - grad_d[l]) / (2.0 * h) - hessian[(l, i)]).abs() < 1e-7);
            }
        }
        let d = tree.momentum_derivatives(&r);
        for l in 0..3 {
            let (mut up, mut down) = (r, r);
            up[l] += h;
            down[l] -= h;
            let (ju, au) = tree.momentum_map(&up);
            let (jd, ad) = tree.momentum_map(&down);
            assert!(((ju - jd) / (2.0 * h) - d.inertia_gradient[l]).abs() < 1e-8);
            for j in 0..3 {
                assert!(((au[j] - ad[j]) / (2.0 * h) - d.coupling_jacobian[(j, l)]).abs() < 1e-8);
            }
        }
    }

    /// A tree of every kind of joint: a slide on the base, a hinge on it, a slide and a hinge below that, a
    /// hinge on the base beside them (a tail), links of every mass including a massless one.
    pub(crate) fn mixed_tree(base_mass: f64) -> PlanarTree {
        let joint = |parent, kind| TreeJoint { parent, kind };
        let hinge = |anchor, sign| JointKind::Hinge { anchor, sign };
        let slide = |direction| JointKind::Slide { direction };
        let link = |mass, inertia, centre| Link {
            mass,
            inertia,
            centre,
        };
        PlanarTree::new(
            vec![
                joint(None, slide([0.6, -0.8])),
                joint(Some(0), hinge([0.1, 0.2], 1.0)),
                joint(Some(1), slide([0.0, 1.0])),
                joint(Some(2), hinge([0.3, -0.1], -1.0)),
                joint(None, hinge([-0.2, 0.05], 1.0)),
            ],
            vec![
                link(base_mass, 0.3, [0.01, -0.02]),
                link(0.0, 0.0, [0.0, 0.0]),
                link(0.7, 0.02, [0.2, 0.25]),
                link(0.4, 0.01, [0.25, 0.4]),
                link(0.3, 0.004, [0.5, -0.2]),
                link(0.2, 0.003, [-0.45, 0.1]),
            ],
        )
        .unwrap()
    }

    #[test]
    fn the_closed_form_is_the_dual_numbers_map() {
        let r = [0.13, -0.6, 0.21, 1.1, -0.4];
        let u = [0.2, -1.0, 0.5, 0.3, 2.0];
        for base_mass in [4.0, f64::INFINITY] {
            let tree = mixed_tree(base_mass);
            let dual = tree.dual_momentum_derivatives(&r);
            let closed = tree.momentum_derivatives(&r);
            let scale = dual.inertia.abs().max(1.0);
            let close = |a: &DMatrix<f64>, b: &DMatrix<f64>| (a - b).amax() <= 1e-13 * scale;
            assert!((dual.inertia - closed.inertia).abs() <= 1e-14 * scale);
            assert!((&dual.inertia_gradient - &closed.inertia_gradient).amax() <= 1e-13 * scale);
            assert!(close(&dual.inertia_hessian, &closed.inertia_hessian));
            assert!((&dual.coupling - &closed.coupling).amax() <= 1e-13 * scale);
            assert!(close(&dual.coupling_jacobian, &closed.coupling_jacobian));
            for (a, b) in dual.coupling_hessians.iter().zip(&closed.coupling_hessians) {
                assert!(close(a, b), "{a} {b}");
            }
            let (g, gradient, hessian) = tree.dual_rate_jet(&r, &u, 0.2);
            let (gc, gradient_c, hessian_c) = tree.rate_jet(&r, &u, 0.2);
            assert!((g - gc).abs() <= 1e-13 * g.abs().max(1.0));
            assert!((&gradient - &gradient_c).amax() <= 1e-12);
            assert!(
                (&hessian - &hessian_c).amax() <= 1e-11,
                "{hessian} {hessian_c}"
            );
            let (j, a) = tree.map_in(&r);
            assert!((j - dual.inertia).abs() <= 1e-14 * scale);
            assert!(a
                .iter()
                .zip(dual.coupling.iter())
                .all(|(x, y)| (x - y).abs() <= 1e-13 * scale));
        }
    }

    /// Four states of `k` joints, a pair `(r, u)` each.
    fn four_states(k: usize) -> Vec<(Vec<f64>, Vec<f64>)> {
        (0..4)
            .map(|l| {
                let x = |j: usize, c: f64| (c * (j + 3 * l + 1) as f64).sin();
                (
                    (0..k).map(|j| 1.3 * x(j, 0.7)).collect(),
                    (0..k).map(|j| 2.0 * x(j, 1.9)).collect(),
                )
            })
            .collect()
    }

    #[test]
    fn every_lane_is_its_state_alone_to_the_bit() {
        use super::closed::Derivatives;
        use super::lanes::{Lanes, Stages};
        for base_mass in [4.0, f64::INFINITY] {
            let tree = mixed_tree(base_mass);
            let k = tree.joints();
            let states = four_states(k);
            let side_by_side = |of: &dyn Fn(usize, usize) -> f64| -> Vec<Stages> {
                (0..k)
                    .map(|j| Lanes(std::array::from_fn(|l| of(l, j))))
                    .collect()
            };
            let r = side_by_side(&|l, j| states[l].0[j]);
            let u = side_by_side(&|l, j| states[l].1[j]);
            let mut lanes = Derivatives::new(&tree);
            let g = tree.rate_jet_into(&mut lanes, &r, &u, 0.2);
            let mut ws = TreeWorkspace::new(&tree);
            for (l, (r, u)) in states.iter().enumerate() {
                assert_eq!(
                    g.0[l].to_bits(),
                    tree.rate_jet_in(&mut ws, r, u, 0.2).to_bits()
                );
                let lane = |v: &[Stages]| v.iter().map(|x| x.0[l].to_bits()).collect::<Vec<_>>();
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(lane(&lanes.gradient), bits(ws.gradient()));
                assert_eq!(lane(&lanes.hessian), bits(ws.hessian()));
                assert_eq!(lane(&lanes.map.coupling), bits(ws.coupling()));
            }
        }
    }

    #[test]
    fn a_workspace_fits_itself_to_the_tree_it_is_handed() {
        let (small, large) = (mixed_tree(4.0), mixed_tree(f64::INFINITY));
        let mut ws = TreeWorkspace::new(&paper_tree(&Robot::default()));
        for tree in [&small, &large, &small] {
            let (r, u) = four_states(tree.joints()).swap_remove(0);
            let g = tree.rate_jet_in(&mut ws, &r, &u, 0.3);
            let (fresh, gradient, hessian) = tree.rate_jet(&r, &u, 0.3);
            assert_eq!(g.to_bits(), fresh.to_bits());
            assert_eq!(ws.gradient(), gradient.as_slice());
            assert_eq!(ws.hessian(), hessian.as_slice());
            let inertia = tree.momentum_map_in(&mut ws, &r).to_bits();
            assert_eq!(inertia, tree.momentum_map(&r).0.to_bits());
        }
    }

    #[test]
    fn a_long_chain_is_its_dual_numbers_map() {
        // Hinges and slides in turn, each on the one before, with a branch every fifth joint: paths of up to
        // 24 joints.
        let k = 30;
        let joints = (0..k)
            .map(|j| TreeJoint {
                parent: match j {
                    0 => None,
                    j if j % 5 == 0 => Some(j - 3),
                    j => Some(j - 1),
                },
                kind: if j % 2 == 0 {
                    JointKind::Hinge {
                        anchor: [0.05 * j as f64, 0.01 * (j % 3) as f64],
                        sign: if j % 4 == 0 { 1.0 } else { -1.0 },
                    }
                } else {
                    let a = 0.3 * j as f64;
                    JointKind::Slide {
                        direction: [a.cos(), a.sin()],
                    }
                },
            })
            .collect();
        let links = (0..=k)
            .map(|i| Link {
                mass: 0.2 + 0.1 * (i % 4) as f64,
                inertia: 0.001 * (1 + i % 3) as f64,
                centre: [0.05 * i as f64 + 0.02, 0.03 * ((i % 5) as f64 - 2.0)],
            })
            .collect();
        let tree = PlanarTree::new(joints, links).unwrap();
        let (r, u) = four_states(k).swap_remove(1);
        let r: Vec<f64> = r.iter().map(|x| 0.3 * x).collect();
        let (g, gradient, hessian) = tree.dual_rate_jet(&r, &u, 0.1);
        let (gc, gradient_c, hessian_c) = tree.rate_jet(&r, &u, 0.1);
        let scale = hessian.amax().max(1.0);
        assert!((g - gc).abs() <= 1e-13 * g.abs().max(1.0), "{g} {gc}");
        assert!((&gradient - &gradient_c).amax() <= 1e-12 * gradient.amax().max(1.0));
        assert!((&hessian - &hessian_c).amax() <= 1e-12 * scale);
    }

    #[test]
    fn a_tree_out_of_order_or_without_mass_is_refused() {
        let hinge = TreeJoint {
            parent: Some(0),
            kind: JointKind::Hinge {
                anchor: [0.0, 0.0],
                sign: 1.0,
            },
        };
        let link = Link {
            mass: 1.0,
            inertia: 0.1,
            centre: [0.0, 0.0],
        };
        let e = PlanarTree::new(vec![hinge], vec![link, link]).unwrap_err();
        assert!(e.to_string().contains("joint 0 parent"), "{e}");
        let massless = Link { mass: 0.0, ..link };
        let base = TreeJoint {
            parent: None,
            ..hinge
        };
        let e = PlanarTree::new(vec![base], vec![massless, link]).unwrap_err();
        assert!(e.to_string().contains("link 0 mass"), "{e}");
        // Point masses alone can meet at the centre of mass, where J = 0 and the body's rate is not finite.
        let point = Link {
            inertia: 0.0,
            ..link
        };
        let e = PlanarTree::new(vec![base], vec![point, point]).unwrap_err();
        assert!(e.to_string().contains("PlanarTree.inertias"), "{e}");
        let slanted = TreeJoint {
            parent: None,
            kind: JointKind::Slide {
                direction: [1.0, 1.0],
            },
        };
        let e = PlanarTree::new(vec![slanted], vec![link, link]).unwrap_err();
        assert!(e.to_string().contains("direction"), "{e}");
    }
}
