"""Warm starts: the polish alone from given knot values, the exact optimum near them, and the search where
that polish does not converge."""

import numpy as np
import pytest

import hoprs


def test_a_warm_start_from_the_optimum_returns_it_at_once() -> None:
    cold = hoprs.optimize()
    warm = hoprs.optimize(initial=cold.params)
    assert warm.warm_start == "polished" and warm.polish_converged
    assert warm.polish_iterations <= 2 and warm.evaluations == 0 and warm.history.size == 0
    assert warm.energy == pytest.approx(cold.energy, rel=1e-12)
    np.testing.assert_allclose(warm.params, cold.params, atol=1e-10)


def test_a_warm_start_after_a_small_change_of_target_reaches_the_cold_optimum() -> None:
    cold = hoprs.optimize()
    moved = hoprs.Problem(target=tuple(1.05 * np.asarray(cold.problem.target)))
    warm = hoprs.optimize(moved, initial=cold.params)
    again = hoprs.optimize(moved)
    assert warm.warm_start == "polished" and warm.polish_converged
    assert warm.energy == pytest.approx(again.energy, rel=1e-9)
    assert np.max(np.abs(warm.terminal_residual)) <= 1e-10 and warm.within_limits


def test_a_warm_start_honours_the_limits() -> None:
    limited = hoprs.Problem(target=(0.27, 0.12, -0.46))
    cold = hoprs.optimize(limited)
    nearby = hoprs.Problem(target=(0.27, 0.12, -0.45))
    warm = hoprs.optimize(nearby, initial=cold.params)
    assert warm.warm_start == "polished" and warm.within_limits
    assert warm.energy == pytest.approx(hoprs.optimize(nearby).energy, rel=1e-9)


def test_where_the_warm_polish_fails_the_search_runs() -> None:
    limited = hoprs.Problem(target=(0.27, 0.12, -0.46))
    res = hoprs.optimize(limited, initial=np.zeros(limited.dimension))
    assert res.warm_start == "fell back to the search" and res.evaluations > 0
    assert res.energy == pytest.approx(hoprs.optimize(limited).energy, rel=1e-12)
    assert hoprs.optimize().warm_start is None


def test_a_bad_warm_start_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match=r"initial must have shape \(8,\), got \(7,\)"):
        hoprs.optimize(initial=np.zeros(7))
    with pytest.raises(ValueError, match=r"initial\[2\] must be finite"):
        hoprs.optimize(initial=[0.0, 0.0, np.nan, 0.0, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="initial needs polish=True"):
        hoprs.optimize(initial=np.zeros(8), polish=False)
    with pytest.raises(TypeError, match="initial must be an array of 8 floats"):
        hoprs.optimize(initial="zeros")  # type: ignore[arg-type]
