"""Batches: many rows planned in parallel, each row the plan a single call with its seed makes, bad rows as
failed rows, and the table and file forms."""

from pathlib import Path

import numpy as np
import pytest

import hoprs

RNG = np.random.default_rng(3)
TARGETS = np.column_stack([RNG.uniform(-1, 1, 12), RNG.uniform(0, 0.45, 12), RNG.uniform(-0.5, 0.5, 12)])
SWARM = hoprs.Swarm(iterations=40)


@pytest.fixture(scope="module")
def batch() -> hoprs.Batch:
    return hoprs.plan_many(None, TARGETS, swarm=SWARM, seed=5)


def test_each_row_is_the_single_plan_with_its_derived_seed(batch: hoprs.Batch) -> None:
    assert len(batch) == 12 and batch.ok.all()
    for k in (0, 7, 11):
        alone = hoprs.optimize(hoprs.Problem(target=tuple(TARGETS[k])), SWARM, seed=hoprs.row_seed(5, k))
        assert np.array_equal(alone.params, batch.params[k]) and alone.energy == batch.energy[k]
    assert np.all(batch.final_error <= 1e-9) and np.all(batch.limit_margin >= -1e-9)
    assert batch.limit_names == ("leg",)


def test_rows_do_not_depend_on_threads_or_batch_size(batch: hoprs.Batch) -> None:
    serial = hoprs.plan_many(None, TARGETS, swarm=SWARM, seed=5, parallel=False)
    assert np.array_equal(serial.params, batch.params)
    first = hoprs.plan_many(None, TARGETS[:4], swarm=SWARM, seed=5)
    assert np.array_equal(first.params, batch.params[:4])
    other = hoprs.plan_many(None, TARGETS[:4], swarm=SWARM, seed=6)
    assert not np.array_equal(other.params, first.params)  # the seed matters


def test_per_row_starts_and_momenta_are_the_rows_problems() -> None:
    starts = np.array([[0.1, 0.05, 0.0], [-0.2, 0.1, 0.3]])
    momenta = np.array([0.2, -0.3])
    b = hoprs.plan_many(None, TARGETS[:2], start_states=starts, momenta=momenta, swarm=SWARM)
    for k in range(2):
        problem = hoprs.Problem(
            start=tuple(starts[k]), target=tuple(TARGETS[k]), robot=hoprs.Robot(momentum=float(momenta[k]))
        )
        alone = hoprs.optimize(problem, SWARM, seed=hoprs.row_seed(0, k))
        assert np.array_equal(alone.params, b.params[k])


def test_a_bad_row_is_a_failed_row_not_a_crash() -> None:
    rows = TARGETS[:4].copy()
    rows[1] = np.nan
    rows[2, 1] = 0.9  # the leg beyond its stroke
    b = hoprs.plan_many(None, rows, swarm=SWARM)
    assert b.ok.tolist() == [True, False, False, True]
    assert b.error[1] is not None and "Problem.target[0] must be finite" in b.error[1]
    assert b.error[2] is not None and b.error[2].startswith("ValueError: Problem.target[1] must be within")
    assert np.all(np.isnan(b.params[1])) and np.isnan(b.energy[2])
    infeasible = hoprs.Problem(robot=hoprs.Robot(limits=hoprs.Limits(leg=None, speed=(0.1, 0.25))))
    refused = hoprs.plan_many(infeasible, TARGETS[:1] * 0 + np.array([-0.785, 0.25, 0.26]), swarm=SWARM)
    assert refused.error[0] is not None and refused.error[0].startswith("InfeasibleError: ")
    assert refused.status == (hoprs.Status.INFEASIBLE,)
    # theta(T) has no extreme within the stroke alone: a far target is undecided, not refused.
    far = hoprs.plan_many(None, np.array([[1e6, 0.2, 1e6]]), swarm=SWARM)
    assert far.error[0] is not None and far.error[0].startswith("UndecidedError: ")
    assert far.status == (hoprs.Status.UNDECIDED,)
    converged, failed = hoprs.Status.CONVERGED, hoprs.Status.NOT_CONVERGED
    assert b.status == (converged, failed, failed, converged)


def test_bad_input_is_refused_by_name() -> None:
    for targets, message in [
        (np.zeros((3, 2)), r"targets must have shape \(K, 3\) with K >= 1, got \(3, 2\)"),
        (np.zeros((0, 3)), r"targets must have shape \(K, 3\) with K >= 1, got \(0, 3\)"),
        (np.zeros(3), r"targets must have shape \(K, 3\)"),
    ]:
        with pytest.raises(ValueError, match=message):
            hoprs.plan_many(None, targets)
    with pytest.raises(ValueError, match=r"start_states must have shape \(K, 3\) with K = 2"):
        hoprs.plan_many(None, TARGETS[:2], start_states=np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"momenta must have shape \(K,\) with K = 2"):
        hoprs.plan_many(None, TARGETS[:2], momenta=np.zeros(3))
    with pytest.raises(TypeError, match="targets must be an array of floats"):
        hoprs.plan_many(None, "targets")  # type: ignore[arg-type]


def test_progress_reaches_every_row() -> None:
    seen: list[tuple[int, int]] = []
    hoprs.plan_many(None, np.tile(TARGETS[:1], (40, 1)), swarm=SWARM, callback=lambda done, k: seen.append((done, k)))
    assert all(k == 40 and 0 <= done <= 40 for done, k in seen)
    assert [done for done, _ in seen] == sorted(done for done, _ in seen)


def test_the_table_and_the_file(batch: hoprs.Batch, tmp_path: Path) -> None:
    table = batch.to_pandas()
    assert list(table.columns[:3]) == ["target_psi", "target_l", "target_theta"]
    assert len(table) == 12 and table["ok"].all() and "margin_leg" in table and "lambda_7" in table
    np.testing.assert_array_equal(table["energy"].to_numpy(), batch.energy)
    again = hoprs.Batch.load(batch.save(tmp_path / "batch.npz"))
    for name in ("params", "energy", "final_state", "limit_margin", "targets"):
        assert np.array_equal(getattr(again, name), getattr(batch, name))
    assert again.error == batch.error and again.problem == batch.problem and again.seed == batch.seed
    with pytest.raises(ValueError, match="holds a Batch, not a Result"):
        hoprs.Result.load(tmp_path / "batch.npz")


def test_the_progress_bar_ends_at_every_row(capsys: pytest.CaptureFixture[str]) -> None:
    hoprs.plan_many(None, TARGETS[:3], swarm=SWARM, progress=True)
    err = capsys.readouterr().err
    assert "rows" in err and "3/3" in err
