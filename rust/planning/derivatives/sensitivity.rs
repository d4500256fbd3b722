//! Forward sensitivities of the final state: the `3 x D` matrix `dq(T) / dlambda`.
//!
//! The variational equations of Eq. 3 are integrated alongside the state by the same RK4 steps. For a fixed
//! step grid this is exactly the derivative of the discrete RK4 map (RK4 commutes with differentiation), so
//! the polish's Newton steps see the same function the objective evaluates. For the adaptive integrator the
//! grid of accepted steps at `lambda` is reused as a fixed grid, which is accurate to the tolerance.

use nalgebra::{DMatrix, Vector3};

use crate::dynamics::ode::{steps_in, Accuracy};
use crate::error::Result;
use crate::planning::problem::objective::Planner;

/// The step boundaries of each knot interval used by `planner` at `lambda`.
pub(crate) fn grid(planner: &Planner, lambda: &[f64]) -> Result<Vec<Vec<f64>>> {
    let knots = planner.basis().breakpoints();
    let n = knots.len() - 1;
    match planner.problem().accuracy {
        Accuracy::Steps(steps) => Ok((0..n)
            .map(|i| {
                let here = steps_in(steps, n, i);
                let h = (knots[i + 1] - knots[i]) / here as f64;
                (0..=here)
                    .map(|k| {
                        if k == here {
                            knots[i + 1]
                        } else {
                            knots[i] + k as f64 * h
                        }
                    })
                    .collect()
            })
            .collect()),
        Accuracy::Tolerance(_) => {
            let mut times = vec![Vec::new(); n];
            let mut interval = 0;
            let mut first = true;
            times[0].push(knots[0]);
            planner.integrate(lambda, &mut |t, _, _| {
                // The first call reports the start, already recorded.
                if std::mem::take(&mut first) {
                    return;
                }
                times[interval].push(t);
                if t >= knots[interval + 1] && interval + 1 < n {
                    interval += 1;
                    times[interval].push(t);
                }
            })?;
            Ok(times)
        }
    }
}

/// `dq(T) / dlambda` at `lambda`, rows `(psi, l, theta)`, columns the entries of `lambda`.
pub fn jacobian(planner: &Planner, lambda: &[f64]) -> Result<DMatrix<f64>> {
    planner.check_params(lambda)?;
    let grid = grid(planner, lambda)?;
    let rate = *planner.body_rate();
    let basis = planner.basis();
    let n = basis.len();
    let dimension = 2 * n;
    let (v1, v2) = planner.split(lambda);
    // The augmented state: q, then the rows dpsi/dlambda, dl/dlambda, dtheta/dlambda.
    let size = 3 + 3 * dimension;
    let mut z = vec![0.0; size];
    z[..3].copy_from_slice(planner.problem().start.as_slice());
    let mut stage = vec![vec![0.0; size]; 4];
    let mut trial = vec![0.0; size];
    let mut phi = vec![0.0; n];
    for (i, times) in grid.iter().enumerate() {
        let pair = basis.pair(v1, v2, i);
        // z' = F(t, z): Eq. 3 and its variational equations.
        let mut rhs = |t: f64, z: &[f64], out: &mut [f64]| {
            basis.values_in(i, t, &mut phi);
            let u = pair.at(t);
            let (u1, u2) = (u.x, u.y);
            let (value, [rate_psi, rate_l, rate_u1, rate_u2]) = rate.gradient(z[0], z[1], u1, u2);
            out[..3].copy_from_slice(&[u1, u2, value]);
            let (rows, rest) = out[3..].split_at_mut(dimension);
            let (row_l, row_theta) = rest.split_at_mut(dimension);
            let s_psi = &z[3..3 + dimension];
            let s_l = &z[3 + dimension..3 + 2 * dimension];
            for k in 0..dimension {
                let (dpsi, dl) = if k < n {
                    (phi[k], 0.0)
                } else {
                    (0.0, phi[k - n])
                };
                rows[k] = dpsi;
                row_l[k] = dl;
                // The terms of psi and u2 vanish for Eq. 3, and are added last so that its sum stays as it was.
                row_theta[k] =
                    rate_l * s_l[k] + rate_u1 * dpsi + (rate_psi * s_psi[k] + rate_u2 * dl);
            }
        };
        for w in times.windows(2) {
            let (t, h) = (w[0], w[1] - w[0]);
            let [k1, k2, k3, k4] = &mut stage[..] else {
                unreachable!("four stages")
            };
            rhs(t, &z, k1);
            for ((x, z), k) in trial.iter_mut().zip(&z).zip(k1.iter()) {
                *x = z + 0.5 * h * k;
            }
            rhs(t + 0.5 * h, &trial, k2);
            for ((x, z), k) in trial.iter_mut().zip(&z).zip(k2.iter()) {
                *x = z + 0.5 * h * k;
            }
            rhs(t + 0.5 * h, &trial, k3);
            for ((x, z), k) in trial.iter_mut().zip(&z).zip(k3.iter()) {
                *x = z + h * k;
            }
            rhs(t + h, &trial, k4);
            for (m, z) in z.iter_mut().enumerate() {
                *z += (k1[m] + (k2[m] + k3[m]) * 2.0 + k4[m]) * (h / 6.0);
            }
        }
    }
    Ok(DMatrix::from_row_slice(3, dimension, &z[3..]))
}

/// `q(T)` and `dq(T) / dlambda` at `lambda`.
pub fn linearize(planner: &Planner, lambda: &[f64]) -> Result<(Vector3<f64>, DMatrix<f64>)> {
    Ok((planner.final_state(lambda)?, jacobian(planner, lambda)?))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::planning::problem::definition::Problem;

    /// A robot with every part of the whole robot's momentum map at work.
    pub(crate) fn built_robot() -> crate::Robot {
        crate::Robot {
            momentum: 0.2,
            links: crate::dynamics::multibody::Links {
                body_mass: 20.0,
                hip: [0.1, -0.04],
                thigh_mass: 3.0,
                thigh_inertia: 0.05,
                thigh_com: [0.25, 0.02],
                foot_inertia: 0.01,
            },
            limits: crate::dynamics::limits::Limits::NONE,
            ..crate::Robot::default()
        }
    }

    fn check(problem: Problem, tolerance: f64) {
        let planner = Planner::new(problem).unwrap();
        let lambda = [0.1, -0.3, 0.25, -0.2, 0.05, 0.2, -0.1, 0.15];
        let jac = jacobian(&planner, &lambda).unwrap();
        let h = 1e-6;
        for k in 0..lambda.len() {
            let (mut up, mut down) = (lambda, lambda);
            up[k] += h;
            down[k] -= h;
            let fd = (planner.final_state(&up).unwrap() - planner.final_state(&down).unwrap())
                / (2.0 * h);
            for r in 0..3 {
                assert!(
                    (fd[r] - jac[(r, k)]).abs() < tolerance,
                    "row {r} col {k}: fd {} vs {}",
                    fd[r],
                    jac[(r, k)]
                );
            }
        }
    }

    #[test]
    fn matches_central_differences_fixed_step() {
        check(Problem::default(), 1e-8);
        check(
            Problem {
                robot: crate::Robot {
                    momentum: 0.7,
                    ..crate::Robot::default()
                },
                ..Problem::default()
            },
            1e-8,
        );
    }

    #[test]
    fn matches_central_differences_for_the_whole_robot() {
        check(
            Problem {
                robot: built_robot(),
                ..Problem::default()
            },
            1e-8,
        );
    }

    #[test]
    fn matches_central_differences_adaptive() {
        check(
            Problem {
                accuracy: Accuracy::Tolerance(1e-12),
                ..Problem::default()
            },
            1e-6,
        );
    }
}
