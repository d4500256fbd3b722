"""RK4 against SciPy's DOP853 on the same controls, its order, and what a result carries."""

import numpy as np
import pytest
from reference import reference

import hoprs


@pytest.mark.parametrize("seed", range(5))
def test_simulate_matches_dop853(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    problem = hoprs.Problem(
        start=tuple(rng.uniform(-0.3, 0.3, 3)),
        robot=hoprs.Robot(momentum=rng.uniform(-1, 1), limits=hoprs.Limits.none()),
    )
    params = rng.uniform(-0.6, 0.6, problem.dimension)
    traj = hoprs.simulate(problem, params)
    ref = reference(problem, params, traj.t)
    np.testing.assert_allclose(traj.q, ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(traj.final_state, ref[-1], rtol=0, atol=1e-9)


def test_adaptive_rk4_matches_dop853() -> None:
    problem = hoprs.Problem(rk4_tolerance=1e-12)
    params = np.random.default_rng(7).uniform(-0.6, 0.6, problem.dimension)
    traj = hoprs.simulate(problem, params)
    ref = reference(problem, params, np.array([problem.duration]))
    np.testing.assert_allclose(traj.final_state, ref[-1], rtol=0, atol=1e-10)


def test_rk4_is_fourth_order() -> None:
    problem = hoprs.Problem()
    params = np.random.default_rng(3).uniform(-1, 1, problem.dimension)
    exact = reference(problem, params, np.array([problem.duration]))[-1]
    errors = [
        np.linalg.norm(hoprs.simulate(hoprs.Problem(rk4_steps=s), params).final_state - exact) for s in (10, 20, 40, 80)
    ]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 13) & (ratios < 19)), ratios


def test_psi_and_l_are_exact_integrals() -> None:
    # RK4 on psi' = u1, l' = u2 is Simpson's rule, exact for a cubic per step.
    problem = hoprs.Problem(rk4_steps=5)
    params = np.random.default_rng(5).uniform(-1, 1, problem.dimension)
    ref = reference(problem, params, np.array([problem.duration]))[-1]
    traj = hoprs.simulate(problem, params)
    np.testing.assert_allclose(traj.final_state[:2], ref[:2], rtol=0, atol=1e-13)


def test_result_carries_what_was_computed() -> None:
    res = hoprs.optimize(seed=1)
    again = hoprs.simulate(res.problem, res.params)
    assert np.array_equal(again.final_state, res.final_state)
    assert again.energy == res.energy and again.cost == res.cost
    ref = reference(res.problem, res.params, np.array([res.problem.duration]))[-1]
    np.testing.assert_allclose(res.final_state, ref, rtol=0, atol=1e-9)
    assert res.final_error == pytest.approx(np.linalg.norm(res.final_state - np.asarray(res.problem.target)))
    assert res.cost == pytest.approx(res.energy + res.problem.penalty * res.final_error**2, rel=1e-12)
