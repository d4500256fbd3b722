"""One front for every robot: ``Robot.from_mjcf`` reads the two-joint robot or any planar tree, ``Problem`` takes
either with its states by joint name, ``optimize`` plans a tree's ``Problem`` exactly as its ``TreeProblem``, and
``Limits`` go by joint name; a tree's problem handed to a two-joint function is refused saying where it goes."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from tree_cases import CASES, EXAMPLES, problem_of

import hoprs

pytest.importorskip("mujoco")

KNEE = os.path.join(EXAMPLES, "knee_leg.xml")


def test_from_mjcf_reads_the_two_joint_robot_as_before_and_any_other_tree_as_a_planar_tree() -> None:
    built = hoprs.Robot.from_mjcf(os.path.join(EXAMPLES, "heavy_thigh.xml"))
    assert isinstance(built, hoprs.Robot) and built.joints == ("hip", "leg")
    assert built == hoprs.Robot.from_mjcf(os.path.join(EXAMPLES, "heavy_thigh.xml"), hip="hip")
    for name in CASES:
        read = hoprs.Robot.from_mjcf(os.path.join(EXAMPLES, f"{name}.xml"))
        assert isinstance(read, hoprs.PlanarTree)
        assert read == hoprs.PlanarTree.from_mjcf(os.path.join(EXAMPLES, f"{name}.xml"))
    # Naming a joint asks for the two-joint robot, and a tree is refused with the reason.
    with pytest.raises(ValueError, match="leg: expected one slide joint below the root, found none"):
        hoprs.Robot.from_mjcf(KNEE, hip="hip")


@pytest.mark.parametrize("name", list(CASES))
def test_a_trees_problem_plans_bit_identically_to_its_tree_problem(name: str) -> None:
    start, target = CASES[name]
    tree = hoprs.Robot.from_mjcf(os.path.join(EXAMPLES, f"{name}.xml"))
    assert isinstance(tree, hoprs.PlanarTree)
    problem = hoprs.Problem(tree, duration=0.5, start=start, target=target)
    assert problem.joints == tree.joints and problem.dimension == len(tree.joints) * 4
    assert hoprs.TreeProblem.of(problem) == problem_of(name)
    result = hoprs.optimize(problem, seed=3)
    reference = hoprs.optimize(problem_of(name), seed=3)
    assert isinstance(result, hoprs.TreeResult)
    assert np.array_equal(result.params, reference.params) and result.energy == reference.energy
    np.testing.assert_allclose(result.final_state, problem.target, atol=1e-9)


def test_states_and_controls_by_joint_name_equal_the_sequences() -> None:
    by_name = hoprs.Problem(
        target={"theta": 0.2, "leg": 0.25, "hip": -0.5},
        start={"hip": 0.1, "leg": 0.0, "theta": 0.0},
        start_controls={"leg": 0.01},
    )
    assert by_name == hoprs.Problem(target=(-0.5, 0.25, 0.2), start=(0.1, 0.0, 0.0), start_controls=(0.0, 0.01))
    # The defaults are the paper's Sec. 5 experiment.
    assert hoprs.Problem().target == (-math.pi / 4, 0.25, math.pi / 12) and hoprs.Problem().start == (0.0,) * 3
    tree = hoprs.PlanarTree.from_mjcf(KNEE)
    named = hoprs.Problem(tree, target={"knee": -0.6, "hip": 0.3, "theta": 0.05}, start_controls={"knee": 0.2})
    assert named.target == (0.3, -0.6, 0.05) and named.start_controls == (0.0, 0.2) and named.start == (0.0,) * 3


@pytest.mark.parametrize(
    ("fields", "error", "message"),
    [
        (
            {"target": {"hip": 0.3, "theta": 0.0}},
            ValueError,
            r"Problem.target must give every one of .*missing: \['knee'\]",
        ),
        (
            {"target": {"hip": 0.3, "knee": -0.6, "ankle": 0.0, "theta": 0.0}},
            ValueError,
            r"unknown: \['ankle'\]",
        ),
        (
            {},
            ValueError,
            r"Problem.target must be given for a hoprs.PlanarTree: every one of \('hip', 'knee', 'theta'\)",
        ),
        ({"target": (0.3, -0.6, 0.0), "penalty": 1.0}, ValueError, "Problem.penalty must be left at 1000000.0"),
        ({"target": (0.3, -0.6, 0.0), "basis": "fourier"}, ValueError, "Problem.basis must be left at 'spline'"),
        ({"target": (0.3, -0.6)}, ValueError, r"Problem.target must have 3 values \('hip', 'knee', 'theta'\)"),
        ({"target": (0.3, -0.6, float("nan"))}, ValueError, r"Problem.target\[2\] must be finite"),
        ({"target": (0.3, -0.6, 0.0), "start_controls": {"toe": 1.0}}, ValueError, r"names joints the tree does not"),
        ({"target": (0.3, -0.6, 0.0), "duration": -1.0}, ValueError, "duration must be > 0"),
    ],
)
def test_a_trees_bad_problem_is_refused_naming_the_field(fields: dict[str, object], error: type, message: str) -> None:
    with pytest.raises(error, match=message):
        hoprs.Problem(hoprs.PlanarTree.from_mjcf(KNEE), **fields)  # type: ignore[arg-type]


def test_two_joint_names_are_checked_too() -> None:
    with pytest.raises(ValueError, match=r"Problem.target must give every one of \('hip', 'leg', 'theta'\)"):
        hoprs.Problem(target={"psi": 0.1, "l": 0.2, "theta": 0.0})
    with pytest.raises(TypeError, match=r"Problem.robot must be a hoprs.Robot or a hoprs.PlanarTree, got str"):
        hoprs.Problem("robot")  # type: ignore[call-overload]


def test_a_trees_problem_given_to_a_two_joint_function_says_where_it_goes() -> None:
    problem = hoprs.Problem(hoprs.PlanarTree.from_mjcf(KNEE), target=(0.3, -0.6, 0.05))
    calls = [
        lambda: hoprs.plan_many(problem, [(0.0, 0.0, 0.0)]),  # type: ignore[arg-type]
        lambda: hoprs.simulate(problem, np.zeros(8)),  # type: ignore[arg-type]
        lambda: hoprs.shortest_duration(problem),  # type: ignore[arg-type]
    ]
    for call in calls:
        with pytest.raises(TypeError, match=r"its robot is a hoprs.PlanarTree.*hoprs.plan_trees.*hoprs.TreeReplanner"):
            call()


def test_limits_by_joint_name_for_the_two_joint_robot_are_its_pairs() -> None:
    by_name = hoprs.Limits(
        ranges={"hip": (-1.0, 1.0)}, speed={"hip": 2.0, "leg": 0.5}, acceleration={"leg": 1.0, "hip": 3.0}
    )
    assert hoprs.Robot(limits=by_name).limits == hoprs.Limits(
        hip=(-1.0, 1.0), speed=(2.0, 0.5), acceleration=(3.0, 1.0)
    )
    assert hoprs.Robot(limits=hoprs.Limits(ranges={"leg": None})).limits == hoprs.Limits.none()
    with pytest.raises(ValueError, match=r"Limits.speed by joint for hoprs.Robot must give both of \('hip', 'leg'\)"):
        hoprs.Robot(limits=hoprs.Limits(speed={"hip": 2.0}))
    with pytest.raises(ValueError, match=r"Limits.ranges names joints the robot does not have: \['knee'\]"):
        hoprs.Robot(limits=hoprs.Limits(ranges={"knee": (0.0, 1.0)}))
    with pytest.raises(TypeError, match=r"Limits.speed\['hip'\] must be a float, got str"):
        hoprs.Limits(speed={"hip": "fast"})


def test_a_trees_range_by_joint_name_is_held_by_its_plan() -> None:
    tree = hoprs.PlanarTree.from_mjcf(KNEE)
    start, target = CASES["knee_leg"]
    free = hoprs.optimize(hoprs.Problem(tree, duration=0.5, start=start, target=target), seed=0)
    highest = float(free.q[:, 0].max())
    narrowed = tree.with_limits(hoprs.Limits.by_joint(ranges={"hip": (-1.2, highest - 0.005)}))
    assert narrowed.ranges[0] == (-1.2, highest - 0.005) and narrowed.ranges[1] == tree.ranges[1]
    problem = hoprs.Problem(narrowed, duration=0.5, start=start, target=target)
    held = hoprs.optimize(problem, seed=0)
    # The hip on a fine grid of the flown motion keeps below the bound the free plan crossed.
    motion = narrowed.simulate(held.params, 0.5, start=np.array(problem.start), samples=20001)
    assert motion.q[:, 0].max() <= highest - 0.005 + 1e-9 and held.breach <= 1e-10
    np.testing.assert_allclose(held.final_state, problem.target, atol=1e-9)
    assert held.energy > free.energy


@pytest.mark.parametrize(
    ("limits", "message"),
    [
        (hoprs.Limits(), r"Limits.leg is the two-joint robot's; a tree's limits go by joint name"),
        (hoprs.Limits.by_joint(ranges={"toe": (0.0, 1.0)}), r"Limits.ranges names joints the tree does not have"),
        (hoprs.Limits(leg=None, speed=(1.0, 1.0)), r"Limits.speed is a pair, the two-joint robot's"),
        (hoprs.Limits.by_joint(speed={"hip": -1.0}), r"Limits.speed\['hip'\] must be > 0"),
    ],
)
def test_a_trees_limits_are_refused_unless_by_its_joints(limits: hoprs.Limits, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        hoprs.PlanarTree.from_mjcf(KNEE).with_limits(limits)


def test_a_trees_speed_limit_by_joint_name_is_held_by_its_plan() -> None:
    tree = hoprs.PlanarTree.from_mjcf(KNEE)
    start, target = CASES["knee_leg"]
    free = hoprs.optimize(hoprs.Problem(tree, duration=0.5, start=start, target=target), seed=0)
    fastest = float(np.abs(free.u[:, 1]).max())
    bounded = tree.with_limits(hoprs.Limits.by_joint(speed={"knee": 0.9 * fastest}))
    assert bounded.speeds == (None, 0.9 * fastest) and bounded.accelerations == (None, None)
    problem = hoprs.Problem(bounded, duration=0.5, start=start, target=target)
    assert hoprs.TreeProblem.of(problem).bounds == ((None, 0.9 * fastest), (None, None))
    held = hoprs.optimize(problem, seed=0)
    motion = bounded.simulate(held.params, 0.5, start=np.array(problem.start), samples=20001)
    assert np.abs(motion.u[:, 1]).max() <= 0.9 * fastest + 1e-9 and held.breach <= 1e-9
    np.testing.assert_allclose(held.final_state, problem.target, atol=1e-9)
    assert held.energy > free.energy
    assert hoprs.TreeReplanner(problem, rate=200.0, plan=held).problem.bounds == ((None, 0.9 * fastest), (None, None))


def paper_tree() -> hoprs.PlanarTree:
    """The paper's robot (Sec. 2) as a tree: an infinitely heavy body of inertia ``I``, a massless thigh and the
    foot's point mass ``m`` at ``d + l`` along the leg's slide, its stroke the range of ``l``."""
    return hoprs.PlanarTree(
        joints=("hip", "leg"),
        parents=(None, 0),
        kinds=("hinge", "slide"),
        axes=((0.0, 0.0), (-1.0, 0.0)),
        signs=(1.0, 1.0),
        masses=(math.inf, 0.0, 10.0),
        inertias=(16.66, 0.0, 0.0),
        centres=((0.0, 0.0), (0.0, 0.0), (-0.5, 0.0)),
        ranges=(None, (0.0, 0.5)),
    )


@pytest.mark.parametrize("name", ["paper", "heavy_thigh", "paper_20kg_planar"])
def test_the_two_joint_robots_planned_as_trees_reach_the_same_optimum(name: str) -> None:
    """The tree's planner, its map and polish written apart from the two-joint one's, finds the same exact optimum
    on the paper's Sec. 5 problem and on the robots as built (their MJCF ranges held by both)."""
    if name == "paper":
        robot, tree, target = hoprs.Robot(), paper_tree(), hoprs.Problem().target
    else:
        path = os.path.join(EXAMPLES, f"{name}.xml")
        robot, tree, target = hoprs.Robot.from_mjcf(path, hip="hip"), hoprs.PlanarTree.from_mjcf(path), (-0.6, 0.2, 0.2)
    two_joint = hoprs.optimize(hoprs.Problem(robot, target=target), seed=0)
    as_tree = hoprs.optimize(hoprs.Problem(tree, target=target), seed=0)
    assert two_joint.ok and as_tree.breach <= 1e-10
    assert abs(as_tree.energy - two_joint.energy) <= 1e-9 * two_joint.energy
    np.testing.assert_allclose(as_tree.params, two_joint.params, atol=1e-7)


def test_hoprs_mujoco_replays_and_flies_a_tree_as_mujoco_tree_does() -> None:
    import hoprs.mujoco
    from hoprs.mujoco_tree import replay_tree

    start, target = CASES["knee_leg"]
    plan = hoprs.optimize(hoprs.Problem(hoprs.Robot.from_mjcf(KNEE), duration=0.5, start=start, target=target))
    flown = hoprs.mujoco.replay(plan, KNEE)
    assert abs(flown.theta_error) < 1e-5
    again = replay_tree(plan.motion, KNEE)
    assert np.array_equal(flown.landing_error, again.landing_error)
    with pytest.raises(TypeError, match="hip and leg name the two-joint robot's joints"):
        hoprs.mujoco.replay(plan, KNEE, hip="hip")  # type: ignore[call-overload]
    problem = hoprs.Problem(hoprs.Robot.from_mjcf(KNEE), duration=0.5, start=start, target=target)
    replanner = hoprs.TreeReplanner(problem, rate=200.0)  # a tree's Problem, as its TreeProblem
    assert replanner.problem == hoprs.TreeProblem.of(problem) == plan.problem
    with pytest.raises(TypeError, match="hip and leg name the two-joint robot's joints"):
        hoprs.mujoco.fly(KNEE, replanner, leg="knee")  # type: ignore[call-overload]


def test_the_two_joint_commands_refuse_a_tree_saying_why() -> None:
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-m", "hoprs", "fly", KNEE], capture_output=True, text=True, timeout=120, check=False
    )
    assert done.returncode == 2, done.stderr
    assert "hip: expected one hinge joint below the root, found hinge 'hip', hinge 'knee'" in done.stderr
