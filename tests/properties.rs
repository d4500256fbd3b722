//! Property tests of the core over its documented ranges (proptest, a bounded number of cases each; set
//! `PROPTEST_CASES` for a longer run): the spline and its exact integrals, the sensitivities, the swarm's
//! box and bests, and the polish's answers. RK4's order is checked on fixed controls in
//! `tests/test_integration.py`: on random ones its leading error terms can cancel at a given step size
//! (orders from 1.4 to 7 between neighbouring steps were seen), so a random-problem order is no property.

use std::ops::ControlFlow;

use hoprs::dynamics::limits::Limits;
use hoprs::dynamics::multibody::Links;
use hoprs::optim::pso::run;
use hoprs::planning::solvers::polish::polish;
use hoprs::{
    jacobian, Accuracy, Objective, Planner, PolishSettings, Problem, Robot, Spline, Stream,
    SwarmConfig,
};
use nalgebra::Vector3;
use proptest::prelude::*;

/// Cases per property unless `PROPTEST_CASES` says otherwise: enough to catch a broken invariant, few enough
/// for CI.
fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases: std::env::var("PROPTEST_CASES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(cases),
        ..ProptestConfig::default()
    }
}

/// A problem of the documented ranges, with no limits so that any knot values are a motion.
fn problem() -> impl Strategy<Value = Problem> {
    (
        1.0..40.0_f64,
        1.0..20.0_f64,
        0.2..1.0_f64,
        -1.0..1.0_f64,
        1.0..8.0_f64,
        3_usize..9,
        prop::array::uniform3(-0.8..0.8_f64),
        // The paper's robot, or the whole robot: a finite body, an offset hip, a thigh, the foot's inertia.
        prop::option::of((
            5.0..50.0_f64,
            prop::array::uniform2(-0.2..0.2_f64),
            0.0..3.0_f64,
            0.0..0.1_f64,
        )),
    )
        .prop_map(
            |(inertia, mass, upper, momentum, duration, intervals, target, built)| Problem {
                robot: Robot {
                    body_inertia: inertia,
                    leg_mass: mass,
                    upper_leg: upper,
                    momentum,
                    limits: Limits::NONE,
                    links: built.map_or(Links::PAPER, |(body_mass, hip, thigh_mass, rotor)| {
                        Links {
                            body_mass,
                            hip,
                            thigh_mass,
                            thigh_inertia: rotor,
                            thigh_com: [0.5 * upper, 0.0],
                            foot_inertia: rotor,
                        }
                    }),
                },
                duration,
                intervals,
                target: Vector3::from(target),
                accuracy: Accuracy::Steps(40 * intervals),
                ..Problem::default()
            },
        )
}

/// `D` knot values in `[-0.5, 0.5]` for a problem's dimension.
fn with_params(problem: Problem) -> impl Strategy<Value = (Problem, Vec<f64>)> {
    let d = 2 * (problem.intervals - 1);
    (Just(problem), prop::collection::vec(-0.5..0.5_f64, d))
}

/// A control at `samples + 1` points over `[0, T]` by Simpson's rule, to compare with the exact integrals.
fn simpson(f: impl Fn(f64) -> f64, t: f64, samples: usize) -> f64 {
    let h = t / samples as f64;
    let inner: f64 = (1..samples)
        .map(|k| f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 })
        .sum();
    h / 3.0 * (f(0.0) + inner + f(t))
}

proptest! {
    #![proptest_config(config(48))]

    #[test]
    fn the_spline_interpolates_and_integrates_exactly(values in prop::collection::vec(-2.0..2.0_f64, 3..12)) {
        let knots: Vec<f64> = (0..values.len()).map(|i| i as f64 * 0.7).collect();
        let s = Spline::natural(&knots, &values).unwrap();
        for (t, v) in knots.iter().zip(&values) {
            prop_assert!((s.value(*t) - v).abs() < 1e-12);
        }
        let end = *knots.last().unwrap();
        // Simpson's rule is exact for cubic pieces when its nodes include the knots; 2000 panels do.
        prop_assert!((s.integral() - simpson(|t| s.value(t), end, 2000)).abs() < 1e-9);
        prop_assert!((s.integral_of_square() - simpson(|t| s.value(t).powi(2), end, 2000)).abs() < 1e-7);
    }

    #[test]
    fn the_sensitivities_are_the_derivative((p, lambda) in problem().prop_flat_map(with_params)) {
        let planner = Planner::new(p).unwrap();
        let jac = jacobian(&planner, &lambda).unwrap();
        let h = 1e-6;
        for k in 0..lambda.len() {
            let (mut up, mut down) = (lambda.clone(), lambda.clone());
            up[k] += h;
            down[k] -= h;
            let fd = (planner.final_state(&up).unwrap() - planner.final_state(&down).unwrap()) / (2.0 * h);
            for r in 0..3 {
                prop_assert!((fd[r] - jac[(r, k)]).abs() < 1e-7 * (1.0 + jac[(r, k)].abs()));
            }
        }
    }

    #[test]
    fn the_polish_returns_finite_answers_that_it_can_vouch_for((p, start) in problem().prop_flat_map(with_params)) {
        let planner = Planner::new(p).unwrap();
        let out = polish(&planner, &start, &PolishSettings::default()).unwrap();
        prop_assert!(out.params.iter().all(|v| v.is_finite()) && out.energy.is_finite());
        prop_assert!(out.kkt_residual.is_finite());
        if out.converged {
            let q = planner.final_state(&out.params).unwrap();
            prop_assert!((q - planner.problem().target).amax() <= 1e-12);
            prop_assert!((out.energy - planner.energy(&out.params)).abs() <= 1e-12 * (1.0 + out.energy));
        }
    }
}

/// A bowl with its minimum off the origin, for the swarm.
struct Bowl(Vec<f64>);

impl Objective for Bowl {
    fn dimension(&self) -> usize {
        self.0.len()
    }
    fn cost(&self, x: &[f64]) -> f64 {
        x.iter().zip(&self.0).map(|(a, b)| (a - b).powi(2)).sum()
    }
}

proptest! {
    #![proptest_config(config(32))]

    #[test]
    fn the_swarms_best_stays_in_its_box_and_never_worsens(
        centre in prop::collection::vec(-2.0..2.0_f64, 1..6),
        particles in 2_usize..20,
        iterations in 1_usize..40,
        half_width in 0.1..3.0_f64,
        seed in any::<u64>(),
    ) {
        let d = centre.len();
        let swarm = SwarmConfig { particles, iterations, ..SwarmConfig::paper(d, half_width, 0.2 * half_width) };
        let mut in_box = true;
        let result = run(&Bowl(centre), &swarm, &Stream::new(seed), false, |p| {
            in_box &= p.best.iter().all(|v| v.abs() <= half_width);
            ControlFlow::Continue(())
        }).unwrap();
        prop_assert!(in_box);
        prop_assert!(result.best.iter().all(|v| v.abs() <= half_width));
        prop_assert!(result.history.windows(2).all(|w| w[1] <= w[0]), "{:?}", result.history);
        prop_assert_eq!(result.history.len(), iterations);
    }
}

/// The highest value of `f` on `[0, T]` by a dense search: a grid of `samples` points, every local maximum
/// of the grid within `1e-6` of the best refined by golden-section search on the cells beside it.
fn dense_highest(f: &dyn Fn(f64) -> f64, duration: f64, samples: usize) -> f64 {
    let h = duration / samples as f64;
    let values: Vec<f64> = (0..=samples).map(|i| f(i as f64 * h)).collect();
    let best = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let r = 0.5 * (5.0_f64.sqrt() - 1.0);
    let mut highest = best;
    for i in 0..=samples {
        let left = if i == 0 {
            f64::NEG_INFINITY
        } else {
            values[i - 1]
        };
        let right = values.get(i + 1).copied().unwrap_or(f64::NEG_INFINITY);
        if values[i] < best - 1e-6 || values[i] < left || values[i] < right {
            continue;
        }
        let (mut a, mut b) = ((i as f64 - 1.0) * h, (i as f64 + 1.0) * h);
        (a, b) = (a.max(0.0), b.min(duration));
        for _ in 0..120 {
            let (x, y) = (b - r * (b - a), a + r * (b - a));
            if f(x) > f(y) {
                b = y;
            } else {
                a = x;
            }
        }
        highest = highest.max(f(a)).max(f(b));
    }
    highest
}

proptest! {
    #![proptest_config(config(24))]

    /// `f(t) = c t + F(t)`, `F` a random trigonometric polynomial: its extremes from the sign changes of
    /// `f' = c + F'` equal a dense search's, also where `c` puts a (near-)double root at the peak of `F'`.
    #[test]
    fn the_extremes_of_a_fourier_quantity_are_those_of_a_dense_search(
        values in prop::collection::vec(-1.0..1.0_f64, 2..17),
        delta in prop_oneof![Just(0.0), Just(1e-12), Just(-1e-9), Just(1e-6), -1.0..1.0_f64],
    ) {
        use hoprs::controls::trigonometric::Trigonometric;
        let duration = 5.0;
        let omega = 2.0 * std::f64::consts::PI / duration;
        let pairs: Vec<(f64, f64)> = values.chunks_exact(2).map(|c| (c[0], c[1])).collect();
        let part = Trigonometric::new(omega, 0.0, pairs);
        let slope = part.derivative();
        let peak = (0..=20_000)
            .map(|i| duration * f64::from(i) / 20_000.0)
            .max_by(|&a, &b| slope.derivative_at(0, a).total_cmp(&slope.derivative_at(0, b)))
            .unwrap();
        let c = delta - slope.derivative_at(0, peak);
        // f' = c + F' as a series: F' has no constant term.
        let mut coefficients = vec![c];
        for k in 0..values.len() / 2 {
            let kw = (k + 1) as f64 * omega;
            coefficients.extend([kw * values[2 * k + 1], -kw * values[2 * k]]);
        }
        let g = Trigonometric::from_coefficients(omega, &coefficients);
        let f = |t: f64| c * t + part.derivative_at(0, t);
        let mut times = vec![0.0, duration];
        times.extend(g.sign_changes(0.0, duration));
        let highest = times.iter().map(|&t| f(t)).fold(f64::NEG_INFINITY, f64::max);
        let lowest = times.iter().map(|&t| f(t)).fold(f64::INFINITY, f64::min);
        let dense_high = dense_highest(&f, duration, 200_000);
        let dense_low = -dense_highest(&|t| -f(t), duration, 200_000);
        prop_assert!((highest - dense_high).abs() <= 1e-12, "{} against {}", highest, dense_high);
        prop_assert!((lowest - dense_low).abs() <= 1e-12, "{} against {}", lowest, dense_low);
    }
}
