//! The planner's masses and inertias fitted to the flight: the angular momentum is conserved, so the links'
//! masses and inertias that make the measured momentum constant over the ticks make a tree that moves as the
//! robot does (up to one common factor, which no motion shows: the base's mass is kept).
//!
//! With the model's masses off, the per-tick estimate `J(r) theta' + a(r) . u` swings with the joints' rates
//! (`examples/diver.xml` with its arms 10% heavy: from 4.35 to 5.07 to 19.8 where the true momentum stays at
//! 4.23), and each replan plans with a momentum and a map that the next ticks contradict; the last replans,
//! with the least time left, ask the lagging servos for ever faster corrections and the body lands 1.9 deg
//! off. Each tick's measurement fixes the momentum as a function of a scale on each link's mass and one on
//! its inertia, `x = (s, sigma)` ([`LinkMomenta`]); the fit is the least-squares spread of those momenta over
//! the ticks,
//!
//! ```text
//! min_x  sum_t dt_t (L_t(x) - Lbar(x))^2 + lambda |x - 1|^2,    Lbar(x) = sum_t dt_t L_t(x) / sum_t dt_t
//! ```
//!
//! one Gauss-Newton step per tick from the last tick's scales (the problem is nearly linear in `x`), with
//! the prior `lambda` ([`PRIOR_TIME`]) holding the model's own masses until the joints move. A flight need
//! not show every scale apart (a link's mass against its inertia, where it turns about a point near its own
//! centre), but the tree they make turns the body as the robot does: on the example trees 10% heavy in any one
//! link, every flight lands (`benches/tree_replan.md`), the fitted tree's body rate within 2e-3 of the truth's
//! largest at any joint positions and rates (the model's 1-4% off). One scale per link on both (a heavy link of
//! the same shape) found the heavy link's `1/1.1` within 1.3% but fell short where a link's mass and inertia
//! are off apart: with every link's mass and inertia off by up to 10% each, independently, 7 of 8 flights of
//! 0.4 s landed within 0.1 deg and 2e-3 (the diver 0.104 deg off), 8 of 8 with a scale on each, 3 of 8
//! without the fit.

use nalgebra::{DMatrix, DVector};

use crate::dynamics::tree::LinkMomenta;

/// The prior's weight, `lambda / J(r_0)^2` (s): as much as a second of ticks whose momenta spread by
/// `J(r_0)` times 1e-3 rad/s per unit of scale, ten times a body rate's noise of 1e-4 rad/s. Joints at rest
/// (whose ticks read the same momentum at any scale) leave the model's masses as they are; a joint swinging a
/// link at a few rad/s outweighs the prior within ticks, and its bias on the scales stays below 1e-3 on the
/// example trees (measured: 1e-3 s biases the knee leg's thigh by 8%, 1e-5 s by 1.6%, 1e-6 s by 0.2%).
pub const PRIOR_TIME: f64 = 1e-6;

/// The scales a fit may reach, a factor of two either way of the model's masses: beyond them the model is
/// not a model of the robot, and the fit's noise is kept from reaching a massless link.
pub const SCALE_RANGE: (f64, f64) = (0.5, 2.0);

/// The least-squares fit of the links' mass and inertia scales, and the momentum they give.
#[derive(Debug, Clone)]
pub struct MassFit {
    /// Each tick's time weight and features.
    ticks: Vec<(f64, LinkMomenta)>,
    /// Per link, the base first, the scale on its mass (the base's always 1), then per link the scale on its
    /// inertia: the scales the momentum is the mean at.
    scales: Vec<f64>,
    /// The scales one Gauss-Newton step on from `scales`, which the next tick starts from (so that each tick
    /// passes over the ticks once: its momentum and its step at the same scales).
    next: Vec<f64>,
    /// `lambda`.
    prior: f64,
    /// `Lbar` at the scales, `None` before any tick.
    momentum: Option<f64>,
}

impl MassFit {
    /// A fit of `links` links' mass and inertia scales, the prior's weight set by `inertia`, the model's `J`
    /// at the start.
    pub fn new(links: usize, inertia: f64) -> Self {
        Self {
            ticks: Vec::new(),
            scales: vec![1.0; 2 * links],
            next: vec![1.0; 2 * links],
            prior: PRIOR_TIME * inertia * inertia,
            momentum: None,
        }
    }

    /// The links' scales fitted so far: on their masses (the base's 1), then on their inertias.
    pub fn scales(&self) -> &[f64] {
        &self.scales
    }

    /// The momentum the ticks so far give at the fitted scales, their weighted mean; `None` before a tick
    /// that stands for some time.
    pub fn momentum(&self) -> Option<f64> {
        self.momentum
    }

    /// Adds a tick's features, weighted by the time `dt` (s) it stands for, takes the scales the last tick's
    /// Gauss-Newton step reached, the ticks' mean momentum there, and the step from there for the next tick.
    pub fn add(&mut self, dt: f64, features: LinkMomenta) {
        self.ticks.push((dt, features));
        self.scales.clone_from(&self.next);
        let count = self.scales.len();
        // Every scale but the base's mass: a common factor on every mass and inertia shows in no motion.
        let free = count - 1;
        // One pass: the weighted sums of L, of dL/ds over the free scales and of their products.
        let (mut weight, mut mean) = (0.0, 0.0);
        let mut slope: DVector<f64> = DVector::zeros(free);
        let mut outer: DMatrix<f64> = DMatrix::zeros(free, free);
        let mut cross: DVector<f64> = DVector::zeros(free);
        let mut gradient = vec![0.0; count];
        for (w, tick) in &self.ticks {
            let l = tick.momentum_into(&self.scales, &mut gradient);
            let g = &gradient[1..];
            weight += w;
            mean += w * l;
            for i in 0..free {
                slope[i] += w * g[i];
                cross[i] += w * l * g[i];
                for j in 0..=i {
                    outer[(i, j)] += w * g[i] * g[j];
                }
            }
        }
        if weight <= 0.0 {
            // Ticks that stand for no time (the first at the flight's start) weigh nothing: no fit yet.
            return;
        }
        mean /= weight;
        slope /= weight;
        // sum_t w (g_t - gbar)(g_t - gbar)^T and sum_t w (g_t - gbar)(L_t - Lbar) from the sums, the prior's
        // terms added.
        let normal = DMatrix::from_fn(free, free, |i, j| {
            let o = if j <= i { outer[(i, j)] } else { outer[(j, i)] };
            o - weight * slope[i] * slope[j] + if i == j { self.prior } else { 0.0 }
        });
        let offsets = DVector::from_iterator(free, self.scales[1..].iter().map(|s| s - 1.0));
        let residual = cross - (weight * mean) * &slope + self.prior * offsets;
        self.momentum = Some(mean);
        let Some(step) = normal.cholesky().map(|c| c.solve(&residual)) else {
            return;
        };
        for ((next, s), d) in self.next[1..]
            .iter_mut()
            .zip(&self.scales[1..])
            .zip(step.iter())
        {
            *next = (s - d).clamp(SCALE_RANGE.0, SCALE_RANGE.1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::tree::{JointKind, Link, PlanarTree, TreeJoint};

    /// A body with a thigh on a hip and a shank on a knee, as `examples/knee_leg.xml`.
    fn knee_leg(thigh: f64) -> PlanarTree {
        let hinge = |parent, anchor| TreeJoint {
            parent,
            kind: JointKind::Hinge { anchor, sign: 1.0 },
        };
        let link = |mass: f64, inertia: f64, centre| Link {
            mass,
            inertia,
            centre,
        };
        PlanarTree::new(
            vec![hinge(None, [-0.06, 0.0]), hinge(Some(0), [-0.28, 0.0])],
            vec![
                link(6.0, 0.05, [0.0, 0.0]),
                link(thigh, 0.005 * thigh, [-0.17, 0.0]),
                link(0.7, 0.004, [-0.42, 0.0]),
            ],
        )
        .expect("a tree")
    }

    #[test]
    fn finds_the_heavy_link_from_a_motion_that_conserves_the_true_momentum() {
        // The truth's thigh weighs 1 kg, the model's 1.1: the truth's body turns as its momentum says.
        let (truth, model) = (knee_leg(1.0), knee_leg(1.1));
        let (inertia, _) = model.momentum_map(&[0.0, -0.8]);
        let mut fit = MassFit::new(3, inertia);
        let momentum = 0.05;
        for n in 0..100 {
            let t = 0.002 * f64::from(n + 1);
            let r = [0.3 * (6.0 * t).sin(), -0.8 + 0.4 * (1.0 - (9.0 * t).cos())];
            let u = [1.8 * (6.0 * t).cos(), 3.6 * (9.0 * t).sin()];
            let theta_rate = truth.rate(&r, &u, momentum);
            fit.add(
                0.002,
                model
                    .link_momenta(&r, &u, theta_rate)
                    .expect("a finite base"),
            );
        }
        // The fitted tree turns the body as the truth does wherever the joints go (only the ratios of the
        // masses and inertias show, and not every one of them in a motion this short), where the model 10%
        // heavy turns it 2% off.
        let (s, m) = (fit.scales(), fit.momentum().expect("ticks"));
        let fitted = model.scaled(s).expect("a tree");
        for (r, u) in [([0.2, -1.1], [2.0, -3.0]), ([-0.3, -0.4], [-1.0, 2.5])] {
            let rate = truth.rate(&r, &u, momentum);
            let error = (fitted.rate(&r, &u, m) - rate).abs();
            assert!(error < 1e-3 * rate.abs(), "{s:?}: {error} of {rate}");
            assert!((model.rate(&r, &u, momentum) - rate).abs() > 1e-2 * rate.abs());
        }
    }

    #[test]
    fn joints_at_rest_keep_the_models_masses() {
        let model = knee_leg(1.1);
        let mut fit = MassFit::new(3, 0.2);
        // A tick at the flight's start stands for no time: no momentum yet.
        fit.add(
            0.0,
            model
                .link_momenta(&[0.1, -0.5], &[0.0, 0.0], 0.3)
                .expect("a finite base"),
        );
        assert!(fit.momentum().is_none());
        for _ in 0..20 {
            let features = model
                .link_momenta(&[0.1, -0.5], &[0.0, 0.0], 0.3)
                .expect("a finite base");
            fit.add(0.002, features);
        }
        // Every tick reads the same momentum at any scale: only rounding moves them.
        assert!(
            fit.scales().iter().all(|s| (s - 1.0).abs() < 1e-9),
            "{:?}",
            fit.scales()
        );
    }
}
