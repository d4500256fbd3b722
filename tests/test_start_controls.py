"""Plans from mid-flight: controls whose first knot value is given (``Problem.start_controls``), against SciPy's
``CubicSpline`` through that value, a quadrature of the energy, DOP853 and an independent SLSQP solve; the
refusals; and ``(0, 0)`` giving the plans from rest bit for bit."""

from dataclasses import replace

import numpy as np
import pytest
from reference import reference
from scipy.integrate import quad
from scipy.interpolate import CubicSpline
from scipy.optimize import minimize

import hoprs

MOVING = hoprs.Problem(start_controls=(0.3, 0.05))


def splines(problem: hoprs.Problem, lam: np.ndarray) -> list[CubicSpline]:
    knots = np.linspace(0.0, problem.duration, problem.intervals + 1)
    n = problem.intervals - 1
    return [
        CubicSpline(knots, np.r_[problem.start_controls[c], lam[c * n : (c + 1) * n], 0.0], bc_type="natural")
        for c in range(2)
    ]


def test_the_controls_are_the_natural_spline_through_the_first_value() -> None:
    lam = 0.2 * np.random.default_rng(1).standard_normal(MOVING.dimension)
    motion = hoprs.simulate(MOVING, lam, samples=1001)
    for c, s in enumerate(splines(MOVING, lam)):
        np.testing.assert_allclose(motion.u[:, c], s(motion.t), atol=1e-14)
    np.testing.assert_allclose(motion.u[[0, -1]], [MOVING.start_controls, (0.0, 0.0)], atol=1e-15)
    knots = np.linspace(0.0, MOVING.duration, MOVING.intervals + 1)
    energy = sum(
        quad(lambda t, s=s: s(t) ** 2, 0.0, MOVING.duration, points=knots[1:-1], epsabs=1e-15)[0]
        for s in splines(MOVING, lam)
    )
    assert motion.energy == pytest.approx(energy, rel=1e-13)
    np.testing.assert_allclose(motion.q, reference(MOVING, lam, motion.t), atol=1e-9)


def test_the_optimum_from_a_moving_start_matches_an_independent_slsqp_solve() -> None:
    res = hoprs.optimize(MOVING)
    assert res.polish_converged and np.max(np.abs(res.terminal_residual)) <= 1e-10
    fine = np.linspace(0.0, MOVING.duration, 4001)

    def energy(lam: np.ndarray) -> float:
        return float(sum(np.trapezoid(s(fine) ** 2, fine) for s in splines(MOVING, lam)))

    target = np.asarray(MOVING.target)
    independent = minimize(
        energy,
        res.params + 0.02,
        constraints=[
            {"type": "eq", "fun": lambda lam: reference(MOVING, lam, np.array([MOVING.duration]))[-1] - target}
        ],
        method="SLSQP",
        options={"ftol": 1e-13, "maxiter": 200},
    )
    assert independent.success, independent.message
    assert res.energy == pytest.approx(independent.fun, rel=1e-5)
    np.testing.assert_allclose(res.params, independent.x, atol=1e-3)


def test_a_warm_start_from_a_moving_start_is_the_cold_optimum() -> None:
    cold = hoprs.optimize(MOVING)
    near = replace(MOVING, start_controls=(0.29, 0.06))
    warm = hoprs.optimize(near, initial=cold.params)
    assert warm.warm_start == "polished"
    assert warm.energy == pytest.approx(hoprs.optimize(near).energy, rel=1e-9)


def test_zero_first_values_are_the_plan_from_rest_bit_for_bit() -> None:
    rest = hoprs.optimize()
    explicit = hoprs.optimize(hoprs.Problem(start_controls=(0.0, 0.0)))
    assert rest.energy == explicit.energy and np.array_equal(rest.params, explicit.params)
    assert repr(rest.energy) == "0.3178279722162246"


@pytest.mark.parametrize(
    ("fields", "error", "match"),
    [
        ({"start_controls": (float("nan"), 0.0)}, ValueError, r"Problem.start_controls\[0\] must be finite"),
        ({"start_controls": (0.0,)}, ValueError, "Problem.start_controls must have length 2"),
        ({"start_controls": "ab"}, TypeError, "Problem.start_controls"),
        ({"start_controls": (0.0, "x")}, TypeError, r"Problem.start_controls\[1\]"),
        (
            {"start_controls": (0.6, 0.0), "robot": hoprs.Robot(limits=hoprs.Limits(speed=(0.5, 0.5)))},
            ValueError,
            r"start_controls\[0\] must be within Robot.limits.speed\[0\]",
        ),
        ({"start_controls": (0.0, -0.1)}, ValueError, r"start_controls\[1\] must be pointing into \[0, 0.5\] m"),
        ({"start_controls": (0.1, 0.0), "basis": "fourier"}, ValueError, 'for basis "fourier"'),
    ],
)
def test_bad_first_values_are_refused_by_name(fields: dict[str, object], error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        hoprs.Problem(**fields)  # type: ignore[arg-type]


@pytest.mark.parametrize("duration", [0.5, 5.0, 20.0])
def test_a_moving_start_plans_at_any_duration(duration: float) -> None:
    # The first values are speeds: a plan made in another time scale must carry them over as such.
    speed = 5.0 / duration
    problem = hoprs.Problem(duration=duration, start_controls=(0.3 * speed, 0.05 * speed))
    res = hoprs.optimize(problem)
    assert res.polish_converged and np.max(np.abs(res.terminal_residual)) <= 1e-10
    np.testing.assert_allclose(res.u[0], problem.start_controls, rtol=1e-12)
    for c, s in enumerate(splines(problem, res.params)):
        np.testing.assert_allclose(res.u[:, c], s(res.t), atol=1e-12 * speed)
    # The same motion as the 5 s plan, in its own time (SPEC: the problem is invariant under a time scale).
    reference_plan = hoprs.optimize(MOVING)
    assert res.energy * duration == pytest.approx(reference_plan.energy * 5.0, rel=1e-8)
