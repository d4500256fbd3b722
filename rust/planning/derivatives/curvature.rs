//! The exact Hessian of `theta(T)` in the knot values, in one pass over the RK4 steps (SPEC "Structure worth
//! exploiting").
//!
//! `theta` never feeds back into Eq. 3: its rate `g(l, u1) = (L0 - J u1) / (I + J)`, `J = m (l + d)^2`, depends
//! on `l` and `u1` alone, and RK4's stage values of both are linear in `lambda` (`l` follows Simpson's rule on
//! `u2`, whatever the basis). So RK4's `theta(T)` is the fixed weighted sum `sum_s w_s g(l_s, u1_s)` over the
//! stages, and its Hessian is `sum_s w_s (g_ll a_s a_s^T + g_lu (a_s b_s^T + b_s a_s^T))` with
//! `a_s = dl_s / dlambda` (the `u2` half) and `b_s = du1_s / dlambda` (the `u1` half); `g_uu = 0`. One pass
//! costs about one sensitivity integration, against one per entry of `lambda` for differences of gradients,
//! and yields the gradient (the forward sensitivities) along the way.

use nalgebra::{DMatrix, Vector2};

use crate::dynamics::model::BodyRate;
use crate::dynamics::multibody::RateJet;

use crate::error::Result;
use crate::planning::derivatives::sensitivity::grid;
use crate::planning::problem::objective::Planner;

/// One RK4 stage of `theta`: `(phi(t_s), u(t_s), the stage's (psi, l) offset from the step's start, the
/// basis of that offset, its factor, weight)`.
type Stage<'a> = (
    &'a [f64],
    Vector2<f64>,
    Vector2<f64>,
    Option<&'a [f64]>,
    f64,
    f64,
);

/// The exact derivatives of RK4's `q(T)` at `lambda`, from one pass over the steps.
#[derive(Debug, Clone, PartialEq)]
pub struct Derivatives {
    /// `dq(T) / dlambda`, `3 x D`, rows `(psi, l, theta)`: the forward sensitivities of [`jacobian`].
    ///
    /// [`jacobian`]: crate::planning::derivatives::sensitivity::jacobian
    pub jacobian: DMatrix<f64>,
    /// `d^2 theta(T) / dlambda^2`, `D x D`.
    pub theta_hessian: DMatrix<f64>,
}

/// `w (x y^T + y x^T)` added into `m`.
fn add_symmetric(m: &mut DMatrix<f64>, w: f64, x: &[f64], y: &[f64]) {
    for p in 0..x.len() {
        for q in 0..x.len() {
            m[(p, q)] += w * (x[p] * y[q] + y[p] * x[q]);
        }
    }
}

/// `dq(T) / dlambda` and `d^2 theta(T) / dlambda^2` at `lambda` in one pass, exactly for RK4 on the step grid
/// the planner uses there (for the adaptive integrator, the grid of its accepted steps, frozen): `psi` and `l`
/// follow Simpson's rule on the controls (linear rows), `theta`'s gradient is `sum_s w_s g_x A_s` and its
/// Hessian `sum_s w_s A_s^T g_xx A_s`, `A_s` the stage's linear map from `lambda` to `x = (psi, l, u1, u2)`.
/// For Eq. 3 only `l` and `u1` count (`g_uu = 0`); the whole robot's map adds the terms in `psi` and `u2`.
pub fn derivatives(planner: &Planner, lambda: &[f64]) -> Result<Derivatives> {
    planner.check_params(lambda)?;
    let grid = grid(planner, lambda)?;
    let rate = *planner.body_rate();
    let built = matches!(rate, BodyRate::Built(_));
    let basis = planner.basis();
    let n = basis.len();
    let (v1, v2) = planner.split(lambda);
    let mut sums = Sums::new(n);
    // psi and l and their gradients at the current step's start.
    let mut position = planner.problem().start.xy();
    let mut a = vec![0.0; n];
    let mut psi = vec![0.0; n];
    let (mut phi0, mut phi_half, mut phi1) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let (mut a_s, mut b_s, mut p_s) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for (i, times) in grid.iter().enumerate() {
        let pair = basis.pair(v1, v2, i);
        for w in times.windows(2) {
            let (t, h) = (w[0], w[1] - w[0]);
            basis.values_in(i, t, &mut phi0);
            basis.values_in(i, t + 0.5 * h, &mut phi_half);
            basis.values_in(i, t + h, &mut phi1);
            let (u0, uh, u1) = (pair.at(t), pair.at(t + 0.5 * h), pair.at(t + h));
            // RK4's four stages: the basis at the stage time and u there; the stage's offset of (psi, l), the
            // basis its gradient adds and that basis's factor; the stage's weight.
            let stages: [Stage<'_>; 4] = [
                (&phi0, u0, Vector2::zeros(), None, 0.0, 1.0),
                (&phi_half, uh, 0.5 * h * u0, Some(&phi0), 0.5 * h, 2.0),
                (&phi_half, uh, 0.5 * h * uh, Some(&phi_half), 0.5 * h, 2.0),
                (&phi1, u1, h * uh, Some(&phi_half), h, 1.0),
            ];
            for (phi_u, speed, offset, phi_l, scale, weight) in stages {
                let here = position + offset;
                for j in 0..n {
                    let step = phi_l.map_or(0.0, |p| scale * p[j]);
                    a_s[j] = a[j] + step;
                    p_s[j] = psi[j] + step;
                    b_s[j] = phi_u[j];
                }
                let jet = rate.jet(here.x, here.y, speed.x, speed.y);
                sums.add(&jet, h / 6.0 * weight, (&a_s, &b_s, &p_s), built);
            }
            // Simpson's rule on u: RK4's psi and l at the next step's start, and their gradients.
            position += h / 6.0 * (u0 + 4.0 * uh + u1);
            for j in 0..n {
                let simpson = h / 6.0 * (phi0[j] + 4.0 * phi_half[j] + phi1[j]);
                a[j] += simpson;
                psi[j] += simpson;
            }
        }
    }
    Ok(sums.derivatives(&psi, &a))
}

/// What [`derivatives`] sums over RK4's stages: `theta(T)`'s gradient and the blocks of its Hessian.
struct Sums {
    /// The u2-u2 block (g_ll), the u1-u2 block (g_lu) and, for the whole robot, the u1-u1 block.
    hll: DMatrix<f64>,
    hul: DMatrix<f64>,
    huu: DMatrix<f64>,
    /// theta's gradient in u1 and u2.
    theta_u1: Vec<f64>,
    theta_u2: Vec<f64>,
}

impl Sums {
    /// Nothing summed yet, for `n` values per control.
    fn new(n: usize) -> Self {
        Self {
            hll: DMatrix::zeros(n, n),
            hul: DMatrix::zeros(n, n),
            huu: DMatrix::zeros(n, n),
            theta_u1: vec![0.0; n],
            theta_u2: vec![0.0; n],
        }
    }

    /// Adds one stage of weight `w`, where the rate's jet is `jet` and the gradients of `l`, `u` and `psi` at
    /// the stage are `(a_s, b_s, p_s)`; `built` for the whole robot's map, whose terms in `psi` and `u2` Eq. 3
    /// lacks.
    fn add(
        &mut self,
        jet: &RateJet,
        w: f64,
        (a_s, b_s, p_s): (&[f64], &[f64], &[f64]),
        built: bool,
    ) {
        let n = a_s.len();
        let [g_psi, g_l, g_u, g_u2] = jet.gradient;
        let g = jet.hessian;
        let (g_ll, g_lu) = (g[1][1], g[1][2]);
        for j in 0..n {
            self.theta_u2[j] += w * g_l * a_s[j];
            self.theta_u1[j] += w * g_u * b_s[j];
        }
        for p in 0..n {
            for q in 0..n {
                self.hll[(p, q)] += w * g_ll * a_s[p] * a_s[q];
                self.hul[(p, q)] += w * g_lu * b_s[p] * a_s[q];
            }
        }
        if built {
            // u1 = phi and u2 = phi at the stage: b_s serves both halves.
            for j in 0..n {
                self.theta_u1[j] += w * g_psi * p_s[j];
                self.theta_u2[j] += w * g_u2 * b_s[j];
            }
            for p in 0..n {
                for q in 0..n {
                    self.huu[(p, q)] += w * g[0][0] * p_s[p] * p_s[q];
                    self.hul[(p, q)] += w
                        * (g[0][1] * p_s[p] * a_s[q]
                            + g[0][3] * p_s[p] * b_s[q]
                            + g[2][3] * b_s[p] * b_s[q]);
                }
            }
            add_symmetric(&mut self.huu, w * g[0][2], p_s, b_s);
            add_symmetric(&mut self.hll, w * g[1][3], a_s, b_s);
        }
    }

    /// The derivatives summed, with `psi`'s and `l`'s rows (`psi`, `a`) of the Jacobian.
    fn derivatives(self, psi: &[f64], a: &[f64]) -> Derivatives {
        let n = psi.len();
        let mut hessian = DMatrix::zeros(2 * n, 2 * n);
        hessian.view_mut((0, 0), (n, n)).copy_from(&self.huu);
        hessian.view_mut((n, n), (n, n)).copy_from(&self.hll);
        hessian.view_mut((0, n), (n, n)).copy_from(&self.hul);
        hessian
            .view_mut((n, 0), (n, n))
            .copy_from(&self.hul.transpose());
        let mut jacobian = DMatrix::zeros(3, 2 * n);
        for j in 0..n {
            jacobian[(0, j)] = psi[j];
            jacobian[(1, n + j)] = a[j];
            jacobian[(2, j)] = self.theta_u1[j];
            jacobian[(2, n + j)] = self.theta_u2[j];
        }
        Derivatives {
            jacobian,
            theta_hessian: hessian,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::ode::Accuracy;
    use crate::planning::derivatives::sensitivity::jacobian;
    use crate::planning::derivatives::sensitivity::tests::built_robot;
    use crate::planning::problem::definition::Problem;

    fn check(problem: Problem, tolerance: f64) {
        let planner = Planner::new(problem).unwrap();
        let pattern = [0.1, -0.3, 0.25, -0.2, 0.05, 0.2, -0.1, 0.15];
        let lambda: Vec<f64> = (0..planner.dimension()).map(|k| pattern[k % 8]).collect();
        let exact = derivatives(&planner, &lambda).unwrap().theta_hessian;
        let h = 1e-5;
        for k in 0..lambda.len() {
            let (mut up, mut down) = (lambda.clone(), lambda.clone());
            up[k] += h;
            down[k] -= h;
            let fd = (jacobian(&planner, &up).unwrap().row(2)
                - jacobian(&planner, &down).unwrap().row(2))
                / (2.0 * h);
            for c in 0..lambda.len() {
                assert!(
                    (fd[c] - exact[(k, c)]).abs() < tolerance,
                    "({k}, {c}): differences {} vs exact {}",
                    fd[c],
                    exact[(k, c)]
                );
            }
        }
    }

    #[test]
    fn its_jacobian_is_the_forward_sensitivities() {
        for problem in [
            Problem::default(),
            Problem {
                robot: built_robot(),
                ..Problem::default()
            },
            Problem {
                robot: crate::Robot {
                    momentum: 0.4,
                    ..crate::Robot::default()
                },
                accuracy: Accuracy::Tolerance(1e-9),
                ..Problem::default()
            },
        ] {
            let planner = Planner::new(problem).unwrap();
            let lambda = [0.1, -0.3, 0.25, -0.2, 0.05, 0.2, -0.1, 0.15];
            let one_pass = derivatives(&planner, &lambda).unwrap().jacobian;
            let forward = jacobian(&planner, &lambda).unwrap();
            assert!(
                (one_pass - &forward).amax() < 1e-13 * forward.amax(),
                "{forward}"
            );
        }
    }

    #[test]
    fn matches_differences_of_the_exact_gradient() {
        check(Problem::default(), 1e-8);
        check(
            Problem {
                robot: crate::Robot {
                    momentum: -0.6,
                    ..crate::Robot::default()
                },
                accuracy: Accuracy::Steps(37),
                ..Problem::default()
            },
            1e-8,
        );
        check(
            Problem {
                robot: built_robot(),
                ..Problem::default()
            },
            1e-8,
        );
        check(
            Problem {
                robot: built_robot(),
                basis: crate::BasisKind::Fourier { harmonics: 1 },
                ..Problem::default()
            },
            1e-8,
        );
        check(
            Problem {
                basis: crate::BasisKind::Fourier { harmonics: 1 },
                robot: crate::Robot {
                    limits: crate::dynamics::limits::Limits::NONE,
                    ..crate::Robot::default()
                },
                ..Problem::default()
            },
            1e-8,
        );
    }
}
