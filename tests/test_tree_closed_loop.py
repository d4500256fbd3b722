"""``hoprs.Replanner`` for a planar tree: a tree's problem (a ``hoprs.Problem`` of a ``hoprs.PlanarTree`` or a
``hoprs.TreeProblem``) makes a ``hoprs.TreeReplanner`` with the same arguments, which ``hoprs.mujoco.fly`` flies
as it flies an explicit one (the same ticks and the same flight, bit for bit, where no budget makes the replans
depend on the clock), and the settings the two loops do not share are refused by name."""

from __future__ import annotations

import dataclasses
import math
import os
from typing import TYPE_CHECKING

import numpy as np
import pytest
from tree_cases import CASES, EXAMPLES, problem_of

import hoprs

if TYPE_CHECKING:
    from hoprs.mujoco_tree import TreeFlight

pytest.importorskip("mujoco")

TAILED = os.path.join(EXAMPLES, "tailed_hopper.xml")


def tailed_problem() -> hoprs.Problem[hoprs.PlanarTree]:
    """The tailed hopper's case as a ``hoprs.Problem`` of the tree ``hoprs.Robot.from_mjcf`` reads."""
    tree = hoprs.Robot.from_mjcf(TAILED)
    assert isinstance(tree, hoprs.PlanarTree)
    start, target = CASES["tailed_hopper"]
    return hoprs.Problem(tree, duration=0.5, start=start, target=target)


def flown(replanner: hoprs.TreeReplanner) -> TreeFlight:
    """The tailed hopper flown in MuJoCo by ``hoprs.mujoco.fly``: an untold takeoff rate of 0.3 rad/s, servos
    lagging 10 ms (believed 8 ms), noise 1e-4."""
    from hoprs.mujoco import fly
    from hoprs.mujoco_tree import TreeFlight

    flight = fly(TAILED, replanner, body_rate=0.3, servo_lag=0.010, noise=1e-4, seed=1)
    assert isinstance(flight, TreeFlight)
    return flight


def test_a_trees_replanner_flies_and_lands_as_an_explicit_tree_replanner_does() -> None:
    problem = tailed_problem()
    plan = hoprs.optimize(problem, seed=0)
    settings = {"plan": plan, "budget": None, "servo_lag": 0.008}
    made = hoprs.Replanner(problem, 500, **settings)  # type: ignore[arg-type]
    explicit = hoprs.TreeReplanner(problem, 500, **settings)  # type: ignore[arg-type]
    assert type(made) is hoprs.TreeReplanner
    assert made.problem == explicit.problem == hoprs.TreeProblem.of(problem)
    a, b = flown(made), flown(explicit)
    print(a.describe())
    assert abs(math.degrees(a.open_loop_theta_error)) > 2.0
    assert abs(math.degrees(a.theta_error)) < 0.1 and np.all(a.breach == 0.0)
    # Every tick the same but its replan's wall time; the flights the same to the bit.
    assert len(a.log) == len(b.log) > 200
    clockless = [[dataclasses.replace(tick, replan_time=0.0) for tick in f.log] for f in (a, b)]
    assert clockless[0] == clockless[1]
    for name in ("q", "reference", "open_loop_q", "landing_error"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name


def test_a_tree_problem_and_every_setting_pass_through_to_the_tree_replanner() -> None:
    problem = problem_of("knee_leg")
    plan = hoprs.optimize(problem, seed=0)
    made = hoprs.Replanner(
        problem,  # type: ignore[arg-type]
        250,
        plan=plan,
        budget=None,
        hold=0.05,
        tolerance=1e-4,
        joints="measured",
        rk4_steps=80,
        servo_lag=0.004,
        fit_lag=False,
        iterations=120,  # within the tree polish's 150, beyond the two-joint polish's 100
        search=False,
        fit_masses=False,
    )
    assert isinstance(made, hoprs.TreeReplanner) and made.first_plan is plan and made.problem is problem
    assert (made.rate, made.budget, made.hold, made.tolerance, made.joints) == (250, None, 0.05, 1e-4, "measured")
    assert (made.rk4_steps, made.servo_lag, made.iterations) == (80, 0.004, 120)
    assert not made.fit_lag and not made.search
    assert isinstance(made.open_loop(), hoprs.TreeReplanner)
    # A two-joint problem still makes the two-joint replanner.
    paper = hoprs.Replanner(hoprs.Problem(), 100, plan=hoprs.optimize(seed=0), budget=None)
    assert type(paper) is hoprs.Replanner


def test_settings_the_tree_loop_does_not_take_are_refused_by_name() -> None:
    problem = tailed_problem()
    paper_plan = hoprs.optimize(seed=0)
    with pytest.raises(TypeError, match=r"plan must be a hoprs\.TreeResult, got Result"):
        hoprs.Replanner(problem, 500, plan=paper_plan)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"iterations must be an int in \[1, 150\], got 151"):
        hoprs.Replanner(problem, 500, plan=hoprs.optimize(problem, seed=0), iterations=151)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="unexpected keyword argument 'hip'"):
        hoprs.Replanner(problem, 500, hip="hip")  # type: ignore[call-arg]
    with pytest.raises(TypeError, match=r"fit_masses is a planar tree's setting.*a hoprs\.Robot's replanner fits none"):
        hoprs.Replanner(hoprs.Problem(), 100, plan=paper_plan, fit_masses=True)
    with pytest.raises(TypeError, match=r"plan must be a hoprs\.Result, got TreeResult"):
        hoprs.Replanner(hoprs.Problem(), 100, plan=hoprs.optimize(problem, seed=0))  # type: ignore[arg-type]
    from hoprs.mujoco import fly

    made = hoprs.Replanner(problem, 500, plan=hoprs.optimize(problem, seed=0), budget=None)
    with pytest.raises(TypeError, match="hip and leg name the two-joint robot's joints"):
        fly(TAILED, made, hip="hip")
