"""The polished optimum: an independent constrained solve, the terminal residual, the KKT conditions, and
the same motion from every seed."""

import numpy as np
import pytest
from reference import assert_jacobian_matches_differences, reference
from scipy.integrate import simpson
from scipy.interpolate import CubicSpline
from scipy.optimize import minimize

import hoprs


def scipy_model(problem: hoprs.Problem):  # type: ignore[no-untyped-def]
    """Energy and final state of a lambda computed by SciPy alone: CubicSpline, Simpson's rule on its square,
    and DOP853 for Eq. 3."""
    knots = np.linspace(0.0, problem.duration, problem.intervals + 1)
    n = problem.intervals - 1
    fine = np.linspace(0.0, problem.duration, 4001)

    def splines(lam: np.ndarray) -> list[CubicSpline]:
        return [
            CubicSpline(knots, np.concatenate([[0.0], lam[c * n : (c + 1) * n], [0.0]]), bc_type="natural")
            for c in range(2)
        ]

    def energy(lam: np.ndarray) -> float:
        # Simpson's rule on a fine grid of the squared spline (degree 6 per piece; error ~1e-13 here).
        return float(sum(simpson(s(fine) ** 2, x=fine) for s in splines(lam)))

    def final_state(lam: np.ndarray) -> np.ndarray:
        return reference(problem, lam, np.array([problem.duration]))[-1]

    return energy, final_state


def test_polished_optimum_matches_an_independent_slsqp_solve() -> None:
    problem = hoprs.Problem()
    res = hoprs.optimize(problem)
    energy, final_state = scipy_model(problem)
    target = np.asarray(problem.target)
    independent = minimize(
        energy,
        res.params + 0.02,  # start near, not at, the answer
        constraints=[{"type": "eq", "fun": lambda lam: final_state(lam) - target}],
        method="SLSQP",
        options={"ftol": 1e-13, "maxiter": 200},
    )
    assert independent.success, independent.message
    assert res.energy == pytest.approx(independent.fun, rel=1e-6)
    np.testing.assert_allclose(res.params, independent.x, atol=1e-4)


def test_terminal_residual_confirmed_by_dop853() -> None:
    res = hoprs.optimize()
    assert res.polished and res.polish_converged
    assert np.max(np.abs(res.terminal_residual)) <= 1e-10
    dop853 = reference(res.problem, res.params, np.array([res.problem.duration]))[-1]
    assert np.max(np.abs(dop853 - np.asarray(res.problem.target))) <= 1e-10
    assert res.kkt_residual <= 1e-10


def test_multipliers_satisfy_stationarity() -> None:
    res = hoprs.optimize()
    a = hoprs.jacobian(res.problem, res.params)
    h = 1e-6
    grad = np.array(
        [
            (
                hoprs.simulate(res.problem, res.params + h * e).energy
                - hoprs.simulate(res.problem, res.params - h * e).energy
            )
            / (2 * h)
            for e in np.eye(len(res.params))
        ]
    )
    np.testing.assert_allclose(grad + a.T @ res.multipliers, 0.0, atol=1e-7)


@pytest.mark.parametrize("problem", [hoprs.Problem(), hoprs.Problem(robot=hoprs.Robot(momentum=0.4), intervals=7)])
def test_sensitivities_match_central_differences(problem: hoprs.Problem) -> None:
    assert_jacobian_matches_differences(problem, np.random.default_rng(1).uniform(-0.4, 0.4, problem.dimension))


def test_every_seed_returns_the_same_optimum() -> None:
    runs = [hoprs.optimize(seed=s) for s in range(30)]
    energies = np.array([r.energy for r in runs])
    assert (energies.max() - energies.min()) / energies.min() <= 1e-8
    assert all(r.polish_converged for r in runs)
    assert max(np.max(np.abs(r.terminal_residual)) for r in runs) <= 1e-10


def test_pure_pso_is_the_papers_method() -> None:
    res = hoprs.optimize(polish=False)
    assert not res.polished and res.starts == 1 and not res.subspace
    assert np.isnan(res.kkt_residual) and np.all(np.isnan(res.multipliers))
    assert res.evaluations == 15 * 501
    polished = hoprs.optimize()
    assert polished.energy < res.energy


def test_subspace_search_meets_the_linear_conditions_exactly() -> None:
    res = hoprs.optimize(polish=False, subspace=True)
    assert np.max(np.abs(res.terminal_residual[:2])) < 1e-14


def test_multistart_is_thread_count_independent_and_uses_distinct_streams() -> None:
    a = hoprs.optimize(seed=3, starts=3, parallel=True)
    b = hoprs.optimize(seed=3, starts=3, parallel=False)
    assert np.array_equal(a.params, b.params) and np.array_equal(a.history, b.history)
    assert a.evaluations == b.evaluations < 3 * 15 * 101
    one = hoprs.optimize(seed=3, starts=1, polish=False, subspace=True)
    three = hoprs.optimize(seed=3, starts=3, polish=False, subspace=True)
    # The first stream is shared, so three swarms do at least as well as the first alone.
    assert np.all(three.history <= one.history)


def test_polish_converges_on_an_ill_conditioned_problem() -> None:
    # Three intervals leave 4 values for 3 conditions: the reachable motions form a curve, the multipliers
    # are large (about 780) and the merit function's decrease falls below its rounding before the KKT
    # residual meets its tolerance.
    problem = hoprs.Problem(
        target=(-0.475010574499797, 0.1684755256915821, -0.3152630106341405),
        intervals=3,
        robot=hoprs.Robot(momentum=0.13315994603655779),
    )
    res = hoprs.optimize(problem, seed=0)
    assert res.polish_converged and np.max(np.abs(res.terminal_residual)) <= 1e-10
    assert np.max(np.abs(res.multipliers)) > 100
