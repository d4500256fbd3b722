"""Many trees at once: ``hoprs.plan_trees`` plans a list of tree problems on threads, each row bit for bit the
plan ``hoprs.optimize`` gives it alone with its row's seed, at any thread count; a row no motion meets is kept as
its message; bad input is refused before any work."""

from __future__ import annotations

import numpy as np
import pytest
from tree_cases import CASES, problem_of, tree_of

import hoprs

pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def problems() -> list[hoprs.TreeProblem]:
    rows = [problem_of(name) for name in CASES]
    beyond = {"hip": 0.3, "knee": 0.5, "theta": 0.05}  # the knee's range ends at 0
    rows.append(hoprs.TreeProblem(tree_of("knee_leg"), target=beyond, start=CASES["knee_leg"][0]))
    return rows


def test_every_row_is_its_plan_alone_at_any_thread_count(problems: list[hoprs.TreeProblem]) -> None:
    batch = hoprs.plan_trees(problems, seed=3, threads=2)
    assert len(batch) == len(problems) and batch.ok.tolist() == [True] * len(CASES) + [False]
    assert batch.errors[-1] is not None and batch.errors[-1].startswith("InfeasibleError: ")
    single = hoprs.plan_trees(problems, seed=3, threads=1)
    for k, (result, again) in enumerate(zip(batch, single, strict=True)):
        if result is None:
            assert again is None
            continue
        assert again is not None
        alone = hoprs.optimize(problems[k], seed=hoprs.row_seed(3, k))
        assert isinstance(alone, hoprs.TreeResult)
        for other in (alone, again):
            assert result.params.tobytes() == other.params.tobytes(), k
            assert result.final_state.tobytes() == other.final_state.tobytes() and result.energy == other.energy
    assert np.isnan(batch.energy[-1]) and np.isfinite(batch.energy[:-1]).all()


def test_bad_input_is_refused_before_any_work(problems: list[hoprs.TreeProblem]) -> None:
    with pytest.raises(TypeError, match=r"problems\[1\] must be a hoprs.TreeProblem, got Problem"):
        hoprs.plan_trees([problems[0], hoprs.Problem()])
    with pytest.raises(ValueError, match="threads"):
        hoprs.plan_trees(problems, threads=0)
    assert len(hoprs.plan_trees([])) == 0
