"""Speed and acceleration bounds of a planar tree's joints (``TreeProblem(speed=, acceleration=)``): the plan
holds each bound at every instant (on a fine sample of SciPy's splines and at each cubic's exact extremes),
presses on it, lands every joint and ``theta`` on target, flies in MuJoCo onto its target, and SLSQP on a
SciPy-only model with the same bounds finds no lower energy; a bound that never binds changes nothing; a
request no motion within the bounds meets is refused; bad bounds are refused naming the field and the joint;
the bounds go through files."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from tree_cases import CASES, EXAMPLES, problem_of, tree_of
from tree_reference import piece_extremes, slsqp_energy, splines

import hoprs
from hoprs import export, tree_config

pytest.importorskip("mujoco")

#: Per example, bounds that shape its optimum (each is reached by the plan), in rad/s and rad/s^2.
LIMITS = {
    "knee_leg": {"speed": {"hip": 18.5}, "acceleration": {"knee": 160.0}},
    "quadruped": {"speed": {"front_hip": 6.0}, "acceleration": {"rear_hip": 110.0}},
}


@pytest.fixture(scope="module", params=list(LIMITS))
def planned(request: pytest.FixtureRequest) -> tuple[str, hoprs.TreeProblem, hoprs.TreeResult]:
    problem = problem_of(request.param, **LIMITS[request.param])
    return request.param, problem, hoprs.optimize(problem, seed=0)


def test_a_plan_holds_every_bound_at_every_instant_and_presses_on_it(
    planned: tuple[str, hoprs.TreeProblem, hoprs.TreeResult],
) -> None:
    _, problem, result = planned
    start, target, ranges = problem.values
    fine = np.linspace(0.0, problem.duration, 20001)
    rates = splines(problem, result.params)
    for j, rate in enumerate(rates):
        for order, bounds in enumerate(problem.bounds):
            bound = bounds[j]
            if bound is None:
                continue
            curve = rate.derivative(order) if order else rate
            sampled = np.abs(curve(fine)).max()
            lowest, highest = piece_extremes(curve)
            exact = max(highest.max(), -lowest.min())
            assert sampled <= bound + 1e-9 and exact <= bound + 1e-9, (j, order, sampled, exact, bound)
            assert exact >= bound - 1e-6 * bound, f"joint {j}'s bound {bound} is meant to bind, reached {exact}"
            assert exact >= sampled - 1e-12
        position = start[j] + rate.antiderivative()(fine)
        assert abs(position[-1] - target[j]) <= 1e-9
        if ranges[j] is not None:
            assert ranges[j][0] - 1e-9 <= position.min() and position.max() <= ranges[j][1] + 1e-9
    np.testing.assert_allclose(result.final_state[:-1], target[:-1], atol=1e-9)
    assert abs(result.final_state[-1] - target[-1]) <= 1e-9
    assert result.breach <= 1e-9


def test_the_summary_names_the_bounds(planned: tuple[str, hoprs.TreeProblem, hoprs.TreeResult]) -> None:
    name, problem, result = planned
    lines = {line.split()[0]: line for line in result.summary().splitlines()[1:]}
    for joint, bound in LIMITS[name]["speed"].items():
        assert f"speed |u| <= {bound:g}" in lines[joint]
    for joint, bound in LIMITS[name]["acceleration"].items():
        assert f"acceleration |du/dt| <= {bound:g}" in lines[joint]
    unbounded = [j for j in problem.tree.joints if j not in LIMITS[name]["speed"]]
    assert all("speed" not in lines[j] for j in unbounded)


def test_mujoco_lands_a_bounded_plan_on_every_target(
    planned: tuple[str, hoprs.TreeProblem, hoprs.TreeResult],
) -> None:
    from hoprs.mujoco_tree import replay_tree

    name, problem, result = planned
    flown = replay_tree(result.motion, os.path.join(EXAMPLES, f"{name}.xml"), timestep=5e-5)
    miss = flown.q[-1] - np.array(problem.values[1])
    assert np.abs(miss).max() <= 1e-5, miss


@pytest.mark.slow
@pytest.mark.parametrize("name", list(LIMITS))
def test_slsqp_from_several_starts_finds_no_lower_energy_within_the_same_bounds(name: str) -> None:
    problem = problem_of(name, **LIMITS[name])
    ours = hoprs.optimize(problem, seed=0).energy
    rng = np.random.default_rng(7)
    theirs = [slsqp_energy(problem, 10.0 * rng.normal(size=problem.dimension)) for _ in range(3)]
    found = [e for e in theirs if e is not None]
    assert found, "SLSQP converged from no start"
    assert min(found) >= ours - 1e-6 * ours, (ours, theirs)


def test_bounds_that_never_bind_leave_the_plan_bit_identical() -> None:
    """Bounds far above every rate and slope of the plan add no row, no breach and no penalty: the same plan."""
    free = hoprs.optimize(problem_of("quadruped"), seed=0)
    wide = {joint: 1e6 for joint in free.joints}
    bounded = hoprs.optimize(problem_of("quadruped", speed=wide, acceleration=wide), seed=0)
    assert np.array_equal(free.params, bounded.params) and free.energy == bounded.energy
    assert free.evaluations == bounded.evaluations


def test_a_bounded_plan_from_mid_flight_holds_its_bounds_and_a_warm_start_polishes_to_it() -> None:
    """From a moving start (the hip at -5 rad/s, within its speed bound) the bounds still hold from ``t_0`` on,
    and a warm start from a nearby target's plan ends where a cold plan does."""
    problem = problem_of("knee_leg", start_controls={"hip": -5.0}, **LIMITS["knee_leg"])
    cold = hoprs.optimize(problem, seed=0)
    rates = splines(problem, cold.params)
    assert rates[0](0.0) == -5.0
    lowest, highest = piece_extremes(rates[0])
    assert max(highest.max(), -lowest.min()) <= 18.5 + 1e-9
    lowest, highest = piece_extremes(rates[1].derivative())
    assert max(highest.max(), -lowest.min()) <= 160.0 + 1e-9
    start, target = CASES["knee_leg"]
    near = hoprs.TreeProblem(
        tree_of("knee_leg"),
        start=start,
        target={**target, "theta": target["theta"] - 0.005},
        start_controls={"hip": -5.0},
        **LIMITS["knee_leg"],
    )
    warm = hoprs.optimize(near, initial=cold.params)
    again = hoprs.optimize(near, seed=0)
    assert warm.swarms == 0 and abs(warm.energy - again.energy) <= 1e-9 * again.energy
    assert warm.breach <= 1e-9


def test_a_bound_no_motion_meets_is_refused() -> None:
    """The hip must turn 0.3 rad in 0.5 s: at most 0.5 rad/s it cannot (its mean rate is 0.6 rad/s)."""
    with pytest.raises(hoprs.InfeasibleError, match=r"joint 0 cannot move .* speed bound speeds\[0\] = 0.5"):
        hoprs.optimize(problem_of("knee_leg", speed={"hip": 0.5}), seed=0)
    with pytest.raises(hoprs.InfeasibleError, match=r"joint 1 cannot move .* acceleration bound accelerations\[1\]"):
        hoprs.optimize(problem_of("knee_leg", acceleration=[None, 2.0]), seed=0)
    moving = problem_of("knee_leg", speed={"hip": 2.0}, start_controls={"hip": 3.0})
    beyond = r"TreeProblem.start_controls\['hip'\] = 3.0 is beyond its speed bound TreeProblem.speed\['hip'\] = 2.0"
    with pytest.raises(hoprs.InfeasibleError, match=beyond):
        hoprs.optimize(moving, seed=0)


def test_the_core_refuses_bad_bounds_itself_naming_the_field() -> None:
    """The compiled module checks what it is given too: a start rate beyond its bound, a bound not > 0 and a
    list of the wrong length raise (no panic across the binding)."""
    problem = problem_of("knee_leg")
    start, target, ranges = problem.values

    def plan(**fields: object) -> None:
        settings: dict[str, object] = {"start_controls": [0.0, 0.0], **fields}
        hoprs._hoprs.tree_plan(
            problem.tree,
            duration=0.5,
            intervals=5,
            start=list(start),
            target=list(target),
            momentum=0.0,
            ranges=list(ranges),
            steps=200,
            seed=0,
            starts=1,
            parallel=False,
            **settings,
        )

    with pytest.raises(hoprs.InfeasibleError, match=r"start_controls\[0\] = 3 is beyond joint 0's speed bound speeds"):
        plan(speeds=[2.0, None], start_controls=[3.0, 0.0])
    with pytest.raises(ValueError, match=r"accelerations\[1\] must be finite and > 0"):
        plan(accelerations=[None, -1.0])
    with pytest.raises(ValueError, match=r"speeds"):
        plan(speeds=[1.0])


@pytest.mark.slow
def test_bounds_that_leave_theta_short_of_its_target_are_refused_with_the_reach() -> None:
    """Each joint can reach its own target within 80% of the free plan's peak speeds, but together they cannot
    turn the body far enough within the ranges: refused with the reach found, which excludes the target."""
    with pytest.raises(hoprs.InfeasibleError, match=r"out of reach: within every joint's range, speed and"):
        hoprs.optimize(problem_of("knee_leg", speed={"hip": 15.0, "knee": 9.0}), seed=0)


@pytest.mark.parametrize(
    ("fields", "error", "message"),
    [
        ({"speed": {"hip": -1.0}}, ValueError, r"TreeProblem.speed\['hip'\] must be > 0, got -1.0"),
        ({"speed": {"hip": 0.0}}, ValueError, r"TreeProblem.speed\['hip'\] must be > 0"),
        ({"acceleration": {"knee": float("nan")}}, ValueError, r"TreeProblem.acceleration\['knee'\] must be finite"),
        ({"acceleration": {"knee": float("inf")}}, ValueError, r"TreeProblem.acceleration\['knee'\] must be finite"),
        ({"speed": {"knee": "fast"}}, TypeError, r"TreeProblem.speed\['knee'\] must be a float, got str"),
        ({"speed": {"knee": True}}, TypeError, r"TreeProblem.speed\['knee'\] must be a float, got bool"),
        ({"speed": {"tail": 1.0}}, ValueError, r"TreeProblem.speed names joints the tree does not have: \['tail'\]"),
        ({"acceleration": [1.0]}, ValueError, r"TreeProblem.acceleration must have one entry per joint"),
        ({"speed": 3.0}, TypeError, r"TreeProblem.speed must be None, a mapping by joint or one bound per joint"),
        ({"speed": "fast"}, TypeError, r"TreeProblem.speed must be None, a mapping by joint"),
    ],
)
def test_bad_bounds_are_refused_naming_the_field_and_the_joint(
    fields: dict[str, object], error: type[Exception], message: str
) -> None:
    with pytest.raises(error, match=message):
        problem_of("knee_leg", **fields)


def test_the_bounds_are_taken_by_joint_or_in_joint_order() -> None:
    by_name = problem_of("quadruped", speed={"rear_hip": 2.0, "front_hip": 1.0}, acceleration=None)
    in_order = problem_of("quadruped", speed=[1.0, None, 2.0, None], acceleration=[None] * 4)
    assert by_name == in_order and by_name.bounds == ((1.0, None, 2.0, None), (None,) * 4)
    assert problem_of("quadruped").bounds == ((None,) * 4, (None,) * 4)


def test_the_bounds_go_through_a_saved_result_a_problem_file_and_the_json_export(
    tmp_path: Path, planned: tuple[str, hoprs.TreeProblem, hoprs.TreeResult]
) -> None:
    name, problem, result = planned
    loaded = hoprs.TreeResult.load(result.save(tmp_path / "bounded.npz"))
    assert loaded.problem == problem and loaded.summary() == result.summary()
    assert np.array_equal(loaded.params, result.params) and loaded.breach == result.breach
    config = tree_config.TreeConfig(Path(EXAMPLES) / f"{name}.xml", problem)
    text = tree_config.dumps(config, folder=tmp_path)
    assert "[problem.speed]" in text and "[problem.acceleration]" in text
    (tmp_path / "bounded.toml").write_text(text, encoding="utf-8")
    assert tree_config.load(tmp_path / "bounded.toml").problem == problem
    settings = json.loads(export.to_json(result))["configuration"]["problem"]
    assert hoprs.TreeProblem(problem.tree, target=problem.target, start=problem.start, **settings) == problem
    bad = text.replace("[problem.speed]\n", "[problem.speed]\nankle = 1.0\n")
    with pytest.raises(hoprs.configfile.ConfigError, match=r"\[problem.speed\].*does not have: \['ankle'\]"):
        tree_config.loads(bad, "q.toml", folder=tmp_path)
    joint, bound = next(iter(LIMITS[name]["speed"].items()))
    negative = text.replace(f"[problem.speed]\n{joint} = {bound!r}", f"[problem.speed]\n{joint} = -1.0")
    with pytest.raises(hoprs.configfile.ConfigError, match=rf"\[problem.speed\] {joint}: .*must be > 0"):
        tree_config.loads(negative, "q.toml", folder=tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(LIMITS))
def test_every_seed_ends_at_the_same_bounded_optimum(name: str) -> None:
    problem = problem_of(name, **LIMITS[name])
    energies = [hoprs.optimize(problem, seed=seed).energy for seed in range(16)]
    assert max(energies) - min(energies) <= 1e-9 * min(energies), energies
