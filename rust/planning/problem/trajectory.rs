//! A planned motion sampled in time: RK4's states between its steps by the dense output, and the controls.

use nalgebra::{Vector2, Vector3};

use crate::error::{HoprsError, Result};
use crate::planning::problem::objective::Planner;

/// A sampled motion: times, configurations and controls.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trajectory {
    /// Sample times, `0` to `T`.
    pub t: Vec<f64>,
    /// `q(t)` at each sample.
    pub q: Vec<Vector3<f64>>,
    /// `u(t)` at each sample.
    pub u: Vec<Vector2<f64>>,
}

impl Planner {
    /// The motion sampled at `samples` equally spaced times in `[0, T]`. `q` between RK4 steps is the cubic
    /// Hermite interpolant of the steps' states and slopes (the RK4 dense output, accurate to the step's
    /// order); the last sample is [`Planner::final_state`], which the hot loop computes equal to the dense
    /// output's end to rounding, so that a trajectory and a cost always agree on `q(T)`. `u` is the spline.
    pub fn trajectory(&self, lambda: &[f64], samples: usize) -> Result<Trajectory> {
        if samples < 2 {
            return Err(HoprsError::invalid("samples", "an integer >= 2", samples));
        }
        let rate = *self.body_rate();
        let mut grid: Vec<(f64, Vector3<f64>, Vector3<f64>)> = Vec::new();
        self.integrate(lambda, &mut |t, q, u| {
            grid.push((t, *q, rate.velocity(q, &u)));
        })?;
        let (v1, v2) = self.split(lambda);
        let breakpoints = self.basis().breakpoints();
        let duration = self.problem().duration;
        let mut out = Trajectory::default();
        let mut k = 0;
        for j in 0..samples {
            let t = if j + 1 == samples {
                duration
            } else {
                duration * j as f64 / (samples - 1) as f64
            };
            while k + 2 < grid.len() && grid[k + 1].0 <= t {
                k += 1;
            }
            let (ta, qa, fa) = grid[k];
            let (tb, qb, fb) = grid[k + 1];
            let h = tb - ta;
            let x = ((t - ta) / h).clamp(0.0, 1.0);
            let (x2, x3) = (x * x, x * x * x);
            let q = qa * (2.0 * x3 - 3.0 * x2 + 1.0)
                + fa * (h * (x3 - 2.0 * x2 + x))
                + qb * (3.0 * x2 - 2.0 * x3)
                + fb * (h * (x3 - x2));
            out.t.push(t);
            out.q.push(q);
            let i = breakpoints[1..breakpoints.len() - 1].partition_point(|&b| b <= t);
            out.u.push(self.basis().pair(v1, v2, i).at(t));
        }
        if let Some(last) = out.q.last_mut() {
            *last = self.final_state(lambda)?;
        }
        Ok(out)
    }
}
