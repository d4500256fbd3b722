//! Least distance programming, the quadratic programs of the polish: `min ||z||` subject to `E z <= f`,
//! solved exactly through non-negative least squares (Lawson and Hanson, *Solving Least Squares Problems*,
//! 1974, Ch. 23, the method inside SLSQP). An active-set method ends on the exact active set, so the
//! multipliers it returns certify a KKT point to rounding, which an interior-point method cannot.

use nalgebra::{DMatrix, DVector};

/// `min ||M u - b||` subject to `u >= 0` (Lawson-Hanson); returns `u`.
pub fn nnls(m: &DMatrix<f64>, b: &DVector<f64>) -> DVector<f64> {
    let n = m.ncols();
    let mut u = DVector::zeros(n);
    let mut passive = vec![false; n];
    // The largest entry of `m`, read once: the tolerances below scale with it, and it does not change.
    let largest = amax(m.as_slice());
    let scale = largest.max(amax(b.as_slice())).max(1.0);
    let tolerance = 1e3 * f64::EPSILON * scale * scale * (m.nrows() + n) as f64;
    // The transpose once: the gradient below is the same product every outer iteration.
    let mt = m.transpose();
    // Each outer iteration frees one index for good; 3 n bounds it as in Lawson and Hanson.
    for _ in 0..3 * n.max(1) {
        let w = &mt * (b - m * &u);
        let Some(t) = (0..n)
            .filter(|&j| !passive[j] && w[j] > tolerance)
            .max_by(|&i, &j| w[i].total_cmp(&w[j]))
        else {
            break;
        };
        passive[t] = true;
        loop {
            let z = passive_solution(m, b, &passive, largest);
            if (0..n).all(|j| !passive[j] || z[j] > 0.0) {
                u = z;
                break;
            }
            // Step from u towards z until the first passive entry reaches zero, and drop it.
            let alpha = (0..n)
                .filter(|&j| passive[j] && z[j] <= 0.0)
                .map(|j| u[j] / (u[j] - z[j]))
                .fold(f64::INFINITY, f64::min);
            u += (&z - &u) * alpha;
            for j in 0..n {
                if passive[j] && u[j] <= tolerance * f64::EPSILON {
                    passive[j] = false;
                    u[j] = 0.0;
                }
            }
            if !passive.iter().any(|&p| p) {
                break;
            }
        }
    }
    u
}

/// The largest `|x|` of finite `values` (0 for none): nalgebra's `amax` in a plain loop over the slice, which
/// the compiler vectorises (the matrix's iterator was a tenth of a polish's least distance programs).
fn amax(values: &[f64]) -> f64 {
    values.iter().fold(0.0, |most: f64, x| most.max(x.abs()))
}

/// The least-squares solution on the passive columns, zero elsewhere (`largest`: `m`'s largest entry).
fn passive_solution(
    m: &DMatrix<f64>,
    b: &DVector<f64>,
    passive: &[bool],
    largest: f64,
) -> DVector<f64> {
    let columns: Vec<usize> = (0..passive.len()).filter(|&j| passive[j]).collect();
    let sub = m.select_columns(&columns);
    let solved = sub
        .svd(true, true)
        .solve(b, 1e-14 * largest.max(1.0))
        .unwrap_or_else(|_| DVector::zeros(columns.len()));
    let mut z = DVector::zeros(passive.len());
    for (k, &j) in columns.iter().enumerate() {
        z[j] = solved[k];
    }
    z
}

/// The solution of a least distance program and the multipliers of its constraints.
#[derive(Debug, Clone, PartialEq)]
pub struct LeastDistance {
    /// The shortest `z` with `E z <= f`.
    pub z: DVector<f64>,
    /// `mu >= 0` with `z + E^T mu = 0` and `mu_k (f - E z)_k = 0`.
    pub multipliers: DVector<f64>,
}

/// `min ||z||^2 / 2` subject to `E z <= f`, or `None` where no `z` meets the constraints.
pub fn least_distance(e: &DMatrix<f64>, f: &DVector<f64>) -> Option<LeastDistance> {
    let (m, n) = e.shape();
    if (0..m).all(|k| f[k] >= 0.0) {
        return Some(LeastDistance {
            z: DVector::zeros(n),
            multipliers: DVector::zeros(m),
        });
    }
    // Lawson-Hanson 23.27 for -E z >= -f: NNLS on [-E^T; -f^T] u ~ e_{n+1}.
    let stacked = DMatrix::from_fn(n + 1, m, |i, k| if i < n { -e[(k, i)] } else { -f[k] });
    let mut unit = DVector::zeros(n + 1);
    unit[n] = 1.0;
    let u = nnls(&stacked, &unit);
    let residual = &stacked * &u - &unit;
    let last = residual[n];
    if last >= -1e3 * f64::EPSILON {
        return None;
    }
    Some(LeastDistance {
        z: residual.rows(0, n) / -last,
        multipliers: u / -last,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn least_distance_meets_its_kkt_conditions() {
        // The nearest point to the origin of the half-planes x >= 1, y >= 2, x + y <= 10: (1, 2).
        let e = DMatrix::from_row_slice(3, 2, &[-1.0, 0.0, 0.0, -1.0, 1.0, 1.0]);
        let f = DVector::from_column_slice(&[-1.0, -2.0, 10.0]);
        let ld = least_distance(&e, &f).unwrap();
        assert!((ld.z[0] - 1.0).abs() < 1e-14 && (ld.z[1] - 2.0).abs() < 1e-14);
        // Stationarity z + E^T mu = 0, mu >= 0, complementarity.
        assert!((&ld.z + e.transpose() * &ld.multipliers).amax() < 1e-14);
        assert!(ld.multipliers.iter().all(|&m| m >= 0.0));
        assert!(ld.multipliers[2].abs() < 1e-14);
        // Contradictory constraints x >= 1 and x <= 0 have no solution.
        let e = DMatrix::from_row_slice(2, 1, &[-1.0, 1.0]);
        assert!(least_distance(&e, &DVector::from_column_slice(&[-1.0, 0.0])).is_none());
    }

    #[test]
    fn nnls_matches_a_hand_solved_problem() {
        // min ||M u - b||, u >= 0: the unconstrained solution (1, -1) has u2 < 0, so u2 = 0 and u1 = 0.6.
        let m = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        let b = DVector::from_column_slice(&[-1.0, 1.0]);
        let u = nnls(&m, &b);
        assert!(u[1] == 0.0 && (u[0] - 0.2).abs() < 1e-14, "{u}");
    }
}
