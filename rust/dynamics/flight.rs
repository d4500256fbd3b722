//! The hot loop: fixed-step RK4 of Eq. 3 over one knot interval, specialised to cubic controls.
//!
//! On an interval the controls are the cubics `p1`, `p2`, so RK4's `psi` and `l` components are Simpson's
//! rule on a cubic and exact: `l` at each step start is the closed-form integral of `p2`, the same number
//! RK4's recursion gives up to rounding. Only `theta` needs the stages, and its increments then depend on no
//! earlier step, so the steps are evaluated `LANES` at a time in plain arrays that the compiler turns into
//! SIMD; the four stage fractions of a step share one division. Every stage still evaluates its cubic by
//! Horner's rule and the result is classical RK4 to rounding.
//!
//! The arithmetic is written without fused multiply-adds and in a fixed order, so the SIMD builds chosen at
//! run time (AVX-512, AVX2; capped by `HOPRS_SIMD`, [`crate::dynamics::simd`]) and the portable one give
//! bit-identical results.

// The kernel must be inlined into each target-feature build to be compiled for that instruction set.
#![allow(clippy::inline_always)]

use nalgebra::Vector3;

use crate::controls::basis::SplineBasis;
use crate::controls::spline::{piece_integral, Piece};
use crate::dynamics::model::Robot;
use crate::dynamics::multibody::MomentumMap;
use crate::dynamics::simd::{self, Simd};

/// Steps evaluated together: one plain loop over a chunk's steps, with no dependence between them, that the
/// compiler's loop vectoriser turns into SIMD.
const CHUNK: usize = 64;

/// Steps a vectorised loop takes at once (eight f64 lanes).
const PAD: usize = 8;

/// `0, 1, 2, ...` as floats, so that step times need no integer conversion in the loop.
const COUNT: [f64; CHUNK] = {
    let mut c = [0.0; CHUNK];
    let mut k = 0;
    while k < CHUNK {
        c[k] = k as f64;
        k += 1;
    }
    c
};

/// `p(s)` by Horner's rule.
#[inline(always)]
fn cubic(p: &Piece, s: f64) -> f64 {
    ((p[3] * s + p[2]) * s + p[1]) * s + p[0]
}

/// The change of `theta` over `steps` RK4 steps on an interval of width `width` whose controls are the
/// cubics `p1`, `p2`, from leg extension `l0`; `root` is `sqrt(m)`.
///
/// With `J = m r^2`, `r = l + d`, the body rate is `(L0 - J u1) / (I + J) = (L0 + I u1) / (I + J) - u1`,
/// so a step's increment `h/6 (f1 + 2 f2 + 2 f3 + f4)` is `h/6 sum_i c_i w_i / D_i` minus Simpson's rule of
/// `u1`, with `w = L0 + I u1` and `D = I + J = I + rho^2`, `rho = sqrt(m) r`. Summed over the steps, the
/// Simpson part is `psi`'s exact change. `w` is a cubic and `rho` at a step start a quartic in the local time.
#[inline(always)]
fn theta_change(
    robot: &Robot,
    root: f64,
    p1: &Piece,
    p2: &Piece,
    l0: f64,
    width: f64,
    steps: usize,
) -> f64 {
    let h = width / steps as f64;
    let inertia = robot.body_inertia;
    let w: Piece = [
        robot.momentum + inertia * p1[0],
        inertia * p1[1],
        inertia * p1[2],
        inertia * p1[3],
    ];
    let g = 0.5 * h * root;
    let offset: Piece = [g * p2[0], g * p2[1], g * p2[2], g * p2[3]];
    let rho = [
        root * (l0 + robot.upper_leg),
        root * p2[0],
        root * p2[1] / 2.0,
        root * p2[2] / 3.0,
        root * p2[3] / 4.0,
    ];
    let mut total = [0.0; CHUNK];
    for first in (0..steps).step_by(CHUNK) {
        let m = CHUNK.min(steps - first);
        // Whole vectors only: the steps past `m` are computed and dropped, which is cheaper than a scalar tail.
        let padded = m.next_multiple_of(PAD).min(CHUNK);
        let base = first as f64;
        for (t, c) in total[..padded].iter_mut().zip(&COUNT[..padded]) {
            let s = (base + c) * h;
            let (mid, end) = (s + 0.5 * h, s + h);
            let (wa, wm, wb) = (cubic(&w, s), cubic(&w, mid), cubic(&w, end));
            let (ka, km) = (cubic(&offset, s), cubic(&offset, mid));
            // Stage values of rho: at l, l + h/2 k1, l + h/2 k2, l + h k3 (k_i = u2 at the stage time).
            let r1 = (((rho[4] * s + rho[3]) * s + rho[2]) * s + rho[1]) * s + rho[0];
            let r2 = r1 + ka;
            let r3 = r1 + km;
            let r4 = r3 + km;
            let (d1, d2, d3, d4) = (
                inertia + r1 * r1,
                inertia + r2 * r2,
                inertia + r3 * r3,
                inertia + r4 * r4,
            );
            // w1/D1 + 2 w2 (1/D2 + 1/D3) + w4/D4 (w2 = w3) over the common denominator: one division.
            let (d14, d23) = (d1 * d4, d2 * d3);
            let ends = wa * d4 + wb * d1;
            let middle = wm * (d2 + d3);
            let rate = (ends * d23 + (middle + middle) * d14) / (d14 * d23);
            *t += if *c < m as f64 { rate } else { 0.0 };
        }
    }
    // A fixed pairwise order, the same for every build.
    let mut span = CHUNK;
    while span > 1 {
        span /= 2;
        for k in 0..span {
            total[k] += total[k + span];
        }
    }
    total[0] * (h / 6.0) - piece_integral(p1, width)
}

/// `q(T)` by RK4 with `steps` steps over the knot intervals of `basis` (split as evenly as whole numbers
/// allow, so that no step crosses a knot), for the controls with interior knot values `v1`, `v2`, from
/// `start`. Inlined whole into each build below, so that building the pieces is compiled for it too.
#[inline(always)]
fn final_state_body(
    robot: &Robot,
    basis: &SplineBasis,
    v1: &[f64],
    v2: &[f64],
    start: Vector3<f64>,
    steps: usize,
) -> Vector3<f64> {
    let knots = basis.knots();
    let n = knots.len() - 1;
    let root = robot.leg_mass.sqrt();
    let mut q = start;
    for i in 0..n {
        let (p1, p2) = (basis.control_piece(0, v1, i), basis.control_piece(1, v2, i));
        let width = knots[i + 1] - knots[i];
        let here = crate::dynamics::ode::steps_in(steps, n, i);
        q.z += theta_change(robot, root, &p1, &p2, q.y, width, here);
        q.x += piece_integral(&p1, width);
        q.y += piece_integral(&p2, width);
    }
    q
}

/// The signature of [`final_state`] and [`final_state_built`] and of their builds, for the robot's model `M`.
type Build<M> = fn(&M, &SplineBasis, &[f64], &[f64], Vector3<f64>, usize) -> Vector3<f64>;

/// Defines one build of a loop body (`final_state_body` for [`Robot`], `final_state_built_body` for
/// [`MomentumMap`]), compiled for the target features given.
macro_rules! build {
    ($(#[$doc:meta])* $vis:vis $name:ident, $body:ident, $model:ty $(, $feature:literal)?) => {
        $(#[$doc])*
        $(#[target_feature(enable = $feature)])?
        #[inline(never)]
        $vis fn $name(
            model: &$model,
            basis: &SplineBasis,
            v1: &[f64],
            v2: &[f64],
            start: Vector3<f64>,
            steps: usize,
        ) -> Vector3<f64> {
            $body(model, basis, v1, v2, start, steps)
        }
    };
}

#[cfg(target_arch = "x86_64")]
build!(final_state_avx512, final_state_body, Robot, "avx512f");
#[cfg(target_arch = "x86_64")]
build!(final_state_avx2, final_state_body, Robot, "avx2");
build!(
    /// The portable build of [`final_state`] (SSE2 on x86_64), which every processor runs; tests compare it
    /// with the SIMD builds.
    pub final_state_portable, final_state_body, Robot
);
#[cfg(target_arch = "x86_64")]
build!(built_avx512, final_state_built_body, MomentumMap, "avx512f");
#[cfg(target_arch = "x86_64")]
build!(built_avx2, final_state_built_body, MomentumMap, "avx2");
build!(
    /// The portable build of [`final_state_built`], which every processor runs.
    pub final_state_built_portable, final_state_built_body, MomentumMap
);

/// The widest of a loop's builds the processor runs within `HOPRS_SIMD`'s cap ([`simd::chosen`]), chosen
/// once into `cell`.
macro_rules! chosen {
    ($cell:ident, $model:ty, $avx512:ident, $avx2:ident, $portable:ident) => {{
        static $cell: std::sync::OnceLock<Build<$model>> = std::sync::OnceLock::new();
        *$cell.get_or_init(|| {
            #[cfg(target_arch = "x86_64")]
            {
                if simd::chosen() == Simd::Avx512 {
                    // SAFETY: the processor supports AVX-512F: `chosen` is at most the processor's build.
                    return |r, b, v1, v2, q, n| unsafe { $avx512(r, b, v1, v2, q, n) };
                }
                if simd::chosen() == Simd::Avx2 {
                    // SAFETY: the processor supports AVX2: `chosen` is at most the processor's build.
                    return |r, b, v1, v2, q, n| unsafe { $avx2(r, b, v1, v2, q, n) };
                }
            }
            $portable
        })
    }};
}

/// `q(T)` by fixed-step RK4 (`steps` over `[0, T]`) for the spline controls with interior knot values `v1`,
/// `v2` of `basis`, from `start`; the widest SIMD build the processor runs is used.
#[inline]
pub fn final_state(
    robot: &Robot,
    basis: &SplineBasis,
    v1: &[f64],
    v2: &[f64],
    start: Vector3<f64>,
    steps: usize,
) -> Vector3<f64> {
    #[allow(unsafe_code)]
    let build = chosen!(
        EQ3,
        Robot,
        final_state_avx512,
        final_state_avx2,
        final_state_portable
    );
    build(robot, basis, v1, v2, start, steps)
}

/// `sum_k (n1/d1 + 2 (n2/d2 + n3/d3) + n4/d4)` over the first `m` steps of a chunk, each step's four stage
/// fractions `part(stage, k)` over their common denominator: one division a step.
#[inline(always)]
fn stage_sum(
    stage: &[[[f64; CHUNK]; 6]; 4],
    m: usize,
    part: impl Fn(&[[f64; CHUNK]; 6], usize) -> (f64, f64),
) -> f64 {
    let [s1, s2, s3, s4] = stage;
    let mut total = 0.0;
    for k in 0..m {
        let ((n1, d1), (n2, d2), (n3, d3), (n4, d4)) =
            (part(s1, k), part(s2, k), part(s3, k), part(s4, k));
        let (d14, d23) = (d1 * d4, d2 * d3);
        let ends = n1 * d4 + n4 * d1;
        let middle = n2 * d3 + n3 * d2;
        total += (ends * d23 + (middle + middle) * d14) / (d14 * d23);
    }
    total
}

/// `q(T)` by fixed-step RK4 for a robot whose body rate depends on `psi` and `u2` too (the momentum map of
/// [`crate::dynamics::multibody`]), with the same step grid as [`final_state`]: `psi` and `l` at each step's
/// start are the exact integrals of their cubics (RK4's Simpson's rule), and the stages take RK4's own
/// values of `psi` and `l`. As in the hot loop, the steps are evaluated a chunk at a time in plain arrays
/// (the sines and cosines of the hip's offset first, where it has one) and a step's four stage fractions
/// share one division.
#[inline(always)]
fn final_state_built_body(
    map: &MomentumMap,
    basis: &SplineBasis,
    v1: &[f64],
    v2: &[f64],
    start: Vector3<f64>,
    steps: usize,
) -> Vector3<f64> {
    let knots = basis.knots();
    let n = knots.len() - 1;
    let mut q = start;
    // Per stage: psi, l, u1, u2, and the hip's projections p, q.
    let mut stage = [[[0.0; CHUNK]; 6]; 4];
    for i in 0..n {
        let (p1, p2) = (basis.control_piece(0, v1, i), basis.control_piece(1, v2, i));
        let width = knots[i + 1] - knots[i];
        let here = crate::dynamics::ode::steps_in(steps, n, i);
        let h = width / here as f64;
        let mut change = 0.0;
        for first in (0..here).step_by(CHUNK) {
            let m = CHUNK.min(here - first);
            for k in 0..m {
                let s = (first + k) as f64 * h;
                let (psi, l) = (q.x + piece_integral(&p1, s), q.y + piece_integral(&p2, s));
                let (mid, end) = (s + 0.5 * h, s + h);
                let (a1, a2) = (cubic(&p1, s), cubic(&p2, s));
                let (m1, m2) = (cubic(&p1, mid), cubic(&p2, mid));
                let (e1, e2) = (cubic(&p1, end), cubic(&p2, end));
                let values = [
                    [psi, l, a1, a2],
                    [psi + 0.5 * h * a1, l + 0.5 * h * a2, m1, m2],
                    [psi + 0.5 * h * m1, l + 0.5 * h * m2, m1, m2],
                    [psi + h * m1, l + h * m2, e1, e2],
                ];
                for (st, v) in stage.iter_mut().zip(values) {
                    for (row, x) in st.iter_mut().zip(v) {
                        row[k] = x;
                    }
                }
            }
            if map.turns() {
                for st in &mut stage {
                    let [psi, _, _, _, p, q] = st;
                    for ((psi, p), q) in psi[..m].iter().zip(&mut p[..m]).zip(&mut q[..m]) {
                        (*p, *q) = map.hip_projection(*psi);
                    }
                }
            }
            change += if map.turns() {
                stage_sum(&stage, m, |s, k| {
                    map.fraction(s[1][k], s[4][k], s[5][k], s[2][k], s[3][k])
                })
            } else {
                stage_sum(&stage, m, |s, k| {
                    map.fraction_centred(s[1][k], s[2][k], s[3][k])
                })
            };
        }
        q.z += change * (h / 6.0);
        q.x += piece_integral(&p1, width);
        q.y += piece_integral(&p2, width);
    }
    q
}

/// `q(T)` by fixed-step RK4 for the whole robot's momentum map `map` (see `final_state_built_body`), with
/// the widest SIMD build the processor runs.
#[inline]
pub fn final_state_built(
    map: &MomentumMap,
    basis: &SplineBasis,
    v1: &[f64],
    v2: &[f64],
    start: Vector3<f64>,
    steps: usize,
) -> Vector3<f64> {
    #[allow(unsafe_code)]
    let build = chosen!(
        BUILT,
        MomentumMap,
        built_avx512,
        built_avx2,
        final_state_built_portable
    );
    build(map, basis, v1, v2, start, steps)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::multibody::Links;
    use crate::dynamics::ode;

    #[test]
    fn built_loop_is_classical_rk4() {
        let robot = Robot {
            momentum: 0.1,
            links: Links {
                body_mass: 15.0,
                hip: [0.08, 0.03],
                thigh_mass: 2.0,
                thigh_inertia: 0.03,
                thigh_com: [0.2, -0.01],
                foot_inertia: 0.02,
            },
            ..Robot::default()
        };
        let map = robot.momentum_map();
        let basis = SplineBasis::uniform(5.0, 5).unwrap();
        let (v1, v2) = ([0.2, -0.3, 0.25, -0.1], [0.1, 0.05, -0.2, 0.15]);
        let start = Vector3::new(0.1, 0.05, -0.2);
        let fast = final_state_built(&map, &basis, &v1, &v2, start, 50);
        // The generic RK4 of the state equation over the same grid.
        let mut q = start;
        let knots = basis.knots();
        for i in 0..5 {
            let (p1, p2) = (basis.piece(&v1, i), basis.piece(&v2, i));
            let f = |t: f64, q: &Vector3<f64>| {
                let s = t - knots[i];
                let u = nalgebra::Vector2::new(cubic(&p1, s), cubic(&p2, s));
                Vector3::new(u.x, u.y, map.rate(q.x, q.y, u.x, u.y))
            };
            q = ode::fixed(&f, knots[i], knots[i + 1], q, 10, &mut |_, _| {});
        }
        assert!((fast - q).amax() < 1e-14, "{fast} vs {q}");
    }
}
