//! The tree's momentum map and the body rate's derivatives in closed form, for the hot loop.
//!
//! Along link `i`'s path from the base, joints `j_1 .. j_n`, each joint's motion in reference coordinates is
//! `x -> R(s r) x + (a - R(s r) a)` (a hinge about `a`) or `x -> x + r d` (a slide), so with `Phi_k` the sum
//! of the path's first `k` hinge angles,
//!
//! ```text
//! p_i = sum_{k=0}^{n} R(Phi_k) beta_k,   beta_k = [j_{k+1} hinge] a_{k+1} - [j_k hinge] a_k
//!                                                + [j_{k+1} slide] r_{k+1} d_{k+1} + [k = n] c_i
//! ```
//!
//! Every derivative of a term is a term again: a hinge `h` at depth `m` turns the terms `k >= m` by
//! `s_h P` (`P` the quarter turn, which commutes with `R`), and a slide at depth `m` leaves `R(Phi_{m-1})
//! d_m` of the one term it enters. So `D^alpha p_i = (prod s_h) P^{#hinges} W_{m}` with `W_m = sum_{k >= m}
//! R(Phi_k) beta_k` and `m` the deepest hinge of `alpha`, or `(prod s_h) P^{#hinges} R(Phi_{m-1}) d_m` for
//! one slide at depth `m` below every hinge of `alpha`, and zero otherwise (two slides, a joint off the path,
//! a hinge below the slide). `J`, `a` and their derivatives follow from `q_i = p_i - c`:
//!
//! ```text
//! J = sum_i I_i + m_i q_i.q_i                  a_j = sum_i I_i dphi_i/dr_j + m_i q_i x D_j q_i
//! D_l J = 2 sum m_i q_i.D_l q_i                D_l a_j = sum m_i (D_l q_i x D_j q_i + q_i x D_jl q_i)
//! D_ln J = 2 sum m_i (D_n q_i.D_l q_i + q_i.D_ln q_i)
//! D_ln a_j = sum m_i (D_ln q_i x D_j q_i + D_l q_i x D_jn q_i + D_n q_i x D_jl q_i + q_i x D_jln q_i)
//! ```
//!
//! (`sum_i m_i q_i = 0` lets `D q` stand for `D p` in each product.) The dual-number evaluation
//! ([`PlanarTree::dual_momentum_derivatives`]) checks this one to rounding (tests).

use nalgebra::{DMatrix, DVector};

use super::{JointKind, PlanarTree};

type Vec2 = [f64; 2];

fn add(a: Vec2, b: Vec2) -> Vec2 {
    [a[0] + b[0], a[1] + b[1]]
}

fn sub(a: Vec2, b: Vec2) -> Vec2 {
    [a[0] - b[0], a[1] - b[1]]
}

fn scale(a: Vec2, s: f64) -> Vec2 {
    [a[0] * s, a[1] * s]
}

fn dot(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn cross(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// `R(angle) v` from the angle's cosine and sine.
fn turn((cos, sin): (f64, f64), v: Vec2) -> Vec2 {
    [cos * v[0] - sin * v[1], sin * v[0] + cos * v[1]]
}

/// `P^n v`, `P` the quarter turn.
fn quarter(v: Vec2, n: usize) -> Vec2 {
    match n % 4 {
        0 => v,
        1 => [-v[1], v[0]],
        2 => [-v[0], -v[1]],
        _ => [v[1], -v[0]],
    }
}

/// One link's terms at `r`: the turns `R(Phi_k)` and the suffix sums `W_k` along its path.
struct LinkTerms {
    /// `(cos, sin)` of `Phi_k`, `k = 0..=n`.
    turns: Vec<(f64, f64)>,
    /// `W_k = sum_{k' >= k} R(Phi_k') beta_k'`; `W_0 = p_i`.
    suffix: Vec<Vec2>,
}

/// The derivatives of the links' centres of mass, up to the order asked, at one `r`.
struct Kinematics {
    k: usize,
    /// Per link, `D^alpha p_i` for `|alpha| <= order`, indexed `[l]`, `[l * k + n]`, `[(l * k + n) * k + m]`.
    first: Vec<Vec<Vec2>>,
    second: Vec<Vec<Vec2>>,
    third: Vec<Vec<Vec2>>,
    centres: Vec<Vec2>,
}

impl PlanarTree {
    fn terms(&self, i: usize, r: &[f64]) -> LinkTerms {
        let path = &self.paths[i];
        let n = path.len();
        let mut turns = Vec::with_capacity(n + 1);
        let mut angle = 0.0_f64;
        turns.push((1.0, 0.0));
        for &j in path {
            if let JointKind::Hinge { sign, .. } = self.joints[j].kind {
                angle += sign * r[j];
            }
            let (sin, cos) = angle.sin_cos();
            turns.push((cos, sin));
        }
        let mut suffix = vec![[0.0; 2]; n + 1];
        let mut sum = [0.0; 2];
        for k in (0..=n).rev() {
            let mut beta = if k == n {
                self.links[i].centre
            } else {
                [0.0; 2]
            };
            if k < n {
                let j = path[k];
                beta = match self.joints[j].kind {
                    JointKind::Hinge { anchor, .. } => add(beta, anchor),
                    JointKind::Slide { direction } => add(beta, scale(direction, r[j])),
                };
            }
            if k > 0 {
                if let JointKind::Hinge { anchor, .. } = self.joints[path[k - 1]].kind {
                    beta = sub(beta, anchor);
                }
            }
            sum = add(sum, turn(turns[k], beta));
            suffix[k] = sum;
        }
        LinkTerms { turns, suffix }
    }

    /// `D^alpha p_i` from its terms: `depth[j]` is joint `j`'s position on the path (1-based), 0 off it.
    fn derivative(&self, terms: &LinkTerms, depth: &[usize], alpha: &[usize]) -> Vec2 {
        let (mut hinges, mut sign, mut deepest, mut slide) = (0, 1.0, 0, None);
        for &j in alpha {
            let d = depth[j];
            if d == 0 {
                return [0.0; 2];
            }
            match self.joints[j].kind {
                JointKind::Hinge { sign: s, .. } => {
                    hinges += 1;
                    sign *= s;
                    deepest = deepest.max(d);
                }
                JointKind::Slide { direction } => {
                    if slide.is_some() {
                        return [0.0; 2];
                    }
                    slide = Some((d, direction));
                }
            }
        }
        let v = match slide {
            None => terms.suffix[deepest],
            Some((d, _)) if deepest > d - 1 => return [0.0; 2],
            Some((d, direction)) => turn(terms.turns[d - 1], direction),
        };
        scale(quarter(v, hinges), sign)
    }

    fn kinematics(&self, r: &[f64], order: usize) -> Kinematics {
        let k = self.joints.len();
        let mut kin = Kinematics {
            k,
            first: Vec::new(),
            second: Vec::new(),
            third: Vec::new(),
            centres: Vec::new(),
        };
        for i in 0..self.links.len() {
            let terms = self.terms(i, r);
            let d = |alpha: &[usize]| self.derivative(&terms, &self.depths[i], alpha);
            kin.centres.push(terms.suffix[0]);
            kin.first.push((0..k).map(|l| d(&[l])).collect());
            if order >= 1 {
                kin.second
                    .push((0..k * k).map(|x| d(&[x / k, x % k])).collect());
            }
            if order >= 2 {
                kin.third.push(
                    (0..k * k * k)
                        .map(|x| d(&[x / (k * k), (x / k) % k, x % k]))
                        .collect(),
                );
            }
        }
        kin
    }

    /// The weight of link `i` in the sums over `m_i q_i` (an infinitely heavy base's `q` is zero).
    fn weight(&self, i: usize) -> f64 {
        let m = self.links[i].mass;
        if m.is_finite() {
            m
        } else {
            0.0
        }
    }

    /// `c` and its derivatives, laid out as [`Kinematics`]'s (constant with an infinitely heavy base).
    fn centre_terms(&self, kin: &Kinematics, order: usize) -> Kinematics {
        let k = kin.k;
        let heavy = !self.links[0].mass.is_finite();
        let total: f64 = self.links.iter().map(|l| l.mass).sum();
        let mean = |rows: &Vec<Vec<Vec2>>, len: usize| -> Vec<Vec2> {
            (0..len)
                .map(|x| {
                    if heavy {
                        return [0.0; 2];
                    }
                    rows.iter().enumerate().fold([0.0; 2], |s, (i, row)| {
                        add(s, scale(row[x], self.links[i].mass / total))
                    })
                })
                .collect()
        };
        let centre = if heavy {
            kin.centres[0]
        } else {
            kin.centres.iter().enumerate().fold([0.0; 2], |s, (i, p)| {
                add(s, scale(*p, self.links[i].mass / total))
            })
        };
        Kinematics {
            k,
            first: vec![mean(&kin.first, k)],
            second: if order >= 1 {
                vec![mean(&kin.second, k * k)]
            } else {
                Vec::new()
            },
            third: if order >= 2 {
                vec![mean(&kin.third, k * k * k)]
            } else {
                Vec::new()
            },
            centres: vec![centre],
        }
    }

    /// `J(r)` and `a(r)`: the body's and the joints' weights in the angular momentum about the centre of mass.
    pub fn momentum_map(&self, r: &[f64]) -> (f64, Vec<f64>) {
        let kin = self.kinematics(r, 0);
        let centre = self.centre_of_mass(&kin.centres);
        let k = self.joints.len();
        let mut inertia = 0.0;
        let mut coupling = vec![0.0; k];
        for (i, link) in self.links.iter().enumerate() {
            let (m, q) = (self.weight(i), sub(kin.centres[i], centre));
            inertia += link.inertia + m * dot(q, q);
            for &j in &self.paths[i] {
                if let JointKind::Hinge { sign, .. } = self.joints[j].kind {
                    coupling[j] += link.inertia * sign;
                }
                // D_j p_i, not D_j q_i: the D_j c parts cancel in the sum over the links, and D_j p_i is zero
                // off the path.
                coupling[j] += m * cross(q, kin.first[i][j]);
            }
        }
        (inertia, coupling)
    }

    /// `J`, `a` and their exact derivatives in `r`: `(J, dJ (k), d2J (k x k), a (k), da (k x k, row j the
    /// gradient of a_j), d2a (k matrices k x k))`.
    pub fn momentum_derivatives(&self, r: &[f64]) -> super::MapDerivatives {
        self.map_derivatives(r, 2)
    }

    /// `J`, `a` and their derivatives in `r`, to `order` (0: the values, the derivatives left zero; 1: with the
    /// gradients; 2: with the Hessians too).
    pub fn map_derivatives(&self, r: &[f64], order: usize) -> super::MapDerivatives {
        let k = self.joints.len();
        let kin = self.kinematics(r, order);
        let c = self.centre_terms(&kin, order);
        let q = |i: usize| sub(kin.centres[i], c.centres[0]);
        let q1 = |i: usize, l: usize| sub(kin.first[i][l], c.first[0][l]);
        let q2 =
            |i: usize, l: usize, n: usize| sub(kin.second[i][l * k + n], c.second[0][l * k + n]);
        let q3 = |i: usize, l: usize, n: usize, m: usize| {
            let x = (l * k + n) * k + m;
            sub(kin.third[i][x], c.third[0][x])
        };
        let mut out = super::MapDerivatives {
            inertia: 0.0,
            inertia_gradient: DVector::zeros(k),
            inertia_hessian: DMatrix::zeros(k, k),
            coupling: DVector::zeros(k),
            coupling_jacobian: DMatrix::zeros(k, k),
            coupling_hessians: vec![DMatrix::zeros(k, k); if order >= 2 { k } else { 0 }],
        };
        for (i, link) in self.links.iter().enumerate() {
            let m = self.weight(i);
            let qi = q(i);
            out.inertia += link.inertia + m * dot(qi, qi);
            for &j in &self.paths[i] {
                if let JointKind::Hinge { sign, .. } = self.joints[j].kind {
                    out.coupling[j] += link.inertia * sign;
                }
            }
            if m == 0.0 {
                continue;
            }
            for j in 0..k {
                out.coupling[j] += m * cross(qi, q1(i, j));
            }
            if order < 1 {
                continue;
            }
            for l in 0..k {
                out.inertia_gradient[l] += 2.0 * m * dot(qi, q1(i, l));
                for j in 0..k {
                    out.coupling_jacobian[(j, l)] +=
                        m * (cross(q1(i, l), q1(i, j)) + cross(qi, q2(i, j, l)));
                }
            }
            if order < 2 {
                continue;
            }
            for l in 0..k {
                for n in 0..k {
                    out.inertia_hessian[(l, n)] +=
                        2.0 * m * (dot(q1(i, n), q1(i, l)) + dot(qi, q2(i, l, n)));
                    for j in 0..k {
                        out.coupling_hessians[j][(l, n)] += m
                            * (cross(q2(i, l, n), q1(i, j))
                                + cross(q1(i, l), q2(i, j, n))
                                + cross(q1(i, n), q2(i, j, l))
                                + cross(qi, q3(i, j, l, n)));
                    }
                }
            }
        }
        out
    }

    /// The body rate `g = (L0 - a . u) / J` and its exact gradient in `(r, u)`: `g_u = -a / J`, `g_r = -(D(a.u)
    /// + g DJ) / J` (no Hessian: one order of the map fewer).
    pub fn rate_gradient(&self, r: &[f64], u: &[f64], momentum: f64) -> (f64, DVector<f64>) {
        let k = r.len();
        let d = self.map_derivatives(r, 1);
        let u = DVector::from_column_slice(u);
        let g = (momentum - d.coupling.dot(&u)) / d.inertia;
        let g_r = -(d.coupling_jacobian.transpose() * &u + &d.inertia_gradient * g) / d.inertia;
        let mut gradient = DVector::zeros(2 * k);
        gradient.rows_mut(0, k).copy_from(&g_r);
        gradient
            .rows_mut(k, k)
            .copy_from(&(-&d.coupling / d.inertia));
        (g, gradient)
    }

    /// The body rate `g = (L0 - a . u) / J`, its exact gradient and Hessian in `(r, u)` (the `2k` variables `r`
    /// then `u`):
    /// `g_u = -a / J`, `g_r = -(D(a.u) + g DJ) / J`, `g_uu = 0`, `g_{u_j r_l} = -(D_l a_j + g_{u_j} D_l J) /
    /// J`, and `g_rr = -(D2(a.u) + g D2J + DJ g_r^T + g_r DJ^T) / J` (from `J g = L0 - a . u` differentiated).
    pub fn rate_jet(
        &self,
        r: &[f64],
        u: &[f64],
        momentum: f64,
    ) -> (f64, DVector<f64>, DMatrix<f64>) {
        let k = r.len();
        let d = self.map_derivatives(r, 2);
        let u = DVector::from_column_slice(u);
        let j = d.inertia;
        let g = (momentum - d.coupling.dot(&u)) / j;
        let g_u = -&d.coupling / j;
        let transfer_gradient = d.coupling_jacobian.transpose() * &u;
        let g_r = -(transfer_gradient + &d.inertia_gradient * g) / j;
        let mut transfer_hessian = DMatrix::zeros(k, k);
        for (a, uj) in d.coupling_hessians.iter().zip(u.iter()) {
            transfer_hessian += a * *uj;
        }
        let g_rr = -(transfer_hessian
            + &d.inertia_hessian * g
            + &d.inertia_gradient * g_r.transpose()
            + &g_r * d.inertia_gradient.transpose())
            / j;
        let g_ur = -(&d.coupling_jacobian + &g_u * d.inertia_gradient.transpose()) / j;
        let mut gradient = DVector::zeros(2 * k);
        gradient.rows_mut(0, k).copy_from(&g_r);
        gradient.rows_mut(k, k).copy_from(&g_u);
        let mut hessian = DMatrix::zeros(2 * k, 2 * k);
        hessian.view_mut((0, 0), (k, k)).copy_from(&g_rr);
        hessian.view_mut((k, 0), (k, k)).copy_from(&g_ur);
        hessian
            .view_mut((0, k), (k, k))
            .copy_from(&g_ur.transpose());
        (g, gradient, hessian)
    }
}
