//! One swarm's state and its two moves: Eqs. 7-8 (positions and velocities) and Sec. 4 step 3 (the bests).
//!
//! Evaluating the costs is left to the driver, so that several swarms can be evaluated in one parallel batch
//! while every random draw stays on the driving thread, in a fixed order.

use super::{Stream, SwarmConfig};

/// NaN never enters a comparison: it ranks as `+inf`.
#[inline]
pub(crate) fn rank(cost: f64) -> f64 {
    if cost.is_nan() {
        f64::INFINITY
    } else {
        cost
    }
}

/// The index of the smallest value, ranked by [`rank`] (NaN as `+inf`); the first wins a tie.
pub(crate) fn first_min(values: impl IntoIterator<Item = f64>) -> usize {
    let mut best = (0, f64::INFINITY);
    for (i, v) in values.into_iter().enumerate() {
        if i == 0 || rank(v) < best.1 {
            best = (i, rank(v));
        }
    }
    best.0
}

/// Positions, velocities and bests of one swarm, particle-major (`x[i * D + d]`).
#[derive(Debug, Clone)]
pub struct Swarm {
    dimension: usize,
    stream: Stream,
    /// Current positions `X_i`.
    pub positions: Vec<f64>,
    velocities: Vec<f64>,
    personal: Vec<f64>,
    personal_cost: Vec<f64>,
    /// The global best `P_g`.
    pub best: Vec<f64>,
    /// Its cost.
    pub best_cost: f64,
}

impl Swarm {
    /// Step 1: random positions in the range and velocities within the clamp, drawn particle by particle,
    /// dimension by dimension. The bests are set by the first [`Swarm::absorb`].
    pub fn new(config: &SwarmConfig, mut stream: Stream) -> Self {
        let dimension = config.dimension();
        let n = config.particles * dimension;
        let mut positions = Vec::with_capacity(n);
        let mut velocities = Vec::with_capacity(n);
        for _ in 0..config.particles {
            for d in 0..dimension {
                positions.push(stream.between(config.lower[d], config.upper[d]));
                velocities.push(stream.between(-config.max_velocity[d], config.max_velocity[d]));
            }
        }
        Self {
            dimension,
            stream,
            personal: positions.clone(),
            positions,
            velocities,
            personal_cost: vec![f64::INFINITY; config.particles],
            best: vec![f64::NAN; dimension],
            best_cost: f64::INFINITY,
        }
    }

    /// Step 2, Eqs. 7-8 with inertia `w`, particle by particle and dimension by dimension:
    /// `v <- w v + c1 r1 (p - x) + c2 r2 (g - x)`, clamped to `[-v_max, v_max]`; `x <- x + v`, clamped to the
    /// position range. Where a position is clamped its velocity component is set to zero: an absorbing wall,
    /// so the particle does not keep pushing outward and stick to the bound; its next move comes from the
    /// pulls toward its own and the global best alone.
    pub fn step(&mut self, config: &SwarmConfig, w: f64) {
        let d_len = self.dimension;
        let bounds = config
            .lower
            .iter()
            .zip(&config.upper)
            .zip(&config.max_velocity);
        let particles = self
            .positions
            .chunks_exact_mut(d_len)
            .zip(self.velocities.chunks_exact_mut(d_len));
        for ((x, v), p) in particles.zip(self.personal.chunks_exact(d_len)) {
            for ((((x, v), p), g), ((&lo, &hi), &vmax)) in x
                .iter_mut()
                .zip(v.iter_mut())
                .zip(p)
                .zip(&self.best)
                .zip(bounds.clone())
            {
                let (r1, r2) = (self.stream.uniform(), self.stream.uniform());
                let speed = (w * *v + config.c1 * r1 * (p - *x) + config.c2 * r2 * (g - *x))
                    .clamp(-vmax, vmax);
                let moved = *x + speed;
                if moved < lo || moved > hi {
                    *x = moved.clamp(lo, hi);
                    *v = 0.0;
                } else {
                    *x = moved;
                    *v = speed;
                }
            }
        }
    }

    /// Step 3: with the costs of the current positions, update the personal bests, then the global best
    /// (the first particle wins a tie).
    pub fn absorb(&mut self, costs: &[f64]) {
        let d_len = self.dimension;
        for (i, &cost) in costs.iter().enumerate() {
            let cost = rank(cost);
            if cost < self.personal_cost[i] {
                self.personal_cost[i] = cost;
                self.personal[i * d_len..(i + 1) * d_len]
                    .copy_from_slice(&self.positions[i * d_len..(i + 1) * d_len]);
            }
        }
        let g = first_min(self.personal_cost.iter().copied());
        if self.personal_cost[g] < self.best_cost || self.best[0].is_nan() {
            self.best_cost = self.personal_cost[g];
            self.best
                .copy_from_slice(&self.personal[g * d_len..(g + 1) * d_len]);
        }
    }
}
