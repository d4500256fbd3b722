//! The search's flight (`(r(T), theta(T))` alone) with two steps' stages side by side: `theta` never feeds
//! back, so the next step's `r` (Simpson's rule on the rates) is known before this step's map is, and two
//! steps' eight stages fill one AVX-512 register where a step's four fill an AVX2 one. Each lane does what
//! `f64` does (no fused multiply-adds, the same order), and `theta` gains the two steps' increments in turn:
//! the same bits as [`TreeControls::fly_end_portable`].

use std::cell::Cell;

use super::{increment, simpson, TreeControls, STAGES};
use crate::dynamics::tree::lanes::{Lanes, StepPairs, STAGE_LANES};
use crate::dynamics::tree::map::MapBuffers;

/// What the paired flight reuses: the map's buffers in eight lanes and two steps' stages' `(r, u)`.
#[derive(Default)]
struct PairBuffers {
    map: MapBuffers<StepPairs>,
    r: Vec<StepPairs>,
    u: Vec<StepPairs>,
}

thread_local! {
    /// The paired buffers of the thread's last flight, as the four-lane flight keeps its own.
    static SPARE: Cell<Option<PairBuffers>> = const { Cell::new(None) };
}

impl TreeControls<'_> {
    /// [`TreeControls::fly_end_portable`] two steps at a time (and the last step of an odd count alone).
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX-512 build, the map with it
    pub(super) fn fly_end_paired(&self, steps: usize) -> Vec<f64> {
        let k = self.joints();
        let h = self.duration() / steps as f64;
        let mut b = self.stage_buffers(false);
        let mut p = SPARE.with(Cell::take).unwrap_or_default();
        for stages in [&mut p.r, &mut p.u] {
            stages.clear();
            stages.resize(k, Lanes::default());
        }
        let mut end = self.start.to_vec();
        let r = &mut end[..k];
        let mut theta = self.start[k];
        self.first_rates(&mut b.rates);
        let mut step = 0;
        while step + 1 < steps {
            for half in 0..2 {
                self.next_rates(&mut b.rates, step + half, h);
                pair_states(&mut p, half * STAGE_LANES, r, h, &b.rates.u);
                simpson(r, h, &b.rates.u);
            }
            let rates = self.tree.rate_into(&mut p.map, &p.r, &p.u, self.momentum);
            for half in 0..2 {
                let lanes = std::array::from_fn(|l| rates.0[half * STAGE_LANES + l]);
                theta += increment(Lanes(lanes), h);
            }
            step += 2;
        }
        if step < steps {
            self.next_rates(&mut b.rates, step, h);
            theta += self.theta_increment(&mut b, r, h);
            simpson(r, h, &b.rates.u);
        }
        SPARE.with(|spare| spare.set(Some(p)));
        super::give_back(b);
        end[k] = theta;
        end
    }
}

/// A step's four stages' `(r, u)` into the lanes from `offset`, as [`TreeControls::stage_states`] forms them.
#[inline(always)]
#[allow(clippy::inline_always)] // inlined whole into the AVX-512 build
fn pair_states(p: &mut PairBuffers, offset: usize, r: &[f64], h: f64, u: &[Vec<f64>; 3]) {
    for (l, &(fraction, by, at, _)) in STAGES.iter().enumerate() {
        let c = fraction * h;
        for (j, &rj) in r.iter().enumerate() {
            p.r[j].0[offset + l] = by.map_or(rj, |by| rj + c * u[by][j]);
            p.u[j].0[offset + l] = u[at][j];
        }
    }
}

/// [`TreeControls::fly_end_paired`] compiled for AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline(never)]
pub(super) fn fly_end_avx512(controls: &TreeControls<'_>, steps: usize) -> Vec<f64> {
    controls.fly_end_paired(steps)
}
