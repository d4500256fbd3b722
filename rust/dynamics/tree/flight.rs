//! A tree's flight under spline controls (SPEC, "Any planar tree"): each joint's rate `u_j(t)` is a natural
//! cubic spline with zero ends through its `N - 1` free knot values (`lambda_j`, one joint's after the other),
//! and RK4 integrates `q = (r, theta)` with `q' = (u(t), g(r, u(t)))`.
//!
//! `theta` never feeds back, so every RK4 stage's joint positions and rates are linear in `lambda`: `r_s =
//! r_0 + A_s lambda`, `u_s = B_s lambda` (RK4 integrates `r' = u(t)` by Simpson's rule, exactly for a cubic
//! within a step). `theta(T) = theta_0 + sum_s w_s g(r_s, u_s)`, a weighted sum over the stages, whose exact
//! gradient is `sum_s w_s [A_s; B_s]^T grad g` and exact Hessian `sum_s w_s [A_s; B_s]^T (hess g) [A_s; B_s]`,
//! in one pass.
//!
//! For the same reason a step's four stages' `(r, u)` are known before any of their rates: their maps (or
//! jets) are evaluated side by side in lanes, each lane's numbers those of the stage alone. The rates are
//! evaluated at `2S + 1` times for `S` steps (a step's end is the next one's start, its stages 2 and 3 share
//! `t + h/2`), but the map at `4S` states: stages 2 and 3 move `r` along different rates (`u(t)` and `u(t +
//! h/2)`), and a step's end `r + h/6 (u0 + 4 um + u1)` is not its stage 4's `r + h um`.

use std::cell::Cell;

use nalgebra::{DMatrix, DVector};

mod paired;

use super::closed::Derivatives;
use super::lanes::{Lanes, Stages, STAGE_LANES};
use super::PlanarTree;
use crate::controls::basis::SplineBasis;
use crate::controls::spline::{piece_value, Piece};
use crate::dynamics::simd::{self, Simd};
use crate::error::{finite, HoprsError, Result};

/// A flight's end and the exact derivatives of its body angle.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeFlight {
    /// `r(T)` then `theta(T)`.
    pub final_state: Vec<f64>,
    /// `d theta(T) / d lambda`.
    pub gradient: DVector<f64>,
    /// `d2 theta(T) / d lambda2`, where asked for.
    pub hessian: Option<DMatrix<f64>>,
    /// `integral_0^T |u|^2 dt`, exact.
    pub energy: f64,
}

/// The motion of a tree under controls, sampled.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeMotion {
    /// The sample times.
    pub times: Vec<f64>,
    /// Per sample, `r` then `theta`.
    pub states: Vec<Vec<f64>>,
    /// Per sample, `u`.
    pub rates: Vec<Vec<f64>>,
}

/// A tree, its controls and its start: what a flight needs.
#[derive(Debug, Clone)]
pub struct TreeControls<'a> {
    /// The tree.
    pub tree: &'a PlanarTree,
    /// The spline basis of every joint's rate.
    pub basis: &'a SplineBasis,
    /// `lambda`: `k (N - 1)` knot values, joint after joint.
    pub values: &'a [f64],
    /// `q_0 = (r_0, theta_0)`.
    pub start: &'a [f64],
    /// `u(t_0)`, each joint's first knot value (a flight from mid-motion; zeros for one from rest), or empty
    /// for zeros.
    pub start_rates: &'a [f64],
    /// `L0`, the angular momentum about the centre of mass.
    pub momentum: f64,
}

/// Most RK4 steps of one flight.
const MAX_STEPS: usize = 10_000_000;

/// Most knot intervals: as a problem's (the basis and `theta(T)`'s Hessian grow with their square).
pub const MAX_INTERVALS: usize = 1000;

/// The four RK4 stages of a step of `h`: the fraction of `h` by which the step's `r` (and its row in `lambda`) is
/// moved, along which of the step's rates (`0`: at `t`, `1`: at `t + h/2`; none for the first), the step's
/// time of the stage's own rate (`0`, `1`, `2`: `t`, `t + h/2`, `t + h`), and its weight in `h / 6`. `theta`
/// never feeds back, so the stages' `(r, u)` are known before any rate is.
const STAGES: [(f64, Option<usize>, usize, f64); 4] = [
    (0.0, None, 0, 1.0),
    (0.5, Some(0), 1, 2.0),
    (0.5, Some(1), 1, 2.0),
    (1.0, Some(1), 2, 1.0),
];
const _: () = assert!(STAGES.len() == STAGE_LANES, "a stage a lane");

/// One RK4 step's rates: `u`, and where the rows in `lambda` are wanted the basis values `phi`, at its three
/// times `t`, `t + h/2`, `t + h`; a step's end is the next one's start, so a flight of `S` steps evaluates them
/// at `2S + 1` times.
struct StepRates {
    /// The controls' cubic pieces, interval after interval, joint after joint: `u(t)` costs `k` cubics.
    pieces: Vec<Piece>,
    u: [Vec<f64>; 3],
    /// Empty where only `u` is wanted.
    phi: [Vec<f64>; 3],
}

/// What a flight reuses at every step: the closed form's buffers in the stages' lanes (the map's alone for
/// `theta` alone), the step's rates, and its stages' `(r, u)` side by side.
struct StageBuffers {
    derivatives: Derivatives<Stages>,
    rates: StepRates,
    r: Vec<Stages>,
    u: Vec<Stages>,
}

impl TreeControls<'_> {
    /// Checks the lengths and values against the tree and the basis, and `steps`.
    pub fn check(&self, steps: usize) -> Result<()> {
        let k = self.tree.joints();
        crate::error::finite_slice("params", self.values, k * self.basis.len())?;
        crate::error::finite_slice("start", self.start, k + 1)?;
        if !self.start_rates.is_empty() {
            crate::error::finite_slice("start_controls", self.start_rates, k)?;
        }
        finite("momentum", self.momentum)?;
        if steps == 0 || steps > MAX_STEPS {
            return Err(HoprsError::invalid(
                "steps",
                &format!("an integer in [1, {MAX_STEPS}]"),
                steps,
            ));
        }
        Ok(())
    }

    fn joints(&self) -> usize {
        self.tree.joints()
    }

    fn duration(&self) -> f64 {
        *self.basis.knots().last().unwrap_or(&0.0)
    }

    /// The buffers of a flight, the thread's spare ones where it has them (a flight gives them back with
    /// [`give_back`]), sized and filled for these controls: the rates' pieces, and the basis values (the rows in
    /// `lambda`) only `with_rows`. Every value a flight reads is written before, so that old contents change
    /// nothing.
    fn stage_buffers(&self, with_rows: bool) -> StageBuffers {
        let (k, n) = (self.joints(), if with_rows { self.basis.len() } else { 0 });
        let mut b = SPARE.with(Cell::take).unwrap_or_else(|| StageBuffers {
            derivatives: Derivatives::new(self.tree),
            rates: StepRates {
                pieces: Vec::new(),
                u: Default::default(),
                phi: Default::default(),
            },
            r: Vec::new(),
            u: Vec::new(),
        });
        let intervals = self.basis.knots().len() - 1;
        let pieces = &mut b.rates.pieces;
        pieces.clear();
        pieces.reserve(intervals * k);
        for i in 0..intervals {
            let values = self.values.chunks_exact(self.basis.len());
            pieces.extend(
                values
                    .enumerate()
                    .map(|(j, v)| self.basis.piece_from(self.start_rate(j), v, i)),
            );
        }
        for (u, phi) in b.rates.u.iter_mut().zip(&mut b.rates.phi) {
            u.clear();
            u.resize(k, 0.0);
            phi.clear();
            phi.resize(n, 0.0);
        }
        for stages in [&mut b.r, &mut b.u] {
            stages.clear();
            stages.resize(k, Stages::default());
        }
        b
    }

    /// The rates at `t` into `slot` (`0`, `1`, `2`: the step's start, middle, end): `u(t)` from its pieces on
    /// `t`'s knot interval, taken as [`SplineBasis::values_at`] takes it (the end pieces beyond the knots), and
    /// the basis values where they are wanted.
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 build of fly_end
    fn rates_at(&self, rates: &mut StepRates, slot: usize, t: f64) {
        let knots = self.basis.knots();
        let i = knots[1..knots.len() - 1].partition_point(|&knot| knot <= t);
        let s = t - knots[i];
        let k = self.joints();
        for (u, piece) in rates.u[slot].iter_mut().zip(&rates.pieces[i * k..]) {
            *u = piece_value(piece, s);
        }
        if !rates.phi[slot].is_empty() {
            self.basis.values_at(t, &mut rates.phi[slot]);
        }
    }

    /// The rates at `0`, the first step's start (kept where a step's end is).
    fn first_rates(&self, rates: &mut StepRates) {
        self.rates_at(rates, 2, 0.0);
    }

    /// Moves `rates` on to the step from `t = step h`: the last step's end is its start.
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 build of fly_end
    fn next_rates(&self, rates: &mut StepRates, step: usize, h: f64) {
        rates.u.swap(0, 2);
        rates.phi.swap(0, 2);
        let t = step as f64 * h;
        self.rates_at(rates, 1, t + 0.5 * h);
        self.rates_at(rates, 2, (step + 1) as f64 * h);
    }

    /// Joint `j`'s first knot value `u_j(t_0)`.
    pub fn start_rate(&self, j: usize) -> f64 {
        self.start_rates.get(j).copied().unwrap_or(0.0)
    }

    /// `integral_0^T |u|^2 dt`, exact: `sum_j lambda_j^T G lambda_j`, plus `2 s_j g_0^T lambda_j + s_j^2
    /// integral phi_0^2` for a joint that starts at the rate `s_j`.
    pub fn energy(&self) -> f64 {
        let n = self.basis.len();
        (0..self.joints())
            .map(|j| {
                self.basis
                    .energy_from(self.start_rate(j), &self.values[j * n..(j + 1) * n])
            })
            .sum()
    }

    /// `theta(T)` alone by `steps` RK4 steps: the search's flight, [`TreeControls::fly`]'s `theta(T)` to the
    /// last bit at a fraction of its cost (no derivative, a step's four maps side by side; nothing allocated
    /// per step).
    pub fn fly_theta(&self, steps: usize) -> f64 {
        self.fly_end(steps)[self.joints()]
    }

    /// `(r(T), theta(T))` alone by `steps` RK4 steps, [`TreeControls::fly`]'s `final_state` to the last bit
    /// (what a line search's trial needs). The AVX-512 build runs where the processor has it (two steps'
    /// eight lanes in one register, [`paired`]), else the AVX2 one (a step's four lanes in one register), each
    /// within `HOPRS_SIMD`'s cap ([`simd`]): the same operations in the same order (no fused multiply-adds), so
    /// the same bits as the portable build.
    pub fn fly_end(&self, steps: usize) -> Vec<f64> {
        #[cfg(target_arch = "x86_64")]
        if runs_avx512() {
            #[allow(unsafe_code)]
            // SAFETY: the processor supports AVX-512F (`simd::chosen` is at most its build).
            return unsafe { paired::fly_end_avx512(self, steps) };
        }
        #[cfg(target_arch = "x86_64")]
        if runs_avx2() {
            #[allow(unsafe_code)]
            // SAFETY: the processor supports AVX2 (`simd::chosen` is at most its build).
            return unsafe { fly_end_avx2(self, steps) };
        }
        self.fly_end_portable(steps)
    }

    /// [`TreeControls::fly_end`] in the portable build (SSE2 on x86_64), which every processor runs; tests
    /// compare it with the AVX2 build.
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 build, the map with it
    pub fn fly_end_portable(&self, steps: usize) -> Vec<f64> {
        let k = self.joints();
        let h = self.duration() / steps as f64;
        let mut b = self.stage_buffers(false);
        // `r` then `theta`, in one vector sized once.
        let mut end = self.start.to_vec();
        let r = &mut end[..k];
        let mut theta = self.start[k];
        self.first_rates(&mut b.rates);
        for step in 0..steps {
            self.next_rates(&mut b.rates, step, h);
            theta += self.theta_increment(&mut b, r, h);
            simpson(r, h, &b.rates.u);
        }
        give_back(b);
        end[k] = theta;
        end
    }

    /// The step's four stages' `(r, u)` side by side in `b`, from `r` and the step's rates.
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 build of fly_end
    fn stage_states(b: &mut StageBuffers, r: &[f64], h: f64) {
        let u = &b.rates.u;
        for (l, &(fraction, by, at, _)) in STAGES.iter().enumerate() {
            let c = fraction * h;
            for (j, &rj) in r.iter().enumerate() {
                b.r[j].0[l] = by.map_or(rj, |by| rj + c * u[by][j]);
                b.u[j].0[l] = u[at][j];
            }
        }
    }

    /// `theta`'s increment over one step of `h` from `r` under the rates in `b`: `sum_s w_s h/6 g(r_s, u_s)`,
    /// the four stages' rates in one map, summed in the order of [`TreeControls::fly`].
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 build of fly_end
    fn theta_increment(&self, b: &mut StageBuffers, r: &[f64], h: f64) -> f64 {
        Self::stage_states(b, r, h);
        let map = &mut b.derivatives.map;
        increment(self.tree.rate_into(map, &b.r, &b.u, self.momentum), h)
    }

    /// The flight's end by `steps` RK4 steps, with `theta(T)`'s exact gradient and (where `hessian`) Hessian; a
    /// step's four stages' rate gradients (or jets) side by side. The AVX-512 build (two steps' eight stages,
    /// [`paired`]) or the AVX2 one runs where the processor has it, with the same bits as the portable build
    /// (as [`TreeControls::fly_end`]'s).
    pub fn fly(&self, steps: usize, hessian: bool) -> TreeFlight {
        #[cfg(target_arch = "x86_64")]
        if runs_avx512() {
            #[allow(unsafe_code)]
            // SAFETY: the processor supports AVX-512F (`simd::chosen` is at most its build).
            return unsafe { paired::fly_avx512(self, steps, hessian) };
        }
        #[cfg(target_arch = "x86_64")]
        if runs_avx2() {
            #[allow(unsafe_code)]
            // SAFETY: the processor supports AVX2 (`simd::chosen` is at most its build).
            return unsafe { fly_avx2(self, steps, hessian) };
        }
        self.fly_portable(steps, hessian)
    }

    /// [`TreeControls::fly`] in the portable build; tests compare it with the AVX2 build.
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 build, the derivatives with it
    pub fn fly_portable(&self, steps: usize, hessian: bool) -> TreeFlight {
        let (k, n) = (self.joints(), self.basis.len());
        let h = self.duration() / steps as f64;
        let mut b = self.stage_buffers(true);
        let mut final_state = self.start.to_vec();
        let r = &mut final_state[..k];
        // dr/dlambda: joint j's row has its own n columns only, the same for every joint: one row kept.
        let mut dr = vec![0.0; n];
        let mut theta = self.start[k];
        let mut gradient = DVector::zeros(k * n);
        let mut hess = hessian.then(|| DMatrix::zeros(k * n, k * n));
        self.first_rates(&mut b.rates);
        for step in 0..steps {
            self.next_rates(&mut b.rates, step, h);
            theta += self.derivative_step(&mut b, r, &dr, h, (&mut gradient, hess.as_mut()));
            simpson(r, h, &b.rates.u);
            simpson(&mut dr, h, &b.rates.phi);
        }
        give_back(b);
        self.ended(final_state, theta, gradient, hess)
    }

    /// The derivatives' flight that ended at `final_state`'s `r(T)` and `theta`, with `theta(T)`'s gradient and
    /// the upper triangle of its Hessian (where there is one).
    pub(super) fn ended(
        &self,
        mut final_state: Vec<f64>,
        theta: f64,
        gradient: DVector<f64>,
        mut hessian: Option<DMatrix<f64>>,
    ) -> TreeFlight {
        if let Some(hess) = hessian.as_mut() {
            // The blocks below the diagonal, and the lower halves of the diagonal ones: exactly symmetric.
            hess.fill_lower_triangle_with_upper_triangle();
        }
        final_state[self.joints()] = theta;
        TreeFlight {
            final_state,
            gradient,
            hessian,
            energy: self.energy(),
        }
    }

    /// One step of the derivatives' flight from `r` (its rows `dr`) under the rates in `b`: the step's terms of
    /// `theta(T)`'s gradient and (where there is one) Hessian added, `theta`'s increment returned.
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 build, the derivatives with it
    fn derivative_step(
        &self,
        b: &mut StageBuffers,
        r: &[f64],
        dr: &[f64],
        h: f64,
        (gradient, hess): (&mut DVector<f64>, Option<&mut DMatrix<f64>>),
    ) -> f64 {
        Self::stage_states(b, r, h);
        let (ws, momentum) = (&mut b.derivatives, self.momentum);
        let rates = if hess.is_some() {
            self.tree.rate_jet_into(ws, &b.r, &b.u, momentum)
        } else {
            self.tree.rate_gradient_into(ws, &b.r, &b.u, momentum)
        };
        let rows = StepRows::new(dr, &b.rates.phi, h);
        rows.add_gradient(gradient.as_mut_slice(), (&ws.gradient, 0));
        if let Some(hess) = hess {
            rows.add_hessian(hess.as_mut_slice(), self.joints(), (&ws.hessian, 0));
        }
        increment(rates, h)
    }

    /// The motion at `samples` equally spaced times of `[0, T]`, each reached by RK4 steps of at most `T /
    /// steps` from the one before.
    pub fn sample(&self, steps: usize, samples: usize) -> TreeMotion {
        let k = self.joints();
        let duration = self.duration();
        let per = steps.div_ceil(samples.saturating_sub(1).max(1)).max(1);
        let mut b = self.stage_buffers(false);
        let mut state = self.start.to_vec();
        let mut motion = TreeMotion {
            times: Vec::with_capacity(samples),
            states: Vec::with_capacity(samples),
            rates: Vec::with_capacity(samples),
        };
        for s in 0..samples {
            let t = if samples > 1 {
                duration * s as f64 / (samples - 1) as f64
            } else {
                0.0
            };
            if s > 0 {
                let t0 = motion.times[s - 1];
                let h = (t - t0) / per as f64;
                for i in 0..per {
                    self.step(&mut b, &mut state, t0 + i as f64 * h, h);
                }
            }
            motion.times.push(t);
            motion.states.push(state.clone());
            self.rates_at(&mut b.rates, 0, t);
            motion.rates.push(b.rates.u[0].clone());
        }
        give_back(b);
        debug_assert_eq!(state.len(), k + 1);
        motion
    }

    /// One RK4 step of `h` from `t`.
    fn step(&self, b: &mut StageBuffers, state: &mut [f64], t: f64, h: f64) {
        let k = self.joints();
        for (slot, dt) in [0.0, 0.5 * h, h].into_iter().enumerate() {
            self.rates_at(&mut b.rates, slot, t + dt);
        }
        let (r, theta) = state.split_at_mut(k);
        theta[0] += self.theta_increment(b, r, h);
        simpson(r, h, &b.rates.u);
    }
}

thread_local! {
    /// The buffers of the thread's last flight, for its next: the search's flights are short (a few RK4 steps)
    /// and allocating their buffers took a twelfth of one (criterion-like timing of a 10-step flight).
    static SPARE: Cell<Option<StageBuffers>> = const { Cell::new(None) };
}

/// Keeps a flight's buffers for the thread's next flight.
fn give_back(b: StageBuffers) {
    SPARE.with(|spare| spare.set(Some(b)));
}

/// Whether the AVX2 build runs: the processor has AVX2 and `HOPRS_SIMD` allows no wider build
/// ([`simd::chosen`], asked once per process).
#[cfg(target_arch = "x86_64")]
fn runs_avx2() -> bool {
    simd::chosen() == Simd::Avx2
}

/// Whether the AVX-512 build runs: the processor has AVX-512F and `HOPRS_SIMD` does not cap it.
#[cfg(target_arch = "x86_64")]
fn runs_avx512() -> bool {
    simd::chosen() == Simd::Avx512
}

/// [`TreeControls::fly_end`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
fn fly_end_avx2(controls: &TreeControls<'_>, steps: usize) -> Vec<f64> {
    controls.fly_end_portable(steps)
}

/// [`TreeControls::fly`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
fn fly_avx2(controls: &TreeControls<'_>, steps: usize, hessian: bool) -> TreeFlight {
    controls.fly_portable(steps, hessian)
}

/// `theta`'s increment over a step of `h` from its four stages' rates: `sum_s w_s h/6 g_s`, stage after stage
/// (the same sum in every flight, so that their `theta(T)` agree to the bit).
#[inline(always)]
#[allow(clippy::inline_always)] // inlined whole into the AVX2 builds
fn increment(rates: Stages, h: f64) -> f64 {
    let mut sum = 0.0;
    for (l, &(.., w)) in STAGES.iter().enumerate() {
        sum += w * h / 6.0 * rates.0[l];
    }
    sum
}

/// RK4's (Simpson's) step of `x' = v(t)`: `x += h/6 (v(t) + 4 v(t + h/2) + v(t + h))`.
#[inline(always)]
#[allow(clippy::inline_always)] // inlined whole into the AVX2 builds
fn simpson(x: &mut [f64], h: f64, v: &[Vec<f64>; 3]) {
    for (m, x) in x.iter_mut().enumerate() {
        *x += h / 6.0 * (v[0][m] + 4.0 * v[1][m] + v[2][m]);
    }
}

/// A step's stages' rows in `lambda` as combinations of the step's four rows `v = (dr, phi(t), phi(t + h/2),
/// phi(t + h))` (joint `j`'s rows lie on its own `n` columns and are the same for every joint): stage `s`'s
/// r-row is `dr + c_s phi(t_by)`, its u-row `phi(t_at)`. A step's four stages then fold into one update of rank
/// four per block of joints, `sum_{alpha beta} C[alpha][beta] v_alpha v_beta^T`, instead of four of rank two.
struct StepRows<'a> {
    v: [&'a [f64]; 4],
    /// Per stage: the index in `v` of the rate its r-row is moved along and by how much (`c_s`; zero for the
    /// first), the index of its u-row, and its weight `w_s h / 6`.
    stages: [(usize, f64, usize, f64); STAGE_LANES],
}

impl<'a> StepRows<'a> {
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 builds
    fn new(dr: &'a [f64], phi: &'a [Vec<f64>; 3], h: f64) -> Self {
        Self {
            v: [dr, &phi[0], &phi[1], &phi[2]],
            stages: STAGES.map(|(fraction, by, at, w)| {
                (
                    1 + by.unwrap_or(0),
                    by.map_or(0.0, |_| fraction * h),
                    1 + at,
                    w * h / 6.0,
                )
            }),
        }
    }

    /// `x += sum_alpha c_alpha v_alpha[..]` (`x` one joint's `n` columns).
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 builds
    fn add(&self, x: &mut [f64], c: [f64; 4]) {
        let [v0, v1, v2, v3] = self.v;
        for ((((x, a), b), p), q) in x.iter_mut().zip(v0).zip(v1).zip(v2).zip(v3) {
            *x += c[0] * a + c[1] * b + c[2] * p + c[3] * q;
        }
    }

    /// Adds the step's `sum_s w_s grad g_s . [A_s; B_s]` (`g` the stages' rate gradients, `r` then `u`, in
    /// the lanes from `offset`: a step's own, or one of two steps' side by side).
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 builds
    fn add_gradient<const N: usize>(
        &self,
        gradient: &mut [f64],
        (g, offset): (&[Lanes<N>], usize),
    ) {
        let k = g.len() / 2;
        for (j, columns) in gradient.chunks_exact_mut(self.v[0].len()).enumerate() {
            let mut c = [0.0; 4];
            for (l, &(by, shift, at, weight)) in self.stages.iter().enumerate() {
                let (by_r, by_u) = (weight * g[j].0[offset + l], weight * g[k + j].0[offset + l]);
                c[0] += by_r;
                c[by] += by_r * shift;
                c[at] += by_u;
            }
            self.add(columns, c);
        }
    }

    /// Adds the step's `sum_s w_s [A_s; B_s]^T (hess g_s) [A_s; B_s]` to the blocks on and above the diagonal
    /// of `hessian` (`k n x k n`, column by column; `hg` the stages' `2k x 2k` rate Hessians, `r` then `u`, in
    /// the lanes from `offset`; the flight mirrors the blocks at its end): block `(a, b)`'s `C` gains `w_s
    /// (g_{r_a r_b} d_s d_s^T + g_{r_a u_b} d_s f_s^T + g_{u_a r_b} f_s d_s^T)` from each stage (`d_s`, `f_s`
    /// its rows' coordinates in `v`, `g_uu = 0`).
    #[inline(always)]
    #[allow(clippy::inline_always)] // inlined whole into the AVX2 builds
    fn add_hessian<const N: usize>(
        &self,
        hessian: &mut [f64],
        k: usize,
        (hg, offset): (&[Lanes<N>], usize),
    ) {
        let n = self.v[0].len();
        let (d, two_k) = (k * n, 2 * k);
        for b in 0..k {
            for a in 0..=b {
                let (rr, ru, ur) = (
                    hg[b * two_k + a],
                    hg[(k + b) * two_k + a],
                    hg[b * two_k + k + a],
                );
                let mut c = [[0.0; 4]; 4];
                for (l, &(by, shift, at, weight)) in self.stages.iter().enumerate() {
                    let (rr, ru, ur) = (
                        weight * rr.0[offset + l],
                        weight * ru.0[offset + l],
                        weight * ur.0[offset + l],
                    );
                    // d_s = e_0 + shift e_by, f_s = e_at.
                    c[0][0] += rr;
                    c[0][by] += rr * shift;
                    c[by][0] += rr * shift;
                    c[by][by] += rr * shift * shift;
                    c[0][at] += ru;
                    c[by][at] += ru * shift;
                    c[at][0] += ur;
                    c[at][by] += ur * shift;
                }
                if c.iter().flatten().all(|&x| x == 0.0) {
                    continue;
                }
                for p in 0..n {
                    let column: [f64; 4] = std::array::from_fn(|alpha| {
                        (0..4).map(|beta| c[alpha][beta] * self.v[beta][p]).sum()
                    });
                    let start = (b * n + p) * d + a * n;
                    self.add(&mut hessian[start..start + n], column);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::model::Robot;

    fn paper_tree() -> PlanarTree {
        crate::dynamics::tree::tests::paper_tree(&Robot::default())
    }

    const LAMBDA: [f64; 8] = [-0.05, -0.23, -0.26, -0.22, 0.30, 0.12, 0.03, -0.21];

    #[test]
    fn the_paper_robot_flies_as_eq_3_does() {
        let tree = paper_tree();
        let basis = SplineBasis::uniform(5.0, 5).unwrap();
        let start = [0.0, 0.0, 0.0];
        let controls = TreeControls {
            tree: &tree,
            basis: &basis,
            values: &LAMBDA,
            start: &start,
            start_rates: &[],
            momentum: 0.0,
        };
        let flight = controls.fly(200, false);
        let (v1, v2) = LAMBDA.split_at(4);
        let q = crate::dynamics::flight::final_state(
            &Robot::default(),
            &basis,
            v1,
            v2,
            nalgebra::Vector3::zeros(),
            200,
        );
        for (a, b) in flight.final_state.iter().zip(q.iter()) {
            assert!((a - b).abs() < 1e-13, "{a} {b}");
        }
        assert!((flight.energy - basis.energy(v1) - basis.energy(v2)).abs() < 1e-14);
        let motion = controls.sample(200, 11);
        let last = motion.states.last().unwrap();
        assert!(last
            .iter()
            .zip(&flight.final_state)
            .all(|(a, b)| (a - b).abs() < 1e-13));
        assert!(motion.rates[0]
            .iter()
            .chain(motion.rates[10].iter())
            .all(|u| u.abs() < 1e-15));
    }

    #[test]
    fn every_flight_of_the_same_steps_ends_at_the_same_theta() {
        let tree = crate::dynamics::tree::tests::mixed_tree(3.0);
        let basis = SplineBasis::uniform(0.7, 4).unwrap();
        let values: Vec<f64> = (0..15).map(|i| (1.7 * f64::from(i)).sin()).collect();
        let start = [0.1, -0.2, 0.05, 0.3, -0.4, 0.2];
        let controls = TreeControls {
            tree: &tree,
            basis: &basis,
            values: &values,
            start: &start,
            start_rates: &[],
            momentum: 0.15,
        };
        // 37 steps straddle the knots; 1 and 37 leave the paired flight a last step alone.
        let bits = |q: Vec<f64>| q.into_iter().map(f64::to_bits).collect::<Vec<_>>();
        for steps in [1, 4, 37] {
            // The end alone (the dispatched build, AVX-512 or AVX2 where the processor has it, the portable
            // one and the paired one in the portable build) is the derivatives' flight's end to the last bit.
            let end = bits(controls.fly_end(steps));
            assert_eq!(end, bits(controls.fly_end_portable(steps)));
            assert_eq!(end, bits(controls.fly_end_paired(steps)));
            assert_eq!(end, bits(controls.fly(steps, true).final_state));
            // The derivatives' flight likewise (the dispatched build and the paired one), gradient and Hessian
            // and all.
            for hessian in [false, true] {
                let portable = controls.fly_portable(steps, hessian);
                for fast in [
                    controls.fly(steps, hessian),
                    controls.fly_paired(steps, hessian),
                ] {
                    assert_eq!(bits(fast.final_state), bits(portable.final_state.clone()));
                    assert_eq!(
                        bits(fast.gradient.as_slice().to_vec()),
                        bits(portable.gradient.as_slice().to_vec())
                    );
                    let hessians = [&fast.hessian, &portable.hessian]
                        .map(|h| h.as_ref().map(|h| bits(h.as_slice().to_vec())));
                    assert_eq!(hessians[0], hessians[1]);
                }
            }
            let theta = controls.fly_theta(steps).to_bits();
            assert_eq!(theta, controls.fly(steps, false).final_state[5].to_bits());
            assert_eq!(theta, controls.fly(steps, true).final_state[5].to_bits());
        }
        let energy = controls.energy().to_bits();
        assert_eq!(energy, controls.fly(1, false).energy.to_bits());
    }

    #[test]
    fn theta_derivatives_are_exact_and_rk4_converges_at_order_four() {
        let tree = paper_tree();
        let basis = SplineBasis::uniform(1.0, 5).unwrap();
        let start = [0.2, 0.1, -0.3];
        let values: Vec<f64> = LAMBDA.iter().map(|v| 3.0 * v).collect();
        let flight_of = |values: &[f64], steps| {
            TreeControls {
                tree: &tree,
                basis: &basis,
                values,
                start: &start,
                start_rates: &[],
                momentum: 0.4,
            }
            .fly(steps, true)
        };
        let flight = flight_of(&values, 100);
        let hessian = flight.hessian.clone().unwrap();
        // The gradient alone (the search's flight) is the same, by one order of the map fewer.
        let plain = TreeControls {
            tree: &tree,
            basis: &basis,
            values: &values,
            start: &start,
            start_rates: &[],
            momentum: 0.4,
        }
        .fly(100, false);
        assert!(plain.hessian.is_none());
        assert_eq!(plain.gradient, flight.gradient);
        assert_eq!(plain.final_state, flight.final_state);
        assert_eq!(hessian, hessian.transpose());
        let h = 1e-5;
        for i in 0..values.len() {
            let (mut up, mut down) = (values.clone(), values.clone());
            up[i] += h;
            down[i] -= h;
            let (fu, fd) = (flight_of(&up, 100), flight_of(&down, 100));
            let slope = (fu.final_state[2] - fd.final_state[2]) / (2.0 * h);
            assert!(
                (slope - flight.gradient[i]).abs() < 1e-8,
                "{slope} {}",
                flight.gradient[i]
            );
            for j in 0..values.len() {
                let curve = (fu.gradient[j] - fd.gradient[j]) / (2.0 * h);
                assert!((curve - hessian[(j, i)]).abs() < 1e-7);
            }
        }
        let exact = flight_of(&values, 3200).final_state[2];
        let errors: Vec<f64> = [25, 50, 100]
            .iter()
            .map(|&s| (flight_of(&values, s).final_state[2] - exact).abs())
            .collect();
        for pair in errors.windows(2) {
            let order = (pair[0] / pair[1]).log2();
            assert!((3.7..4.3).contains(&order), "{errors:?}");
        }
    }
}
