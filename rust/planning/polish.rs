//! The polish: the exact constrained optimum of the planning problem near a start point,
//! `min E(lambda)  s.t.  q(T; lambda) = q_f`, by sequential quadratic programming.
//!
//! Each iteration linearises the terminal condition with the forward sensitivities, takes a null-space Newton
//! step on the KKT system (the energy's Hessian is the exact `2 H`; `theta(T)`'s comes from forward
//! differences of its exact gradient, recomputed only when convergence slows), and globalises it by a
//! backtracking line search on the l1 merit function `E + rho ||c||_1`, with a second-order correction
//! against the Maratos effect. It stops when the terminal residual and the KKT residual
//! `|| grad E + A^T nu ||` are both at the tolerance.

use nalgebra::{DMatrix, DVector, SymmetricEigen, Vector3};

use crate::dynamics::ode::Accuracy;
use crate::error::{HoprsError, Result};
use crate::planning::objective::Planner;
use crate::planning::sensitivity::{jacobian, linearize};

/// Stopping rule of the polish.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolishSettings {
    /// Largest terminal residual `max |q(T) - q_f|` accepted.
    pub constraint_tolerance: f64,
    /// Largest KKT residual `max |grad E + A^T nu|` accepted, relative to `max(1, |grad E|)`. With adaptive
    /// RK4 the sensitivities are those of a frozen step grid, accurate to the integrator's tolerance, so no
    /// residual below `100 x rk4_tolerance` can be certified and that is used where it is larger.
    pub kkt_tolerance: f64,
    /// Most SQP iterations.
    pub max_iterations: usize,
}

impl Default for PolishSettings {
    fn default() -> Self {
        Self {
            constraint_tolerance: 1e-12,
            kkt_tolerance: 1e-10,
            max_iterations: 100,
        }
    }
}

/// A polished motion and its optimality certificate.
#[derive(Debug, Clone, PartialEq)]
pub struct Polished {
    /// The knot values.
    pub params: Vec<f64>,
    /// Their energy.
    pub energy: f64,
    /// `q(T)`.
    pub final_state: Vector3<f64>,
    /// The multipliers `nu` of `q(T) = q_f`, with `grad E + A^T nu = 0` at the optimum.
    pub multipliers: Vector3<f64>,
    /// `max |grad E + A^T nu|` at the returned point.
    pub kkt_residual: f64,
    /// SQP iterations taken.
    pub iterations: usize,
    /// True when both residuals met their tolerances.
    pub converged: bool,
}

/// The block-diagonal Hessian half `H` of the energy `lambda^T H lambda`.
pub(crate) fn energy_matrix(planner: &Planner) -> DMatrix<f64> {
    let g = planner.basis().gram();
    let n = g.nrows();
    let mut h = DMatrix::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(g);
    h.view_mut((n, n), (n, n)).copy_from(g);
    h
}

/// `nu` minimising `|g + A^T nu|`.
fn least_squares_multipliers(a: &DMatrix<f64>, g: &DVector<f64>) -> DVector<f64> {
    let normal = a * a.transpose();
    normal
        .lu()
        .solve(&(-(a * g)))
        .unwrap_or_else(|| DVector::zeros(a.nrows()))
}

/// The Hessian of `theta(T)` at `lambda` by forward differences of its exact gradient `base` along each
/// coordinate: one sensitivity integration per entry of `lambda`.
fn theta_hessian(
    planner: &Planner,
    lambda: &DVector<f64>,
    base: &DVector<f64>,
) -> Result<DMatrix<f64>> {
    let d = lambda.len();
    let step = 1e-6 * (1.0 + lambda.amax());
    let mut hessian = DMatrix::zeros(d, d);
    let mut moved = lambda.clone();
    for k in 0..d {
        moved[k] += step;
        let row = jacobian(planner, moved.as_slice())?.row(2).transpose();
        hessian.set_column(k, &((row - base) / step));
        moved[k] = lambda[k];
    }
    Ok((&hessian + hessian.transpose()) * 0.5)
}

/// Polishes `start` into the nearest constrained optimum of `planner`'s problem.
pub fn polish(planner: &Planner, start: &[f64], settings: &PolishSettings) -> Result<Polished> {
    planner.check_params(start)?;
    let d = start.len();
    if d < 3 {
        return Err(HoprsError::invalid(
            "Problem.intervals",
            "at least 3 to polish (the terminal condition has 3 components)",
            planner.problem().intervals,
        ));
    }
    let target = planner.problem().target;
    let h = energy_matrix(planner);
    let energy = |x: &DVector<f64>| x.dot(&(&h * x));
    let residual = |x: &DVector<f64>| -> Result<Vector3<f64>> {
        Ok(planner.final_state(x.as_slice())? - target)
    };
    let mut x = DVector::from_column_slice(start);
    let mut rho = 1.0;
    let mut iterations = 0;
    let mut stalled = false;
    // theta(T)'s Hessian changes little near the optimum: it is recomputed only when the KKT residual did not
    // fall tenfold in the last iteration or the line search had to backtrack or failed: convergence then
    // goes from quadratic to fast linear, at a fraction of the cost per iteration.
    let mut curvature: Option<DMatrix<f64>> = None;
    let mut last_kkt = f64::INFINITY;
    let mut refresh = false;
    let kkt_tolerance = match planner.problem().accuracy {
        Accuracy::Tolerance(tol) => settings.kkt_tolerance.max(100.0 * tol),
        Accuracy::Steps(_) => settings.kkt_tolerance,
    };
    loop {
        let (q, a) = linearize(planner, x.as_slice())?;
        let c = DVector::from_column_slice((q - target).as_slice());
        let g = &h * &x * 2.0;
        let nu = least_squares_multipliers(&a, &g);
        let kkt = (&g + a.transpose() * &nu).amax();
        let converged =
            c.amax() <= settings.constraint_tolerance && kkt <= kkt_tolerance * g.amax().max(1.0);
        if converged || stalled || iterations >= settings.max_iterations {
            return Ok(Polished {
                energy: energy(&x),
                final_state: q,
                multipliers: Vector3::new(nu[0], nu[1], nu[2]),
                kkt_residual: kkt,
                iterations,
                converged,
                params: x.as_slice().to_vec(),
            });
        }
        iterations += 1;
        // Range and null space of A from the eigenvectors of A^T A (3 nonzero eigenvalues).
        let eigen = SymmetricEigen::new(a.transpose() * &a);
        let mut order: Vec<usize> = (0..d).collect();
        order.sort_by(|&i, &j| eigen.eigenvalues[j].total_cmp(&eigen.eigenvalues[i]));
        let y = DMatrix::from_columns(
            &order[..3]
                .iter()
                .map(|&i| eigen.eigenvectors.column(i))
                .collect::<Vec<_>>(),
        );
        let z = DMatrix::from_columns(
            &order[3..]
                .iter()
                .map(|&i| eigen.eigenvectors.column(i))
                .collect::<Vec<_>>(),
        );
        let ay = &a * &y;
        let py = ay.clone().lu().solve(&(-&c)).ok_or_else(|| {
            HoprsError::Numerical(
                "polish: the terminal condition's Jacobian is rank deficient".into(),
            )
        })?;
        let p_range = &y * py;
        // The Lagrangian's Hessian W = 2 H + nu_theta Hess theta(T): only theta(T) is nonlinear in lambda.
        let fresh = curvature.is_none() || refresh || kkt > 0.1 * last_kkt;
        if fresh {
            curvature = Some(theta_hessian(planner, &x, &a.row(2).transpose())?);
        }
        last_kkt = kkt;
        let w = &h * 2.0
            + curvature
                .as_ref()
                .map_or_else(|| DMatrix::zeros(d, d), |c| c * nu[2]);
        let zwz = z.transpose() * &w * &z;
        // Modified Newton on the null space: the reduced Hessian's eigenvalues are floored at a small positive
        // value, so the step is a descent direction even away from a minimum.
        let reduced = SymmetricEigen::new((&zwz + zwz.transpose()) * 0.5);
        let floor = 1e-8 * reduced.eigenvalues.amax().max(1.0);
        let clamped = reduced.eigenvalues.map(|e| e.max(floor));
        let rhs = -(z.transpose() * (&g + &w * &p_range));
        let pz = &reduced.eigenvectors
            * DMatrix::from_diagonal(&clamped.map(|e| 1.0 / e))
            * reduced.eigenvectors.transpose()
            * rhs;
        let p = p_range + &z * pz;
        // The l1 merit function needs a penalty above the multipliers' size.
        rho = f64::max(rho, 2.0 * nu.amax() + 1e-3);
        let merit = |x: &DVector<f64>, c: &DVector<f64>| energy(x) + rho * c.lp_norm(1);
        let here = merit(&x, &c);
        let slope = g.dot(&p) - rho * c.lp_norm(1);
        // Where the predicted decrease is below the merit's rounding, the line search cannot tell a good step
        // from a bad one: take the Newton step as it is (it is then tiny, and Newton converges there).
        let below_rounding = slope.abs() <= 1e-13 * here.abs().max(1.0);
        let mut alpha = 1.0;
        let mut accepted = None;
        for attempt in 0..40 {
            let trial = &x + &p * alpha;
            let ct = DVector::from_column_slice(residual(&trial)?.as_slice());
            if below_rounding || merit(&trial, &ct) <= here + 1e-4 * alpha * slope {
                accepted = Some(trial);
                break;
            }
            if attempt == 0 {
                // Second-order correction: pull the full step back onto the linearised constraint.
                let correction = a.transpose()
                    * (&a * a.transpose())
                        .lu()
                        .solve(&ct)
                        .unwrap_or_else(|| ct.clone());
                let corrected = &trial - correction;
                let cc = DVector::from_column_slice(residual(&corrected)?.as_slice());
                if merit(&corrected, &cc) <= here + 1e-4 * slope {
                    accepted = Some(corrected);
                    break;
                }
            }
            alpha *= 0.5;
        }
        // A step that does not move `x` (halved into rounding) is no step. Without one, a stale Hessian is
        // recomputed and the step retried; with a fresh one the point is as good as the linearisation can
        // tell: stop there. A step that needed backtracking also asks for a fresh Hessian.
        let floor = f64::EPSILON * (1.0 + x.amax());
        match accepted.filter(|t| (t - &x).amax() > floor) {
            Some(next) => {
                x = next;
                refresh = alpha < 1.0;
            }
            None if !fresh => refresh = true,
            None => stalled = true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::problem::Problem;

    #[test]
    fn reaches_the_target_and_a_kkt_point() {
        let planner = Planner::new(Problem::default()).unwrap();
        let start = [-0.05, -0.25, -0.25, -0.2, 0.3, 0.1, 0.0, -0.2];
        let p = polish(&planner, &start, &PolishSettings::default()).unwrap();
        assert!(p.converged, "{p:?}");
        assert!((p.final_state - planner.problem().target).amax() < 1e-12);
        // The best motion as found by SciPy's SLSQP from 30 random starts on the same model.
        assert!((p.energy - 0.317_827_972_2).abs() < 1e-9, "{}", p.energy);
        assert!(p.kkt_residual < 1e-10);
    }

    #[test]
    fn converges_where_the_line_search_meets_rounding() {
        // Adaptive RK4 puts the terminal residual at its noise floor while the KKT residual is still large:
        // a stale Hessian used to end in steps halved into rounding, never moving x.
        let problem = Problem {
            robot: crate::Robot {
                momentum: -0.7,
                ..crate::Robot::default()
            },
            accuracy: crate::Accuracy::Tolerance(1e-8),
            target: nalgebra::Vector3::new(
                0.249_561_546_190_983_7,
                0.374_425_416_777_567_24,
                0.533_246_667_574_028_9,
            ),
            ..Problem::default()
        };
        let planner = Planner::new(problem).unwrap();
        let start = [
            0.039_241_2,
            -0.015_877_9,
            -0.079_618,
            0.032_046_7,
            0.029_174,
            -0.092_679_6,
            0.090_956_6,
            0.096_109_5,
        ];
        let p = polish(&planner, &start, &PolishSettings::default()).unwrap();
        assert!(p.converged && p.iterations < 30, "{p:?}");
    }
}
