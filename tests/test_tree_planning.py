"""Planning a planar tree's motion: every joint and ``theta`` on target, every range held at every instant (against
SciPy's own splines), the same optimum on every seed, no lower energy found by SciPy's SLSQP from many starts,
the plans flown in MuJoCo, and bad requests refused naming the field."""

from __future__ import annotations

import os
import re

import numpy as np
import pytest
from scipy.integrate import quad
from tree_cases import CASES, EXAMPLES, problem_of, tree_of
from tree_reference import slsqp_energy, splines

import hoprs

pytest.importorskip("mujoco")


@pytest.fixture(scope="module", params=list(CASES))
def planned(request: pytest.FixtureRequest) -> tuple[str, hoprs.TreeProblem, hoprs.TreeResult]:
    problem = problem_of(request.param)
    return request.param, problem, hoprs.optimize(problem, seed=0)


def test_a_plan_meets_every_target_and_holds_every_range_at_every_instant(
    planned: tuple[str, hoprs.TreeProblem, hoprs.TreeResult],
) -> None:
    _, problem, result = planned
    start, target, ranges = problem.values
    np.testing.assert_allclose(result.final_state[:-1], target[:-1], atol=1e-12)
    assert abs(result.final_state[-1] - target[-1]) <= 1e-10
    rates = splines(problem, result.params)
    fine = np.linspace(0.0, problem.duration, 20001)
    touched = False
    for j, rate in enumerate(rates):
        position = start[j] + rate.antiderivative()(fine)
        np.testing.assert_allclose(position[-1], target[j], atol=1e-12)
        if ranges[j] is not None:
            low, high = ranges[j]
            assert position.min() >= low - 1e-9 and position.max() <= high + 1e-9, (j, position.min(), position.max())
            touched |= max(position.max() - high, low - position.min()) > -1e-6
    assert touched, "the case is meant to press on a range"
    # The energy is SciPy's integral of the rates' squares; the plan's motion is the controls' (zero at both ends).
    energy = sum(quad(lambda t, s=rate: s(t) ** 2, 0.0, problem.duration, limit=200)[0] for rate in rates)
    assert abs(result.energy - energy) <= 1e-9 * energy
    np.testing.assert_allclose(result.u[[0, -1]], 0.0, atol=1e-12)
    assert result.breach <= 1e-10


def test_the_summary_names_every_joint(planned: tuple[str, hoprs.TreeProblem, hoprs.TreeResult]) -> None:
    _, problem, result = planned
    text = result.summary()
    for name in (*problem.tree.joints, "theta"):
        assert f"\n{name} " in text


def test_the_figures_name_every_joint_and_draw_its_range(
    planned: tuple[str, hoprs.TreeProblem, hoprs.TreeResult],
) -> None:
    pytest.importorskip("matplotlib")
    _, problem, result = planned
    _, _, ranges = problem.values
    from hoprs.tree_plotting import tree_figures

    figures = tree_figures(result)
    configuration = figures["configuration"].axes
    assert [ax.get_ylabel().split()[0] for ax in configuration] == [*problem.tree.joints, "theta"]
    for ax, span in zip(configuration, ranges, strict=False):
        levels = {line.get_ydata()[0] for line in ax.get_lines() if line.get_linestyle() == ":"}
        assert levels == (set(span) if span else set())
    controls = figures["controls"].axes
    assert [ax.get_ylabel().split()[0] for ax in controls] == list(problem.tree.joints)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_every_seed_ends_at_the_same_optimum(name: str) -> None:
    problem = problem_of(name)
    energies = [hoprs.optimize(problem, seed=seed).energy for seed in range(16)]
    assert max(energies) - min(energies) <= 1e-9 * min(energies), energies


def test_an_explicit_seed_gives_the_same_plan_at_any_thread_count() -> None:
    problem = problem_of("quadruped")
    one, many = hoprs.optimize(problem, seed=3, parallel=False), hoprs.optimize(problem, seed=3, parallel=True)
    assert np.array_equal(one.params, many.params) and one.energy == many.energy


@pytest.mark.slow
@pytest.mark.parametrize("ranged", [True, False])
@pytest.mark.parametrize("name", ["knee_leg", "diver"])
def test_slsqp_from_many_starts_finds_no_lower_energy(name: str, ranged: bool) -> None:
    problem = problem_of(name, ranges="tree" if ranged else None)
    ours = hoprs.optimize(problem, seed=0).energy
    rng = np.random.default_rng(7)
    theirs = [slsqp_energy(problem, 10.0 * rng.normal(size=problem.dimension)) for _ in range(3)]
    found = [e for e in theirs if e is not None]
    assert found, "SLSQP converged from no start"
    assert min(found) >= ours - 1e-6 * ours, (ours, theirs)


@pytest.mark.parametrize("name", list(CASES))
def test_mujoco_lands_a_plan_on_every_target(name: str) -> None:
    """The plan flown by servos in MuJoCo (each joint's servo following its planned position) lands every
    joint within 1e-5 of its target and ``theta`` within 1e-5 rad of its own."""
    from hoprs.mujoco_tree import replay_tree

    problem = problem_of(name)
    result = hoprs.optimize(problem, seed=0)
    flown = replay_tree(result.motion, os.path.join(EXAMPLES, f"{name}.xml"), timestep=5e-5)
    _, target, _ = problem.values
    miss = flown.q[-1] - np.array(target)
    assert np.abs(miss[:-1]).max() <= 1e-5, miss
    assert abs(miss[-1]) <= 1e-5, miss


def test_bad_requests_are_refused_naming_the_field() -> None:
    tree = tree_of("knee_leg")
    with pytest.raises(ValueError, match=r"TreeProblem.target .*missing: \['theta'\]"):
        hoprs.TreeProblem(tree, target={"hip": 0.1, "knee": -0.2})
    with pytest.raises(ValueError, match=r"unknown: \['ankle'\]"):
        hoprs.TreeProblem(tree, target={"hip": 0.1, "knee": -0.2, "theta": 0.0, "ankle": 1.0})
    with pytest.raises(ValueError, match=r"TreeProblem.start must have 3 values"):
        hoprs.TreeProblem(tree, target=[0.1, -0.2, 0.0], start=[0.0, 0.0])
    with pytest.raises(TypeError, match=r"TreeProblem.target\['hip'\] must be a float"):
        hoprs.TreeProblem(tree, target={"hip": "up", "knee": -0.2, "theta": 0.0})
    with pytest.raises(ValueError, match=r"TreeProblem.duration must be > 0"):
        hoprs.TreeProblem(tree, target=[0.1, -0.2, 0.0], duration=0.0)
    with pytest.raises(ValueError, match=r"TreeProblem.intervals must be an int in \[3, 1000\]"):
        hoprs.TreeProblem(tree, target=[0.1, -0.2, 0.0], intervals=2)
    with pytest.raises(ValueError, match=r"TreeProblem.ranges names joints the tree does not have: \['tail'\]"):
        hoprs.TreeProblem(tree, target=[0.1, -0.2, 0.0], ranges={"tail": (-1.0, 1.0)})
    with pytest.raises(ValueError, match=r"TreeProblem.ranges\['hip'\] must have low < high"):
        hoprs.TreeProblem(tree, target=[0.1, -0.2, 0.0], ranges={"hip": (1.0, -1.0)})
    # The knee's range is [-2.2, 0]: a target beyond it is refused when planned.
    with pytest.raises(hoprs.InfeasibleError, match="outside its range"):
        hoprs.optimize(hoprs.TreeProblem(tree, target=[0.1, 0.5, 0.0]))
    with pytest.raises(
        TypeError, match=r"optimize\(TreeProblem\) takes seed, starts, samples, parallel and initial only"
    ):
        hoprs.optimize(hoprs.TreeProblem(tree, target=[0.1, -0.2, 0.0]), method="bfgs")
    with pytest.raises(ValueError, match=r"starts must be an int in \[1, 256\]"):
        hoprs.optimize(hoprs.TreeProblem(tree, target=[0.1, -0.2, 0.0]), starts=0)


def test_a_target_beyond_the_reach_is_refused_on_every_seed_with_the_reach() -> None:
    """The knee cannot turn its body 0.4 rad in 0.5 s within its ranges: every seed refuses it with the same
    reach of ``theta(T)``, and a target just within that reach is planned."""
    start, target = CASES["knee_leg"]
    far = hoprs.TreeProblem(tree_of("knee_leg"), start=start, target={**target, "theta": 0.4})
    spans = []
    for seed in range(3):
        with pytest.raises(hoprs.InfeasibleError, match="out of reach") as refused:
            hoprs.optimize(far, seed=seed)
        found = re.search(r"spans \[(\S+), (\S+)\] rad", str(refused.value))
        assert found, str(refused.value)
        spans.append((float(found[1]), float(found[2])))
    low, high = spans[0]
    assert all(abs(lo - low) < 1e-6 and abs(hi - high) < 1e-6 for lo, hi in spans), spans
    assert low < 0.0 < high < 0.4
    near = hoprs.TreeProblem(tree_of("knee_leg"), start=start, target={**target, "theta": high - 0.01})
    plan = hoprs.optimize(near, seed=0)
    assert abs(plan.final_state[-1] - (high - 0.01)) < 1e-10 and plan.breach < 1e-10


def test_a_warm_start_from_a_nearby_plan_polishes_to_the_cold_plan() -> None:
    """A quadruped's plan for a target 0.01 rad away, warm-started from this one's knot values: no swarm runs
    and it ends where a cold plan of that target does."""
    start, target = CASES["quadruped"]
    near = hoprs.TreeProblem(tree_of("quadruped"), start=start, target=[*target[:-1], target[-1] + 0.01])
    here = hoprs.optimize(problem_of("quadruped"), seed=0)
    warm = hoprs.optimize(near, initial=here.params)
    cold = hoprs.optimize(near, seed=0)
    assert warm.swarms == 0 and cold.swarms > 0
    assert abs(warm.energy - cold.energy) <= 1e-9 * cold.energy
    with pytest.raises(ValueError, match=r"initial must be finite knot values of shape \(16,\)"):
        hoprs.optimize(near, initial=here.params[:-1])
