"""The earlier optimisers (BFGS, GA) beside the swarm: same problem, reproducible, and after the polish the
same optimum; and the comparison command built on them."""

import subprocess
import sys

import numpy as np
import pytest

import hoprs
from hoprs import compare


@pytest.mark.parametrize("method", ["pso", "bfgs", "ga"])
def test_every_method_polishes_to_the_same_optimum(method: str) -> None:
    reference = hoprs.optimize(seed=0)
    res = hoprs.optimize(seed=0, method=method)
    assert res.method == method and res.polish_converged
    assert res.energy == pytest.approx(reference.energy, rel=1e-8)
    again = hoprs.optimize(seed=0, method=method)
    assert np.array_equal(res.params, again.params)


@pytest.mark.parametrize("method", ["bfgs", "ga"])
def test_raw_methods_are_thread_count_independent(method: str) -> None:
    a = hoprs.optimize(seed=4, method=method, polish=False, parallel=True)
    b = hoprs.optimize(seed=4, method=method, polish=False, parallel=False)
    assert np.array_equal(a.params, b.params) and a.evaluations == b.evaluations


def test_raw_bfgs_reaches_the_penalised_optimum() -> None:
    # Without the polish BFGS minimises Eq. 6 itself: its answer misses the target by about |nu| / (2 mu).
    res = hoprs.optimize(seed=0, method="bfgs", polish=False)
    polished = hoprs.optimize(seed=0)
    assert abs(res.energy - polished.energy) < 1e-4
    assert 1e-8 < res.final_error < 1e-4


def test_bad_method_is_refused() -> None:
    with pytest.raises(ValueError, match="method"):
        hoprs.optimize(method="newton")


def test_matched_problems_have_equal_parameter_counts() -> None:
    for k in (1, 2, 3):
        p = compare.matched_problems(k)
        assert p["spline"].dimension == p["fourier"].dimension == 4 * k + 2


@pytest.fixture(scope="module")
def rows() -> list[compare.Row]:
    return compare.compare(seeds=2)


def test_compare_shows_the_endpoint_difference(rows: list[compare.Row]) -> None:
    assert {(r.basis, r.method) for r in rows} == {(b, m) for b in compare.BASES for m in compare.METHODS}
    for r in rows:
        if r.basis == "spline":
            assert np.all(r.start_input == 0.0) and np.all(r.end_input < 1e-15)
        else:
            assert np.all(r.start_input > 1e-3) and np.all(r.end_input > 1e-3)
    table = compare.format_table(rows)
    assert table.count("\n") == len(rows) + 1 and "|u(0)|" in table


def test_both_bases_plan_for_the_same_robot_and_limits() -> None:
    problems = compare.matched_problems(2)
    assert problems["spline"].robot == problems["fourier"].robot == hoprs.Problem().robot
    assert problems["fourier"].robot.limits.leg == (0.0, 0.5)


def test_compare_says_per_row_whether_the_limits_hold(rows: list[compare.Row]) -> None:
    problems = compare.matched_problems(2)
    lines = compare.format_table(rows).splitlines()
    assert lines[0].split().count("limits") == 1
    for row, line in zip(rows, lines[2:], strict=True):
        assert row.within_limits.shape == (2,) and row.within_limits.dtype == bool
        again = hoprs.optimize(problems[row.basis], seed=1, method=row.method, polish=False)
        assert again.within_limits == row.within_limits[1]
        assert row.limits_held == f"{int(row.within_limits.sum())}/2" and row.limits_held in line.split()
        leg = row.best.q[:, 1]
        if leg.min() < -1e-6 or leg.max() > 0.5 + 1e-6:  # the samples themselves show the stroke broken
            assert not row.best.within_limits


def test_compare_with_the_polish_holds_the_limits_on_both_bases_or_refuses() -> None:
    try:
        rows = compare.compare(seeds=1, polish=True)
    except ValueError as refused:  # the core cannot hold the limits on a Fourier basis yet
        assert "fourier" in str(refused) and "limits" in str(refused)
        return
    assert {r.basis for r in rows} == set(compare.BASES)
    assert all(r.within_limits.all() for r in rows)


def test_compare_command_writes_its_figure(tmp_path) -> None:  # type: ignore[no-untyped-def]
    done = subprocess.run(
        [sys.executable, "-m", "hoprs", "compare", "--seeds", "1", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "fourier" in done.stdout and "bfgs" in done.stdout
    figure = tmp_path / "compare_controls.png"
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and figure.stat().st_size > 10_000
