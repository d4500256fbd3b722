//! The joints' servos as the closed loop sees them: a first-order lag `p' = (c - p) / tau` from the position
//! command `c` to the joint's position `p`, and the lag `tau` fitted to what the robot measures.
//!
//! A lag known to the planner is led by the command `c = r + tau r'`, under which the joint follows the
//! planned `r` itself (the lag's exact inverse). A lag believed `tau_b` where it is `tau` leaves the joint
//! `e` off the plan with `tau e' = (tau_b - tau) r' - e`: on a 0.4 s hop whose hip turns at 5 rad/s, a lag of
//! 10 ms believed as 8 ms keeps the hip 1e-2 rad behind and lands it 7e-3 off (`examples/heavy_thigh.xml`).
//! Each tick measures `p`, `p'` and knows the command in force, so `tau p' = c - p` is one linear equation in
//! `tau` per joint and tick; their least-squares solution, with the believed lag as a prior worth
//! [`PRIOR_WEIGHT`], is the lag the next commands lead by (the same landing: 5e-4 rad off, the lag fitted
//! within 1% after 0.1 s).

/// The believed lag's weight in the fit, in the units of the data's `sum p'^2 dt`: as much as 10 ms of a
/// joint moving at 1 rad/s (or m/s). A joint at rest says nothing of its lag, so the believed lag stands until
/// the joints move; at the hop's 5 rad/s one 2 ms tick outweighs it five times.
pub const PRIOR_WEIGHT: f64 = 1e-2;

/// Least-squares fit of each joint's first-order lag from ticks of `(command, position, rate)`, starting
/// from the believed lag (the same for every joint).
#[derive(Debug, Clone, PartialEq)]
pub struct LagFit {
    /// The lag (s) believed before any tick.
    pub believed: f64,
    /// `sum dt rate (command - position)`, per joint.
    cross: Vec<f64>,
    /// `sum dt rate^2`, per joint.
    square: Vec<f64>,
}

impl LagFit {
    /// A fit of `joints` joints' lags that has seen no tick yet.
    pub fn new(believed: f64, joints: usize) -> Self {
        Self {
            believed,
            cross: vec![0.0; joints],
            square: vec![0.0; joints],
        }
    }

    /// Each joint's lag (s) fitted so far (the believed lag before any motion), never negative.
    pub fn lags(&self) -> Vec<f64> {
        self.cross
            .iter()
            .zip(&self.square)
            .map(|(c, q)| ((PRIOR_WEIGHT * self.believed + c) / (PRIOR_WEIGHT + q)).max(0.0))
            .collect()
    }

    /// One tick's equations `tau rate = command - position`, each weighted by the time `dt` (s) it stands for
    /// (one value per joint in each slice).
    pub fn add(&mut self, dt: f64, command: &[f64], position: &[f64], rate: &[f64]) {
        for j in 0..self.cross.len() {
            self.cross[j] += dt * rate[j] * (command[j] - position[j]);
            self.square[j] += dt * rate[j] * rate[j];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::float_cmp)] // before any tick the believed lag itself
    fn recovers_each_joints_lag_from_noise_free_ticks() {
        let mut fit = LagFit::new(0.008, 2);
        assert_eq!(fit.lags(), [0.008, 0.008]);
        let truth = [0.010, 0.014];
        for k in 0..200 {
            let rate = [
                3.0 * (0.1 * f64::from(k)).sin(),
                2.0 * (0.07 * f64::from(k)).cos(),
            ];
            let position = [0.01 * f64::from(k), -0.02 * f64::from(k)];
            let command = [0, 1].map(|j| position[j] + truth[j] * rate[j]);
            fit.add(0.002, &command, &position, &rate);
        }
        // The prior's weight, 1e-2, against sum rate^2 dt of about 1.8 and 0.8: within 0.3% and 0.5%.
        let lags = fit.lags();
        for j in 0..2 {
            assert!((lags[j] - truth[j]).abs() < 6e-3 * truth[j], "{lags:?}");
        }
    }

    #[test]
    #[allow(clippy::float_cmp)] // a joint at rest adds exact zeros
    fn a_joint_at_rest_keeps_the_believed_lag() {
        let mut fit = LagFit::new(0.008, 2);
        fit.add(0.002, &[1.0, 0.0], &[0.5, 0.0], &[0.0, 0.0]);
        assert_eq!(fit.lags(), [0.008, 0.008]);
    }
}
