"""The controls are SciPy's natural cubic splines with zero ends, and their energy is exact."""

import itertools

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.interpolate import CubicSpline

import hoprs


def _scipy_controls(problem: hoprs.Problem, params: np.ndarray) -> list[CubicSpline]:
    knots = np.linspace(0.0, problem.duration, problem.intervals + 1)
    n = problem.intervals - 1
    return [
        CubicSpline(knots, np.concatenate([[0.0], params[c * n : (c + 1) * n], [0.0]]), bc_type="natural")
        for c in range(2)
    ]


@pytest.mark.parametrize("intervals", [2, 3, 5, 8, 13])
def test_controls_equal_scipy_natural_cubic_spline(intervals: int) -> None:
    rng = np.random.default_rng(intervals)
    problem = hoprs.Problem(intervals=intervals, duration=3.7)
    params = rng.uniform(-1, 1, problem.dimension)
    traj = hoprs.simulate(problem, params, samples=1001)
    for c, spline in enumerate(_scipy_controls(problem, params)):
        np.testing.assert_allclose(traj.u[:, c], spline(traj.t), rtol=0, atol=1e-13)
        # The exported pieces are SciPy's coefficients (highest power first there).
        np.testing.assert_allclose(traj.u_pieces[c][:, ::-1].T, spline.c, rtol=1e-12, atol=1e-13)


def test_controls_are_zero_at_both_ends() -> None:
    problem = hoprs.Problem()
    params = np.random.default_rng(0).uniform(-1, 1, problem.dimension)
    traj = hoprs.simulate(problem, params)
    assert np.all(np.abs(traj.u[0]) == 0.0)
    assert np.all(np.abs(traj.u[-1]) < 1e-15)


@pytest.mark.parametrize("seed", range(4))
def test_energy_equals_quadrature(seed: int) -> None:
    rng = np.random.default_rng(seed)
    problem = hoprs.Problem(intervals=int(rng.integers(2, 10)), duration=float(rng.uniform(0.5, 8)))
    params = rng.uniform(-1, 1, problem.dimension)
    splines = _scipy_controls(problem, params)
    knots = np.linspace(0.0, problem.duration, problem.intervals + 1)
    quadrature = sum(
        quad(lambda t, s=s: float(s(t)) ** 2, a, b, epsabs=1e-14, epsrel=1e-14)[0]
        for s in splines
        for a, b in itertools.pairwise(knots)
    )
    traj = hoprs.simulate(problem, params)
    assert traj.energy == pytest.approx(quadrature, rel=1e-12)
