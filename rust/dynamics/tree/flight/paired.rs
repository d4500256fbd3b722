//! A tree's flights with two steps' stages side by side: `theta` never feeds back, so the next step's `r`
//! (Simpson's rule on the rates) is known before this step's map is, and two steps' eight stages fill one
//! AVX-512 register where a step's four fill an AVX2 one. Each lane does what `f64` does (no fused
//! multiply-adds, the same order), and `theta`, its gradient and its Hessian gain the two steps' terms in
//! turn: the same bits as [`TreeControls::fly_end_portable`] and [`TreeControls::fly_portable`].

use std::cell::Cell;

use nalgebra::{DMatrix, DVector};

use super::{increment, simpson, StepRows, TreeControls, TreeFlight, STAGES};
use crate::dynamics::tree::closed::Derivatives;
use crate::dynamics::tree::lanes::{Lanes, StepPairs, STAGE_LANES};

/// What the paired flights reuse: the closed form's buffers in eight lanes, two steps' stages' `(r, u)`, and
/// the first step's rows while the second's are read.
#[derive(Default)]
struct PairBuffers {
    derivatives: Derivatives<StepPairs>,
    r: Vec<StepPairs>,
    u: Vec<StepPairs>,
    /// The first step's `dr` and basis values.
    dr: Vec<f64>,
    phi: [Vec<f64>; 3],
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
        let mut p = pair_buffers(k);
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
            let map = &mut p.derivatives.map;
            let rates = self.tree.rate_into(map, &p.r, &p.u, self.momentum);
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

/// The thread's spare paired buffers, the stages sized for `k` joints.
fn pair_buffers(k: usize) -> PairBuffers {
    let mut p = SPARE.with(Cell::take).unwrap_or_default();
    for stages in [&mut p.r, &mut p.u] {
        stages.clear();
        stages.resize(k, Lanes::default());
    }
    p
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

impl TreeControls<'_> {
    /// [`TreeControls::fly_portable`] two steps at a time (and the last step of an odd count alone).
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX-512 build, the derivatives with it
    pub(super) fn fly_paired(&self, steps: usize, hessian: bool) -> TreeFlight {
        let (k, n) = (self.joints(), self.basis.len());
        let h = self.duration() / steps as f64;
        let mut b = self.stage_buffers(true);
        let mut p = pair_buffers(k);
        let mut final_state = self.start.to_vec();
        let r = &mut final_state[..k];
        let mut dr = vec![0.0; n];
        let mut theta = self.start[k];
        let mut gradient = DVector::zeros(k * n);
        let mut hess = hessian.then(|| DMatrix::zeros(k * n, k * n));
        self.first_rates(&mut b.rates);
        let mut step = 0;
        while step + 1 < steps {
            for half in 0..2 {
                self.next_rates(&mut b.rates, step + half, h);
                pair_states(&mut p, half * STAGE_LANES, r, h, &b.rates.u);
                if half == 0 {
                    // The first step's rows, before its rates and `dr` move on.
                    p.dr.clone_from(&dr);
                    p.phi.clone_from(&b.rates.phi);
                    simpson(r, h, &b.rates.u);
                    simpson(&mut dr, h, &b.rates.phi);
                }
            }
            let (ws, momentum) = (&mut p.derivatives, self.momentum);
            let rates = if hessian {
                self.tree.rate_jet_into(ws, &p.r, &p.u, momentum)
            } else {
                self.tree.rate_gradient_into(ws, &p.r, &p.u, momentum)
            };
            for half in 0..2 {
                let lanes = std::array::from_fn(|l| rates.0[half * STAGE_LANES + l]);
                theta += increment(Lanes(lanes), h);
                let rows = if half == 0 {
                    StepRows::new(&p.dr, &p.phi, h)
                } else {
                    StepRows::new(&dr, &b.rates.phi, h)
                };
                let (ws, offset) = (&p.derivatives, half * STAGE_LANES);
                rows.add_gradient(gradient.as_mut_slice(), (&ws.gradient, offset));
                if let Some(hess) = hess.as_mut() {
                    rows.add_hessian(hess.as_mut_slice(), k, (&ws.hessian, offset));
                }
            }
            simpson(r, h, &b.rates.u);
            simpson(&mut dr, h, &b.rates.phi);
            step += 2;
        }
        if step < steps {
            self.next_rates(&mut b.rates, step, h);
            theta += self.derivative_step(&mut b, r, &dr, h, (&mut gradient, hess.as_mut()));
            simpson(r, h, &b.rates.u);
            simpson(&mut dr, h, &b.rates.phi);
        }
        SPARE.with(|spare| spare.set(Some(p)));
        super::give_back(b);
        self.ended(final_state, theta, gradient, hess)
    }
}

/// [`TreeControls::fly_paired`] compiled for AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline(never)]
pub(super) fn fly_avx512(controls: &TreeControls<'_>, steps: usize, hessian: bool) -> TreeFlight {
    controls.fly_paired(steps, hessian)
}

/// [`TreeControls::fly_end_paired`] compiled for AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline(never)]
pub(super) fn fly_end_avx512(controls: &TreeControls<'_>, steps: usize) -> Vec<f64> {
    controls.fly_end_paired(steps)
}
