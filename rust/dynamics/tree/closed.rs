//! The derivatives of the tree's momentum map and of the body rate in closed form, for the hot loop, in any
//! [`Lane`] type (one evaluation, or a step's four RK4 stages side by side): every quantity lives in
//! [`Derivatives`] sized once for the tree, so that an evaluation allocates nothing.
//!
//! A joint `j` moves what it carries by a turn about its anchor `w_j` (where the joints above put it) or a shift
//! along its direction `e_j` (turned by the joints above), so the derivative of link `i`'s centre `p_i` along a
//! joint `j` on its path, its lever, is
//!
//! ```text
//! L_ij = D_j p_i = s_j P (p_i - w_j)   (a hinge),   e_j   (a slide)
//! ```
//!
//! (`P` the quarter turn). Each lever is a vector fixed to the link that `j` carries, so it turns with every
//! hinge above `j` and with none below: for `l` at or above `n` on `i`'s path, `D_l L_in = s_l P L_in` (`s_l =
//! 0` for a slide, the spins of [`PlanarTree`]). The joints' rates `u` move `p_i` at `V_i = sum_j u_j L_ij`,
//! and
//!
//! ```text
//! D_l V_i  = P (s_l V_il + w_l L_il),   V_il = sum_{j below l} u_j L_ij,   w_l = sum_{j to l} s_j u_j
//! D_ln V_i = s_l P D_n V_i              (l at or above n; w_l the turn rate of the link l carries)
//! ```
//!
//! `J`, `a`, the transfer `T = a . u` and their derivatives follow from `q_i = p_i - c` (`c` the centre of mass,
//! `M C_l = sum_i m_i L_il` its lever, `sum_i m_i q_i = 0` or, with an infinitely heavy base, `c` fixed):
//!
//! ```text
//! J = sum_i I_i + m_i q_i.q_i                    a_j = s_j sum_{i below j} I_i + sum_i m_i q_i x L_ij
//! D_l J = 2 sum_i m_i q_i.L_il                   D_l T = sum_i m_i (L_il x V_i + q_i x D_l V_i) - M C_l x V_c
//! D_ln J = 2 sum_i m_i (L_il.L_in + q_i.D_ln p_i) - 2 M C_l.C_n
//! D_l a_j = sum_i m_i (L_il x L_ij + q_i x D_lj p_i) - M C_l x C_j
//! D_ln T = sum_i m_i (D_ln p_i x (V_i - V_c) + L_il x D_n V_i + L_in x D_l V_i + q_i x D_ln V_i)
//!          - M (C_l x D_n V_c + C_n x D_l V_c)
//! ```
//!
//! with `D_ln p_i = s_l P L_in` (`l` at or above `n`), `V_c = sum m_i V_i / M`, and every sum over `i` only over
//! the links whose paths hold the joints named. `D^2 a_j` is `D^2 T` at `u = e_j`. The dual-number
//! evaluation ([`PlanarTree::dual_momentum_derivatives`]) checks this one to rounding (tests).

use super::lanes::{add_scaled, cross, dot, quarter, scale, sub, Lane, Vec2};
use super::map::MapBuffers;
use super::PlanarTree;

/// How `u` moves a link.
#[derive(Debug, Clone, Copy, Default)]
struct Motion<T> {
    /// `w_i`, its turn rate (the sum of `s_j u_j` along its path).
    turn_rate: T,
    /// `V_i`.
    velocity: Vec2<T>,
}

/// A joint's sums over the links it carries.
#[derive(Debug, Clone, Copy, Default)]
struct JointSums<T> {
    /// `M C_j = sum_i m_i L_ij`.
    mass_lever: Vec2<T>,
    /// `M D_j V_c = sum_i m_i D_j V_i`.
    mass_lever_rate: Vec2<T>,
}

/// Every intermediate and result of the closed form at one `(r, u)` (of each lane), sized for one tree. The
/// `k x k` matrices are kept row-major, the rate's Hessian column-major (nalgebra's order).
#[derive(Debug, Clone, Default)]
pub(super) struct Derivatives<T> {
    pub(super) map: MapBuffers<T>,
    motions: Vec<Motion<T>>,
    joints: Vec<JointSums<T>>,
    /// Per pair (link, joint on its path), `D_j V_i`.
    lever_rates: Vec<Vec2<T>>,
    pub(super) inertia_gradient: Vec<T>,
    transfer_gradient: Vec<T>,
    /// `D_ln J` at `[l k + n]`.
    pub(super) inertia_hessian: Vec<T>,
    /// `D_l a_j` at `[j k + l]`.
    pub(super) coupling_jacobian: Vec<T>,
    /// `D_ln T` at `[l k + n]`.
    pub(super) transfer_hessian: Vec<T>,
    /// The rate's gradient in `(r, u)`.
    pub(super) gradient: Vec<T>,
    /// The rate's Hessian in `(r, u)`, `2k x 2k`.
    pub(super) hessian: Vec<T>,
}

impl<T: Lane> Derivatives<T> {
    /// Buffers for `tree` (those of the derivatives sized where they are first filled, so that a map alone
    /// allocates no more than it uses).
    pub(super) fn new(tree: &PlanarTree) -> Self {
        Self {
            map: MapBuffers::new(tree),
            motions: Vec::new(),
            joints: Vec::new(),
            lever_rates: Vec::new(),
            inertia_gradient: Vec::new(),
            transfer_gradient: Vec::new(),
            inertia_hessian: Vec::new(),
            coupling_jacobian: Vec::new(),
            transfer_hessian: Vec::new(),
            gradient: Vec::new(),
            hessian: Vec::new(),
        }
    }
}

/// `v` as `len` zeros, reusing its allocation.
#[inline(always)]
#[allow(clippy::inline_always)] // inlined whole into the AVX2 build of the derivatives' flight
fn zeroed<V: Copy + Default>(v: &mut Vec<V>, len: usize) {
    v.clear();
    v.resize(len, V::default());
}

impl PlanarTree {
    /// `DJ` and the centre's levers `M C_j` from the levers.
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 build of the derivatives' flight
    pub(super) fn first_order<T: Lane>(&self, ws: &mut Derivatives<T>) {
        zeroed(&mut ws.inertia_gradient, self.joints());
        zeroed(&mut ws.joints, self.joints());
        for (i, &m) in self.weights.iter().enumerate() {
            let (arm, twice, m) = (ws.map.placed[i].arm, T::splat(2.0 * m), T::splat(m));
            let (start, path) = self.path(i);
            for (&lever, &j) in ws.map.levers[start..].iter().zip(path) {
                ws.inertia_gradient[j] += twice * dot(arm, lever);
                ws.joints[j].mass_lever = add_scaled(ws.joints[j].mass_lever, m, lever);
            }
        }
    }

    /// Every link's turn rate and velocity under `u`, every pair's `D_j V_i`, their sums over the links, and
    /// `DT`, from the levers.
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 build of the derivatives' flight
    pub(super) fn velocities<T: Lane>(&self, ws: &mut Derivatives<T>, u: &[T]) {
        let k = self.joints();
        zeroed(&mut ws.motions, k + 1);
        zeroed(&mut ws.lever_rates, self.path_joints.len());
        zeroed(&mut ws.transfer_gradient, k);
        for (j, &parent) in self.parent_links.iter().enumerate() {
            ws.motions[j + 1].turn_rate =
                ws.motions[parent].turn_rate + T::splat(self.spins[j]) * u[j];
        }
        for joint in &mut ws.joints {
            joint.mass_lever_rate = [T::default(); 2];
        }
        let mut mass_velocity = [T::default(); 2];
        for (i, &m) in self.weights.iter().enumerate() {
            let (start, path) = self.path(i);
            let levers = &ws.map.levers[start..start + path.len()];
            let rates = &mut ws.lever_rates[start..start + path.len()];
            // From the deepest joint up: `below` is V_il, what the joints below l add to the velocity.
            let mut below = [T::default(); 2];
            for ((rate, &lever), &j) in rates.iter_mut().zip(levers).zip(path).rev() {
                let (spin, carried) = (T::splat(self.spins[j]), ws.motions[j + 1].turn_rate);
                *rate = quarter(add_scaled(scale(below, spin), carried, lever));
                below = add_scaled(below, u[j], lever);
            }
            let m = T::splat(m);
            ws.motions[i].velocity = below;
            mass_velocity = add_scaled(mass_velocity, m, below);
            let arm = ws.map.placed[i].arm;
            for ((&rate, &lever), &j) in rates.iter().zip(levers).zip(path) {
                ws.joints[j].mass_lever_rate = add_scaled(ws.joints[j].mass_lever_rate, m, rate);
                ws.transfer_gradient[j] += m * (cross(lever, below) + cross(arm, rate));
            }
        }
        let inverse_mass = T::splat(self.inverse_mass);
        for (j, joint) in ws.joints.iter().enumerate() {
            ws.transfer_gradient[j] -= cross(joint.mass_lever, mass_velocity) * inverse_mass;
        }
    }

    /// `D2J` and `Da` from the levers, over each path's pairs `l` at or above `n`.
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 build of the derivatives' flight
    pub(super) fn curvature<T: Lane>(&self, ws: &mut Derivatives<T>) {
        let k = self.joints();
        zeroed(&mut ws.inertia_hessian, k * k);
        zeroed(&mut ws.coupling_jacobian, k * k);
        for (i, &m) in self.weights.iter().enumerate() {
            let (arm, twice, m) = (ws.map.placed[i].arm, T::splat(2.0 * m), T::splat(m));
            let (start, path) = self.path(i);
            let levers = &ws.map.levers[start..start + path.len()];
            for (d, (&a, &l)) in levers.iter().zip(path).enumerate() {
                let s = T::splat(self.spins[l]);
                for (&b, &n) in levers[d..].iter().zip(&path[d..]) {
                    // D_ln p_i = s_l P L_in: q . P L = -(q x L), q x P L = q . L.
                    ws.inertia_hessian[l * k + n] += twice * (dot(a, b) - s * cross(arm, b));
                    let bend = s * dot(arm, b);
                    ws.coupling_jacobian[l * k + n] += m * (cross(b, a) + bend);
                    if n != l {
                        ws.coupling_jacobian[n * k + l] += m * (cross(a, b) + bend);
                    }
                }
            }
        }
        let (twice_inverse, inverse) = (
            T::splat(2.0 * self.inverse_mass),
            T::splat(self.inverse_mass),
        );
        for l in 0..k {
            let a = ws.joints[l].mass_lever;
            for n in l..k {
                let b = ws.joints[n].mass_lever;
                ws.inertia_hessian[l * k + n] -= dot(a, b) * twice_inverse;
                ws.inertia_hessian[n * k + l] = ws.inertia_hessian[l * k + n];
            }
            for j in 0..k {
                ws.coupling_jacobian[j * k + l] -= cross(a, ws.joints[j].mass_lever) * inverse;
            }
        }
    }

    /// `D2T` from the levers and the velocities.
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 build of the derivatives' flight
    pub(super) fn transfer_curvature<T: Lane>(&self, ws: &mut Derivatives<T>) {
        let k = self.joints();
        zeroed(&mut ws.transfer_hessian, k * k);
        let mass_velocity = (ws.motions.iter().zip(&self.weights))
            .fold([T::default(); 2], |s, (motion, &m)| {
                add_scaled(s, T::splat(m), motion.velocity)
            });
        let inverse_mass = T::splat(self.inverse_mass);
        let centre_velocity = scale(mass_velocity, inverse_mass);
        for (i, &m) in self.weights.iter().enumerate() {
            let (arm, m) = (ws.map.placed[i].arm, T::splat(m));
            let relative = sub(ws.motions[i].velocity, centre_velocity);
            let (start, path) = self.path(i);
            let levers = &ws.map.levers[start..start + path.len()];
            let rates = &ws.lever_rates[start..start + path.len()];
            for (d, ((&a, &a_rate), &l)) in levers.iter().zip(rates).zip(path).enumerate() {
                let s = T::splat(self.spins[l]);
                let deeper = levers[d..].iter().zip(&rates[d..]).zip(&path[d..]);
                for ((&b, &b_rate), &n) in deeper {
                    // D_ln p_i = s_l P L_in and D_ln V_i = s_l P D_n V_i.
                    let bends = s * (dot(arm, b_rate) - dot(b, relative));
                    ws.transfer_hessian[l * k + n] +=
                        m * (cross(a, b_rate) + cross(b, a_rate) + bends);
                }
            }
        }
        for l in 0..k {
            let (a, a_rate) = (ws.joints[l].mass_lever, ws.joints[l].mass_lever_rate);
            for n in l..k {
                let (b, b_rate) = (ws.joints[n].mass_lever, ws.joints[n].mass_lever_rate);
                ws.transfer_hessian[l * k + n] -=
                    (cross(a, b_rate) + cross(b, a_rate)) * inverse_mass;
                ws.transfer_hessian[n * k + l] = ws.transfer_hessian[l * k + n];
            }
        }
    }

    /// The body rate `g = (L0 - a . u) / J` and its exact gradient in `(r, u)` into `ws.gradient`: `g_u = -a /
    /// J`, `g_r = -(D(a.u) + g DJ) / J` (no Hessian: one order of the map fewer). `g` returned.
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 build of the derivatives' flight
    pub(super) fn rate_gradient_into<T: Lane>(
        &self,
        ws: &mut Derivatives<T>,
        r: &[T],
        u: &[T],
        momentum: f64,
    ) -> T {
        let k = self.joints();
        let g = self.rate_into(&mut ws.map, r, u, momentum);
        self.first_order(ws);
        self.velocities(ws, u);
        let inverse = T::splat(1.0) / ws.map.inertia;
        zeroed(&mut ws.gradient, 2 * k);
        let (g_r, g_u) = ws.gradient.split_at_mut(k);
        let by_r = g_r
            .iter_mut()
            .zip(&ws.transfer_gradient)
            .zip(&ws.inertia_gradient);
        for ((x, &dt), &dj) in by_r {
            *x = -(dt + dj * g) * inverse;
        }
        for (x, &a) in g_u.iter_mut().zip(&ws.map.coupling) {
            *x = -a * inverse;
        }
        g
    }

    /// The body rate `g`, its exact gradient and Hessian in `(r, u)` (the `2k` variables `r` then `u`) into
    /// `ws.gradient` and `ws.hessian`: `g_uu = 0`, `g_{u_j r_l} = -(D_l a_j + g_{u_j} D_l J) / J`, and `g_rr =
    /// -(D2(a.u) + g D2J + DJ g_r^T + g_r DJ^T) / J` (from `J g = L0 - a . u` differentiated). `g` returned.
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 build of the derivatives' flight
    pub(super) fn rate_jet_into<T: Lane>(
        &self,
        ws: &mut Derivatives<T>,
        r: &[T],
        u: &[T],
        momentum: f64,
    ) -> T {
        let k = self.joints();
        let g = self.rate_gradient_into(ws, r, u, momentum);
        self.curvature(ws);
        self.transfer_curvature(ws);
        let (inverse, n) = (T::splat(1.0) / ws.map.inertia, 2 * k);
        zeroed(&mut ws.hessian, n * n);
        let (dj, jacobian) = (&ws.inertia_gradient, &ws.coupling_jacobian);
        let (g_r, g_u) = ws.gradient.split_at(k);
        let (r_columns, u_columns) = ws.hessian.split_at_mut(k * n);
        // Column u_l: g_{u_l r_c} at row r_c, zeros below (g_uu = 0).
        for (l, column) in u_columns.chunks_exact_mut(n).enumerate() {
            for ((x, &da), &dj) in column[..k].iter_mut().zip(&jacobian[l * k..]).zip(dj) {
                *x = -(da + g_u[l] * dj) * inverse;
            }
        }
        // Column r_c: g_rr (D2J and D2T are symmetric), then the mirror of the u columns.
        for (c, column) in r_columns.chunks_exact_mut(n).enumerate() {
            let (by_r, by_u) = column.split_at_mut(k);
            let curvatures = ws.transfer_hessian[c * k..]
                .iter()
                .zip(&ws.inertia_hessian[c * k..]);
            for (l, (x, (&dt, &dj2))) in by_r.iter_mut().zip(curvatures).enumerate() {
                *x = -(dt + dj2 * g + dj[l] * g_r[c] + g_r[l] * dj[c]) * inverse;
            }
            for (x, u_column) in by_u.iter_mut().zip(u_columns.chunks_exact(n)) {
                *x = u_column[c];
            }
        }
        g
    }
}
