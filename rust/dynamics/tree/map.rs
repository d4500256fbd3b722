//! The tree's momentum map `J(r)`, `a(r)` in any [`Lane`] type: one evaluation, or a step's four RK4 stages
//! side by side (the search's flight, which needs the body's rate alone).
//!
//! Each joint moves what it carries by a rigid motion of the plane, so link `i`'s pose is its parent's composed
//! with its joint's: a hinge `j` turns by `s_j r_j` about its anchor, now at `w_j` (the parent's pose applied to
//! it), a slide shifts by `r_j e_j` with `e_j` its direction turned by the parent. Link `i`'s angle `phi_i` is
//! the sum of the hinge angles above it, so each hinge costs one `sin_cos` (of `phi_i`, not of `r_j`: no
//! products of rotations), and the angles come first so that the `sin_cos` are independent of each other.
//! With `q_i = p_i - c` and the lever `L_ij = D_j p_i` (`s_j P (p_i - w_j)` for a hinge, `e_j` for a slide),
//!
//! ```text
//! J = sum_i I_i + m_i q_i . q_i,   a_j = s_j sum_{i below j} I_i + sum_{i below j} m_i q_i x L_ij
//! ```
//!
//! (SPEC, "Any planar tree"; the `D_j c` terms cancel since `sum_i m_i q_i = 0`, or `c` stays put with an
//! infinitely heavy base).

use super::lanes::{add, add_scaled, cross, dot, quarter, scale, splat, sub, turn, Lane, Vec2};
use super::{JointKind, PlanarTree};

/// A link where `r` puts it.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Placed<T> {
    /// Its angle `phi_i` relative to the base.
    pub(super) angle: T,
    /// `(cos, sin)` of `phi_i`.
    pub(super) turn: (T, T),
    /// Its pose's shift: a point `x` of its reference coordinates is at `R(phi_i) x + shift`.
    pub(super) shift: Vec2<T>,
    /// `p_i`.
    pub(super) centre: Vec2<T>,
    /// `q_i = p_i - c`.
    pub(super) arm: Vec2<T>,
}

/// The map's intermediates and results at one `r` (of each lane), sized for one tree.
#[derive(Debug, Clone, Default)]
pub(super) struct MapBuffers<T> {
    /// Per link.
    pub(super) placed: Vec<Placed<T>>,
    /// Per joint, `w_j` (a hinge's anchor) or `e_j` (a slide's direction) where the joints above put it.
    pub(super) axes: Vec<Vec2<T>>,
    /// Per pair (link, joint on its path), `L_ij`, laid out as [`PlanarTree`]'s `path_joints`.
    pub(super) levers: Vec<Vec2<T>>,
    /// `a`.
    pub(super) coupling: Vec<T>,
    /// `J`.
    pub(super) inertia: T,
}

impl<T: Lane> MapBuffers<T> {
    /// Buffers for `tree`.
    pub(super) fn new(tree: &PlanarTree) -> Self {
        let k = tree.joints();
        Self {
            placed: vec![Placed::default(); k + 1],
            axes: vec![[T::default(); 2]; k],
            levers: vec![[T::default(); 2]; tree.path_joints.len()],
            coupling: vec![T::default(); k],
            inertia: T::default(),
        }
    }

    /// Whether they are sized for `tree`.
    pub(super) fn fits(&self, tree: &PlanarTree) -> bool {
        self.placed.len() == tree.joints() + 1 && self.levers.len() == tree.path_joints.len()
    }
}

impl PlanarTree {
    /// `J(r)` and `a(r)` into `b` (resized where it does not fit the tree); `J` returned.
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 build of fly_end
    pub(super) fn map_into<T: Lane>(&self, b: &mut MapBuffers<T>, r: &[T]) -> T {
        if !b.fits(self) {
            *b = MapBuffers::new(self);
        }
        self.place(b, r);
        self.couple(b);
        b.inertia
    }

    /// `g(r, u) = (L0 - a(r) . u) / J(r)` through `b`.
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 build of fly_end
    pub(super) fn rate_into<T: Lane>(
        &self,
        b: &mut MapBuffers<T>,
        r: &[T],
        u: &[T],
        momentum: f64,
    ) -> T {
        let inertia = self.map_into(b, r);
        let transfer = (b.coupling.iter().zip(u)).fold(T::default(), |s, (&a, &u)| s + a * u);
        (T::splat(momentum) - transfer) / inertia
    }

    /// Every link's pose, centre `p_i` and arm `q_i`, every joint's axis, at `r`.
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 build of fly_end
    fn place<T: Lane>(&self, b: &mut MapBuffers<T>, r: &[T]) {
        let base = Placed {
            turn: (T::splat(1.0), T::default()),
            centre: splat(self.links[0].centre),
            ..Placed::default()
        };
        b.placed[0] = base;
        for (j, &parent) in self.parent_links.iter().enumerate() {
            b.placed[j + 1].angle = b.placed[parent].angle + T::splat(self.spins[j]) * r[j];
        }
        for (link, &spin) in b.placed[1..].iter_mut().zip(&self.spins) {
            if spin != 0.0 {
                link.turn = link.angle.cos_sin();
            }
        }
        for (j, joint) in self.joints.iter().enumerate() {
            let above = b.placed[self.parent_links[j]];
            let centre = splat(self.links[j + 1].centre);
            let link = &mut b.placed[j + 1];
            b.axes[j] = match joint.kind {
                JointKind::Hinge { anchor, .. } => {
                    // The link turns about the anchor where the joints above put it.
                    let anchor = splat(anchor);
                    let w = add(turn(above.turn, anchor), above.shift);
                    link.shift = sub(w, turn(link.turn, anchor));
                    link.centre = add(w, turn(link.turn, sub(centre, anchor)));
                    w
                }
                JointKind::Slide { direction } => {
                    let e = turn(above.turn, splat(direction));
                    link.turn = above.turn;
                    link.shift = add_scaled(above.shift, r[j], e);
                    link.centre = add(turn(link.turn, centre), link.shift);
                    e
                }
            };
        }
        let c = if self.inverse_mass == 0.0 {
            b.placed[0].centre
        } else {
            let sum = (b.placed.iter().zip(&self.weights))
                .fold([T::default(); 2], |s, (link, &m)| {
                    add_scaled(s, T::splat(m), link.centre)
                });
            scale(sum, T::splat(self.inverse_mass))
        };
        for link in &mut b.placed {
            link.arm = sub(link.centre, c);
        }
    }

    /// `J` and `a` at the placed `r`, every lever kept.
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 build of fly_end
    fn couple<T: Lane>(&self, b: &mut MapBuffers<T>) {
        for (a, &spin_inertia) in b.coupling.iter_mut().zip(&self.spin_inertias) {
            *a = T::splat(spin_inertia);
        }
        let mut spread = T::default();
        for (i, &m) in self.weights.iter().enumerate() {
            let (link, m) = (b.placed[i], T::splat(m));
            spread += m * dot(link.arm, link.arm);
            let (start, path) = self.path(i);
            for (lever, &j) in b.levers[start..].iter_mut().zip(path) {
                let axis = b.axes[j];
                *lever = match self.joints[j].kind {
                    JointKind::Hinge { .. } => {
                        scale(quarter(sub(link.centre, axis)), T::splat(self.spins[j]))
                    }
                    JointKind::Slide { .. } => axis,
                };
                b.coupling[j] += m * cross(link.arm, *lever);
            }
        }
        b.inertia = T::splat(self.total_inertia) + spread;
    }
}
