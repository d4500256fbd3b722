//! The swarm's settings, validated before a run starts.

use crate::error::{finite_slice, HoprsError, Result};

/// Settings of the global-best PSO (paper Sec. 4; defaults from Sec. 5).
#[derive(Debug, Clone, PartialEq)]
pub struct SwarmConfig {
    /// Number of particles `n`.
    pub particles: usize,
    /// Number of iterations (Sec. 4 step 4).
    pub iterations: usize,
    /// Cognitive acceleration factor `c1` (Eq. 7).
    pub c1: f64,
    /// Social acceleration factor `c2` (Eq. 7).
    pub c2: f64,
    /// Inertia `w` at the first iteration; it falls linearly to `inertia_end` at the last.
    pub inertia_start: f64,
    /// Inertia `w` at the last iteration.
    pub inertia_end: f64,
    /// Lower end of each dimension's position range.
    pub lower: Vec<f64>,
    /// Upper end of each dimension's position range.
    pub upper: Vec<f64>,
    /// Largest velocity magnitude per dimension.
    pub max_velocity: Vec<f64>,
}

/// Largest swarm accepted; beyond it one iteration's memory alone is hundreds of megabytes.
pub const MAX_PARTICLES: usize = 1_000_000;
/// Largest iteration count accepted.
pub const MAX_ITERATIONS: usize = 100_000_000;

impl SwarmConfig {
    /// The paper's swarm (15 particles, 500 iterations, `c1 = c2 = 1.494`, `w` from 0.9 to 0.4) on the box
    /// `[-range, range]^D` with velocity clamp `max_velocity` in every dimension.
    pub fn paper(dimension: usize, range: f64, max_velocity: f64) -> Self {
        Self {
            particles: 15,
            iterations: 500,
            c1: 1.494,
            c2: 1.494,
            inertia_start: 0.9,
            inertia_end: 0.4,
            lower: vec![-range; dimension],
            upper: vec![range; dimension],
            max_velocity: vec![max_velocity; dimension],
        }
    }

    /// `D`.
    pub fn dimension(&self) -> usize {
        self.lower.len()
    }

    /// The inertia `w` of iteration `k` of `iterations`, linear from `inertia_start` to `inertia_end`.
    #[inline]
    pub fn inertia(&self, k: usize) -> f64 {
        if self.iterations <= 1 {
            return self.inertia_start;
        }
        let x = k as f64 / (self.iterations - 1) as f64;
        self.inertia_start + (self.inertia_end - self.inertia_start) * x
    }

    /// Checks every setting against `dimension`.
    pub fn validate(&self, dimension: usize) -> Result<()> {
        if !(1..=MAX_PARTICLES).contains(&self.particles) {
            return Err(HoprsError::invalid(
                "Swarm.particles",
                &format!("an integer in [1, {MAX_PARTICLES}]"),
                self.particles,
            ));
        }
        if !(1..=MAX_ITERATIONS).contains(&self.iterations) {
            return Err(HoprsError::invalid(
                "Swarm.iterations",
                &format!("an integer in [1, {MAX_ITERATIONS}]"),
                self.iterations,
            ));
        }
        for (name, value) in [("Swarm.c1", self.c1), ("Swarm.c2", self.c2)] {
            if !(value.is_finite() && (0.0..=10.0).contains(&value)) {
                return Err(HoprsError::invalid(name, "in [0, 10]", value));
            }
        }
        for (name, value) in [
            ("Swarm.inertia[0]", self.inertia_start),
            ("Swarm.inertia[1]", self.inertia_end),
        ] {
            if !(value.is_finite() && (0.0..=2.0).contains(&value)) {
                return Err(HoprsError::invalid(name, "in [0, 2]", value));
            }
        }
        finite_slice("Swarm.lower", &self.lower, dimension)?;
        finite_slice("Swarm.upper", &self.upper, dimension)?;
        finite_slice("Swarm.max_velocity", &self.max_velocity, dimension)?;
        if let Some(d) = (0..dimension).find(|&d| self.lower[d] >= self.upper[d]) {
            return Err(HoprsError::invalid(
                &format!("Swarm.upper[{d}]"),
                &format!("greater than Swarm.lower[{d}] = {}", self.lower[d]),
                self.upper[d],
            ));
        }
        if let Some(d) = (0..dimension).find(|&d| self.max_velocity[d] <= 0.0) {
            return Err(HoprsError::invalid(
                &format!("Swarm.max_velocity[{d}]"),
                "> 0",
                self.max_velocity[d],
            ));
        }
        Ok(())
    }
}
