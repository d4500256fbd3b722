//! The swarm's random numbers: one seeded stream, drawn in a fixed order on the driving thread.

use rand_xoshiro::rand_core::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// A seeded stream of uniform numbers (xoshiro256++). Independent streams for parallel swarms come from
/// [`Stream::split`], which jumps `2^128` draws ahead, so streams never overlap.
#[derive(Debug, Clone)]
pub struct Stream(Xoshiro256PlusPlus);

impl Stream {
    /// The stream for `seed`.
    pub fn new(seed: u64) -> Self {
        Self(Xoshiro256PlusPlus::seed_from_u64(seed))
    }

    /// A uniform draw in `[0, 1)` with 53 random bits.
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A uniform draw in `[lo, hi)`.
    #[inline]
    pub fn between(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// A copy of this stream, and this stream moved `2^128` draws ahead.
    #[must_use]
    pub fn split(&mut self) -> Self {
        let here = self.clone();
        self.0.jump();
        here
    }
}
