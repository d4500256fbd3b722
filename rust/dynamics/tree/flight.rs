//! A tree's flight under spline controls (SPEC, "Any planar tree"): each joint's rate `u_j(t)` is a natural
//! cubic spline with zero ends through its `N - 1` free knot values (`lambda_j`, one joint's after the other),
//! and RK4 integrates `q = (r, theta)` with `q' = (u(t), g(r, u(t)))`.
//!
//! `theta` never feeds back, so every RK4 stage's joint positions and rates are linear in `lambda`: `r_s =
//! r_0 + A_s lambda`, `u_s = B_s lambda` (RK4 integrates `r' = u(t)` by Simpson's rule, exactly for a cubic
//! within a step). `theta(T) = theta_0 + sum_s w_s g(r_s, u_s)`, a weighted sum over the stages, whose exact
//! gradient is `sum_s w_s [A_s; B_s]^T grad g` and exact Hessian `sum_s w_s [A_s; B_s]^T (hess g) [A_s; B_s]`,
//! in one pass.

use nalgebra::{DMatrix, DVector};

use super::PlanarTree;
use crate::controls::basis::SplineBasis;
use crate::error::{finite, HoprsError, Result};

/// A flight's end and the exact derivatives of its body angle.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeFlight {
    /// `r(T)` then `theta(T)`.
    pub final_state: Vec<f64>,
    /// `d theta(T) / d lambda`.
    pub gradient: DVector<f64>,
    /// `d2 theta(T) / d lambda2`, where asked for.
    pub hessian: Option<DMatrix<f64>>,
    /// `integral_0^T |u|^2 dt`, exact.
    pub energy: f64,
}

/// The motion of a tree under controls, sampled.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeMotion {
    /// The sample times.
    pub times: Vec<f64>,
    /// Per sample, `r` then `theta`.
    pub states: Vec<Vec<f64>>,
    /// Per sample, `u`.
    pub rates: Vec<Vec<f64>>,
}

/// A tree, its controls and its start: what a flight needs.
#[derive(Debug, Clone)]
pub struct TreeControls<'a> {
    /// The tree.
    pub tree: &'a PlanarTree,
    /// The spline basis of every joint's rate.
    pub basis: &'a SplineBasis,
    /// `lambda`: `k (N - 1)` knot values, joint after joint.
    pub values: &'a [f64],
    /// `q_0 = (r_0, theta_0)`.
    pub start: &'a [f64],
    /// `L0`, the angular momentum about the centre of mass.
    pub momentum: f64,
}

/// Most RK4 steps of one flight.
const MAX_STEPS: usize = 10_000_000;

/// Most knot intervals: as a problem's (the basis and `theta(T)`'s Hessian grow with their square).
pub const MAX_INTERVALS: usize = 1000;

impl TreeControls<'_> {
    /// Checks the lengths and values against the tree and the basis, and `steps`.
    pub fn check(&self, steps: usize) -> Result<()> {
        let k = self.tree.joints();
        crate::error::finite_slice("params", self.values, k * self.basis.len())?;
        crate::error::finite_slice("start", self.start, k + 1)?;
        finite("momentum", self.momentum)?;
        if steps == 0 || steps > MAX_STEPS {
            return Err(HoprsError::invalid(
                "steps",
                &format!("an integer in [1, {MAX_STEPS}]"),
                steps,
            ));
        }
        Ok(())
    }

    fn joints(&self) -> usize {
        self.tree.joints()
    }

    /// `u(t)` and the basis values `phi(t)` (the same for every joint).
    fn rates_at(&self, t: f64, phi: &mut [f64]) -> Vec<f64> {
        self.basis.values_at(t, phi);
        let n = phi.len();
        (0..self.joints())
            .map(|j| {
                self.values[j * n..(j + 1) * n]
                    .iter()
                    .zip(phi.iter())
                    .map(|(v, p)| v * p)
                    .sum()
            })
            .collect()
    }

    /// The flight's end by `steps` RK4 steps, with `theta(T)`'s exact gradient and (where `hessian`) Hessian.
    pub fn fly(&self, steps: usize, hessian: bool) -> TreeFlight {
        let (k, n) = (self.joints(), self.basis.len());
        let d = k * n;
        let duration = *self.basis.knots().last().unwrap_or(&0.0);
        let h = duration / steps as f64;
        let mut r: Vec<f64> = self.start[..k].to_vec();
        // dr/dlambda: joint j's row has its own n columns only, the same for every joint: one row kept.
        let mut dr = vec![0.0; n];
        let mut theta = self.start[k];
        let mut gradient = DVector::zeros(d);
        let mut hess = hessian.then(|| DMatrix::zeros(d, d));
        let mut phi = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        for step in 0..steps {
            let t = step as f64 * h;
            let u0 = self.rates_at(t, &mut phi[0]);
            let um = self.rates_at(t + 0.5 * h, &mut phi[1]);
            let u1 = self.rates_at(t + h, &mut phi[2]);
            // The stages' (r, u) and their rows in lambda: r_s = r + c_s u(.), dr_s = dr + c_s phi(.).
            let stages = [
                (0.0, None, 0, 1.0),
                (0.5 * h, Some(0), 1, 2.0),
                (0.5 * h, Some(1), 1, 2.0),
                (h, Some(1), 2, 1.0),
            ];
            for (c, by, at, w) in stages {
                let us = [&u0, &um, &u1][at];
                let rs: Vec<f64> = match by {
                    None => r.clone(),
                    Some(b) => {
                        let ub = [&u0, &um][b];
                        r.iter().zip(ub).map(|(r, u)| r + c * u).collect()
                    }
                };
                let drs: Vec<f64> = match by {
                    None => dr.clone(),
                    Some(b) => dr.iter().zip(&phi[b]).map(|(a, p)| a + c * p).collect(),
                };
                let weight = w * h / 6.0;
                let (rate, g, hg) = if hess.is_some() {
                    let (rate, g, hg) = self.tree.rate_jet(&rs, us, self.momentum);
                    (rate, g, Some(hg))
                } else {
                    let (rate, g) = self.tree.rate_gradient(&rs, us, self.momentum);
                    (rate, g, None)
                };
                theta += weight * rate;
                accumulate(
                    &mut gradient,
                    hess.as_mut(),
                    weight,
                    &g,
                    hg.as_ref(),
                    &drs,
                    &phi[at],
                    k,
                );
            }
            for (j, rj) in r.iter_mut().enumerate() {
                *rj += h / 6.0 * (u0[j] + 4.0 * um[j] + u1[j]);
            }
            for (m, a) in dr.iter_mut().enumerate() {
                *a += h / 6.0 * (phi[0][m] + 4.0 * phi[1][m] + phi[2][m]);
            }
        }
        let mut final_state = r;
        final_state.push(theta);
        let energy = (0..k)
            .map(|j| self.basis.energy(&self.values[j * n..(j + 1) * n]))
            .sum();
        TreeFlight {
            final_state,
            gradient,
            hessian: hess,
            energy,
        }
    }

    /// The motion at `samples` equally spaced times of `[0, T]`, each reached by RK4 steps of at most `T /
    /// steps` from the one before.
    pub fn sample(&self, steps: usize, samples: usize) -> TreeMotion {
        let k = self.joints();
        let duration = *self.basis.knots().last().unwrap_or(&0.0);
        let per = steps.div_ceil(samples.saturating_sub(1).max(1)).max(1);
        let mut phi = vec![0.0; self.basis.len()];
        let mut state = self.start.to_vec();
        let mut motion = TreeMotion {
            times: Vec::with_capacity(samples),
            states: Vec::with_capacity(samples),
            rates: Vec::with_capacity(samples),
        };
        for s in 0..samples {
            let t = if samples > 1 {
                duration * s as f64 / (samples - 1) as f64
            } else {
                0.0
            };
            if s > 0 {
                let t0 = motion.times[s - 1];
                let h = (t - t0) / per as f64;
                for i in 0..per {
                    self.step(&mut state, t0 + i as f64 * h, h, &mut phi);
                }
            }
            motion.times.push(t);
            motion.states.push(state.clone());
            motion.rates.push(self.rates_at(t, &mut phi));
        }
        debug_assert_eq!(state.len(), k + 1);
        motion
    }

    /// One RK4 step of `h` from `t`.
    fn step(&self, state: &mut [f64], t: f64, h: f64, phi: &mut [f64]) {
        let k = self.joints();
        let u0 = self.rates_at(t, phi);
        let um = self.rates_at(t + 0.5 * h, phi);
        let u1 = self.rates_at(t + h, phi);
        let r = &state[..k];
        let shifted =
            |u: &[f64], c: f64| -> Vec<f64> { r.iter().zip(u).map(|(r, u)| r + c * u).collect() };
        let g1 = self.tree.rate(r, &u0, self.momentum);
        let g2 = self.tree.rate(&shifted(&u0, 0.5 * h), &um, self.momentum);
        let g3 = self.tree.rate(&shifted(&um, 0.5 * h), &um, self.momentum);
        let g4 = self.tree.rate(&shifted(&um, h), &u1, self.momentum);
        for j in 0..k {
            state[j] += h / 6.0 * (u0[j] + 4.0 * um[j] + u1[j]);
        }
        state[k] += h / 6.0 * (g1 + 2.0 * g2 + 2.0 * g3 + g4);
    }
}

/// Adds one stage's `w grad g . [A; B]` and `w [A; B]^T (hess g) [A; B]`: joint `j`'s position row is `dr`
/// and its rate row `phi`, both on its own `n` columns.
#[allow(clippy::too_many_arguments)]
fn accumulate(
    gradient: &mut DVector<f64>,
    hessian: Option<&mut DMatrix<f64>>,
    weight: f64,
    g: &DVector<f64>,
    hg: Option<&DMatrix<f64>>,
    dr: &[f64],
    phi: &[f64],
    k: usize,
) {
    let n = dr.len();
    // The stage's row of variable v (r_j for v < k, u_j for v >= k) on joint v % k's columns.
    let row = |v: usize| if v < k { dr } else { phi };
    for v in 0..2 * k {
        let (joint, values) = (v % k, row(v));
        for m in 0..n {
            gradient[joint * n + m] += weight * g[v] * values[m];
        }
    }
    let (Some(hessian), Some(hg)) = (hessian, hg) else {
        return;
    };
    for v in 0..2 * k {
        for x in 0..2 * k {
            let c = weight * hg[(v, x)];
            if c == 0.0 {
                continue;
            }
            let (a, b) = (row(v), row(x));
            let (jv, jx) = (v % k, x % k);
            // Column by column: nalgebra's matrices are column-major.
            for p in 0..n {
                let column = c * b[p];
                for m in 0..n {
                    hessian[(jv * n + m, jx * n + p)] += column * a[m];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::model::Robot;

    fn paper_tree() -> PlanarTree {
        crate::dynamics::tree::tests::paper_tree(&Robot::default())
    }

    const LAMBDA: [f64; 8] = [-0.05, -0.23, -0.26, -0.22, 0.30, 0.12, 0.03, -0.21];

    #[test]
    fn the_paper_robot_flies_as_eq_3_does() {
        let tree = paper_tree();
        let basis = SplineBasis::uniform(5.0, 5).unwrap();
        let start = [0.0, 0.0, 0.0];
        let controls = TreeControls {
            tree: &tree,
            basis: &basis,
            values: &LAMBDA,
            start: &start,
            momentum: 0.0,
        };
        let flight = controls.fly(200, false);
        let (v1, v2) = LAMBDA.split_at(4);
        let q = crate::dynamics::flight::final_state(
            &Robot::default(),
            &basis,
            v1,
            v2,
            nalgebra::Vector3::zeros(),
            200,
        );
        for (a, b) in flight.final_state.iter().zip(q.iter()) {
            assert!((a - b).abs() < 1e-13, "{a} {b}");
        }
        assert!((flight.energy - basis.energy(v1) - basis.energy(v2)).abs() < 1e-14);
        let motion = controls.sample(200, 11);
        let last = motion.states.last().unwrap();
        assert!(last
            .iter()
            .zip(&flight.final_state)
            .all(|(a, b)| (a - b).abs() < 1e-13));
        assert!(motion.rates[0]
            .iter()
            .chain(motion.rates[10].iter())
            .all(|u| u.abs() < 1e-15));
    }

    #[test]
    fn theta_derivatives_are_exact_and_rk4_converges_at_order_four() {
        let tree = paper_tree();
        let basis = SplineBasis::uniform(1.0, 5).unwrap();
        let start = [0.2, 0.1, -0.3];
        let values: Vec<f64> = LAMBDA.iter().map(|v| 3.0 * v).collect();
        let flight_of = |values: &[f64], steps| {
            TreeControls {
                tree: &tree,
                basis: &basis,
                values,
                start: &start,
                momentum: 0.4,
            }
            .fly(steps, true)
        };
        let flight = flight_of(&values, 100);
        let hessian = flight.hessian.clone().unwrap();
        // The gradient alone (the search's flight) is the same, by one order of the map fewer.
        let plain = TreeControls {
            tree: &tree,
            basis: &basis,
            values: &values,
            start: &start,
            momentum: 0.4,
        }
        .fly(100, false);
        assert!(plain.hessian.is_none());
        assert!((&plain.gradient - &flight.gradient).amax() < 1e-14);
        assert!((plain.final_state[2] - flight.final_state[2]).abs() < 1e-15);
        let h = 1e-5;
        for i in 0..values.len() {
            let (mut up, mut down) = (values.clone(), values.clone());
            up[i] += h;
            down[i] -= h;
            let (fu, fd) = (flight_of(&up, 100), flight_of(&down, 100));
            let slope = (fu.final_state[2] - fd.final_state[2]) / (2.0 * h);
            assert!(
                (slope - flight.gradient[i]).abs() < 1e-8,
                "{slope} {}",
                flight.gradient[i]
            );
            for j in 0..values.len() {
                let curve = (fu.gradient[j] - fd.gradient[j]) / (2.0 * h);
                assert!((curve - hessian[(j, i)]).abs() < 1e-7);
            }
        }
        let exact = flight_of(&values, 3200).final_state[2];
        let errors: Vec<f64> = [25, 50, 100]
            .iter()
            .map(|&s| (flight_of(&values, s).final_state[2] - exact).abs())
            .collect();
        for pair in errors.windows(2) {
            let order = (pair[0] / pair[1]).log2();
            assert!((3.7..4.3).contains(&order), "{errors:?}");
        }
    }
}
