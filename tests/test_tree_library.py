"""A motion library of a planar tree: every cell of a grid over the knee leg's targets solved by continuation to
the exact optimum a cold plan of that target finds, a target inside the grid planned by the polish alone from
its neighbours to the same optimum, the library kept in a file and bad rows refused naming their shape."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from tree_cases import CASES, tree_of

import hoprs

pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def library() -> hoprs.Library[hoprs.PlanarTree]:
    start, _ = CASES["knee_leg"]
    problem = hoprs.Problem(tree_of("knee_leg"), duration=0.5, start=start, target=(0.3, -0.6, 0.05))
    hips, thetas = np.meshgrid([0.25, 0.275, 0.3, 0.325, 0.35], [-0.05, -0.025, 0.0, 0.025], indexing="ij")
    targets = np.column_stack([hips.ravel(), np.full(hips.size, -0.6), thetas.ravel()])
    return hoprs.Library.build(problem, targets, seed=0)


def test_every_cell_is_the_exact_optimum_of_its_target(library: hoprs.Library[hoprs.PlanarTree]) -> None:
    assert library.ok.all() and library.params.shape == (20, 8)
    assert library.cold.sum() < len(library)  # the continuation warm-started the rest
    for target, energy, params in zip(library.targets, library.energy, library.params, strict=True):
        cold = hoprs.optimize(
            hoprs.Problem(library.problem.robot, duration=0.5, start=library.problem.start, target=target)
        )
        assert abs(energy - cold.energy) <= 1e-9 * cold.energy, target
        np.testing.assert_allclose(params, cold.params, atol=1e-6)


def test_a_target_inside_the_grid_is_a_polish_away(library: hoprs.Library[hoprs.PlanarTree]) -> None:
    target = (0.31, -0.6, 0.01)
    warm = library.plan(target)
    cold = hoprs.optimize(
        hoprs.Problem(library.problem.robot, duration=0.5, start=library.problem.start, target=target)
    )
    assert warm.swarms == 0 and cold.swarms > 0
    assert abs(warm.energy - cold.energy) <= 1e-9 * cold.energy
    np.testing.assert_allclose(warm.final_state, target, atol=1e-9)
    outside = library.plan((0.38, -0.6, 0.0))  # beyond the grid: the cold plan
    assert outside.swarms > 0


def test_a_trees_library_round_trips_and_refuses_bad_rows(
    library: hoprs.Library[hoprs.PlanarTree], tmp_path: Path
) -> None:
    again = hoprs.Library.load(library.save(tmp_path / "knee.npz"), library.problem)
    assert again.problem == library.problem and again.params.tobytes() == library.params.tobytes()
    with pytest.raises(ValueError, match=r"target must be 3 finite floats \('hip', 'knee', 'theta'\)"):
        library.plan((0.3, 0.05))
    with pytest.raises(ValueError, match=r"targets must have shape \(M, 3\) with M >= 1, got \(2, 4\)"):
        hoprs.Library.build(library.problem, np.zeros((2, 4)))
    with pytest.raises(TypeError, match="swarm: a tree's plan takes no swarm"):
        hoprs.Library.build(library.problem, library.targets, swarm=hoprs.Swarm())  # type: ignore[call-overload]
