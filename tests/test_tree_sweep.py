"""A design study of planar trees on Dask: tree variants x targets as tasks on a LocalCluster, every row the plan
the local batch of trees gives, bit for bit, with each variant's links in its columns."""

from __future__ import annotations

import dataclasses

import distributed  # the test extra installs the dask extra: these tests must run, not skip
import numpy as np
import pytest
from tree_cases import CASES, tree_of

import hoprs

pytest.importorskip("mujoco")

TARGETS = np.array([[0.3, -0.6, 0.05], [0.25, -0.6, 0.0], [0.35, -0.7, -0.05], [0.3, -0.5, 0.0], [2.0, -0.6, 0.0]])


def test_a_sweep_of_trees_equals_the_local_batches_of_trees() -> None:
    knee = tree_of("knee_leg")
    heavy = dataclasses.replace(knee, masses=(knee.masses[0], knee.masses[1], 1.1 * knee.masses[2]))
    start, _ = CASES["knee_leg"]
    problem = hoprs.Problem(knee, duration=0.5, start=start, target=tuple(TARGETS[0]))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as c:
        with distributed.Client(c) as client:
            table = hoprs.sweep(problem, TARGETS, robots=[knee, heavy], chunk=2, scheduler=client, seed=5)
    assert len(table) == 10 and table["variant"].tolist() == [0] * 5 + [1] * 5
    for v, tree in enumerate((knee, heavy)):
        rows = [
            hoprs.TreeProblem.of(hoprs.Problem(tree, duration=0.5, start=start, target=tuple(target)))
            for target in TARGETS
        ]
        local = hoprs.plan_trees(rows, seed=5)
        mine = table[table["variant"] == v].sort_values("row")
        assert mine["row"].tolist() == list(range(5))
        assert (mine["mass_knee"] == tree.masses[2]).all() and (mine["mass_base"] == tree.masses[0]).all()
        assert np.array_equal(mine["energy"].to_numpy(), local.energy, equal_nan=True)
        assert mine["ok"].tolist() == local.ok.tolist() == [True, True, True, True, False]
        lam = mine[[f"lambda_{j}" for j in range(8)]].to_numpy()
        for k, result in enumerate(local):
            if result is not None:
                assert np.array_equal(lam[k], result.params)
        assert mine["target_knee"].tolist() == TARGETS[:, 1].tolist()
        assert mine["error"].iloc[4] == "InfeasibleError: joint 0's target 2 is outside its range [-1.2, 1.2]"


def test_a_sweep_of_trees_refuses_what_a_tree_cannot_take() -> None:
    knee = tree_of("knee_leg")
    problem = hoprs.Problem(knee, duration=0.5, target=(0.3, -0.6, 0.05))
    with pytest.raises(TypeError, match=r"robots must be a non-empty sequence of hoprs.PlanarTree"):
        hoprs.sweep(problem, TARGETS, robots=[hoprs.Robot()])  # type: ignore[list-item]
    with pytest.raises(ValueError, match=r"robots must have the problem's joints \('hip', 'knee'\)"):
        hoprs.sweep(problem, TARGETS, robots=[tree_of("diver")])
    with pytest.raises(TypeError, match="swarm: a tree's plan takes no swarm"):
        hoprs.sweep(problem, TARGETS, swarm=hoprs.Swarm())
    with pytest.raises(ValueError, match=r"targets must have shape \(K, 3\)"):
        hoprs.sweep(problem, np.zeros((2, 4)))
