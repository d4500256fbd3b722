"""Closed loop in flight: hoprs.Replanner replanning from the measured state at 200 Hz, flown in MuJoCo with
the planner's model off in its masses, a takeoff body rate it was not told of, servo lag and sensor noise
(hoprs.mujoco.fly); and the replanner's refusals of bad measurements."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import hoprs
from hoprs.mujoco import fly

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
ROBOTS = ["paper_20kg.xml", "paper_20kg_planar.xml", "heavy_thigh.xml"]


def mistaken(path: Path, error: float = 0.1) -> hoprs.Problem:
    """The Sec. 5 task planned for the robot in ``path`` with its body and thigh ``error`` too heavy."""
    truth = hoprs.Robot.from_mjcf(path)
    assert truth.body_mass is not None
    model = dataclasses.replace(
        truth, body_mass=truth.body_mass * (1 + error), thigh_mass=truth.thigh_mass * (1 + error)
    )
    return hoprs.Problem(robot=model)


def disturbed(path: Path, seed: int = 0) -> hoprs.mujoco.Flight:
    replanner = hoprs.Replanner(mistaken(path), rate=200.0, budget=None)
    return fly(path, replanner, body_rate=0.02, servo_lag=0.01, noise=1e-4, seed=seed)


@pytest.mark.parametrize("name", ROBOTS)
def test_the_closed_loop_lands_where_the_open_loop_misses(name: str) -> None:
    path = EXAMPLES / name
    flight = disturbed(path)
    assert abs(math.degrees(flight.open_loop_theta_error)) > 1.0
    assert abs(math.degrees(flight.theta_error)) < 0.05
    # The joints land on their targets to the servos' tracking of the reference.
    assert np.all(np.abs(flight.landing_error[:2]) <= flight.tracking_error)
    assert np.all(flight.tracking_error < 5e-3)
    replans = [tick for tick in flight.log if tick.replanned]
    assert len(replans) > 0.9 * len(flight.log)
    assert all(tick.status.startswith("held") for tick in flight.log if not tick.replanned)
    # Every limit holds throughout: the plans in force exactly, MuJoCo's joints to the servos' tracking.
    limits = hoprs.Robot.from_mjcf(path).limits
    for c, bounds in ((0, limits.hip), (1, limits.leg)):
        if bounds is not None:
            low, high = bounds
            assert flight.reference[:, c].min() >= low - 1e-9 and flight.reference[:, c].max() <= high + 1e-9
            slack = flight.tracking_error[c]
            assert flight.q[:, c].min() >= low - slack and flight.q[:, c].max() <= high + slack


def test_the_same_seed_flies_the_same_flight() -> None:
    path = EXAMPLES / "paper_20kg_planar.xml"
    one, two, other = disturbed(path, seed=3), disturbed(path, seed=3), disturbed(path, seed=4)
    np.testing.assert_array_equal(one.q, two.q)
    np.testing.assert_array_equal(one.reference, two.reference)
    assert [t.state for t in one.log] == [t.state for t in two.log]
    assert not np.array_equal(one.q, other.q)


@pytest.fixture(scope="module")
def plan() -> hoprs.Result:
    return hoprs.optimize()


def measured(rp: hoprs.Replanner, t: float, **changes: float) -> dict[str, float]:
    """What an ideal sensor would see at ``t`` on the plan in force."""
    psi, leg, u1, u2 = rp.reference(t)
    state = {"psi": psi, "l": leg, "theta": 0.1, "psi_rate": u1, "l_rate": u2, "theta_rate": 0.0}
    return state | changes


def test_a_step_replans_from_the_measurement_and_keeps_the_reference_continuous(plan: hoprs.Result) -> None:
    rp = hoprs.Replanner(hoprs.Problem(), plan=plan, budget=None)
    before = rp.reference(1.0)
    tick = rp.step(1.0, **measured(rp, 1.0))
    assert tick.replanned and rp.plan_start == 1.0 and tick.replan_time > 0
    # The new plan goes on from the old one's joints and controls, and reaches the target at the end.
    np.testing.assert_allclose(rp.reference(1.0), before, atol=1e-12)
    assert rp.plan.problem.duration == pytest.approx(4.0)
    np.testing.assert_allclose(rp.plan.final_state, hoprs.Problem().target, atol=1e-9)
    # Eq. 3's momentum, L = J theta' + m (l + d)^2 psi', at theta' = 0.
    robot = hoprs.Robot()
    assert tick.momentum == pytest.approx(robot.leg_mass * (before[1] + robot.upper_leg) ** 2 * before[2])
    # Before the replan, the first plan is in force.
    np.testing.assert_allclose(rp.reference(0.5), _at(plan, 0.5), atol=1e-12)
    assert len(rp.log) == 1 and rp.log[0] is tick


def _at(plan: hoprs.Result, t: float) -> tuple[float, float, float, float]:
    fine = hoprs.simulate(plan.problem, plan.params, samples=5001)
    k = round(t / plan.problem.duration * 5000)
    return (fine.q[k, 0], fine.q[k, 1], fine.u[k, 0], fine.u[k, 1])


def test_bad_measurements_are_refused_or_kept_out_of_the_plan(plan: hoprs.Result) -> None:
    rp = hoprs.Replanner(hoprs.Problem(), plan=plan, budget=None)
    # Within the tolerance of a limit, a measurement is taken as on it.
    assert rp.step(0.01, **measured(rp, 0.01, l=-1e-4)).replanned
    start = rp.plan_start
    tick = rp.step(0.5, **measured(rp, 0.5, theta_rate=math.nan))
    assert tick.status == "refused: theta_rate = nan is not finite" and rp.plan_start == start
    tick = rp.step(0.6, **measured(rp, 0.6, l=0.7))
    assert tick.status.startswith("refused: l = 0.7 m is outside Robot.limits") and rp.plan_start == start
    with pytest.raises(ValueError, match=r"t must increase"):
        rp.step(0.55, **measured(rp, 0.55))
    for t in (math.nan, -0.1, 5.5):
        with pytest.raises(ValueError, match=r"t must be a flight time in \[0, 5.0\] s"):
            rp.step(t, **measured(rp, 1.0))
    with pytest.raises(ValueError, match=r"t must be a flight time"):
        rp.reference(6.0)
    with pytest.raises(TypeError, match=r"psi must be a float"):
        rp.step(1.0, **measured(rp, 1.0) | {"psi": "0.1"})  # type: ignore[dict-item]


def test_the_end_is_held_and_late_or_failed_replans_keep_the_plan(plan: hoprs.Result) -> None:
    rp = hoprs.Replanner(hoprs.Problem(), plan=plan, budget=None)
    assert rp.hold == pytest.approx(0.25)
    assert rp.step(4.8, **measured(rp, 4.8)).status.startswith("held: 0.2 s left")
    late = hoprs.Replanner(hoprs.Problem(), plan=plan, budget=1e-9)
    tick = late.step(1.0, **measured(late, 1.0))
    assert "over the budget" in tick.status and late.plan_start == 0.0 and tick.replan_time > 0
    # A start speed outside a speed limit makes the replan's problem invalid: kept, not raised.
    slow = hoprs.Problem(robot=hoprs.Robot(limits=hoprs.Limits(speed=(0.3, 0.3))))
    rp = hoprs.Replanner(slow, budget=None)
    tick = rp.step(1.0, **measured(rp, 1.0, theta=100.0))
    assert tick.status.startswith("kept:") and rp.plan_start == 0.0


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"rate": 0.0}, ValueError, "rate must be finite and > 0"),
        ({"rate": "fast"}, TypeError, "rate must be a float"),
        ({"hold": -1.0}, ValueError, "hold must be finite and > 0"),
        ({"budget": math.inf}, ValueError, "budget must be finite and > 0"),
        ({"tolerance": -1.0}, ValueError, "tolerance must be a finite float >= 0"),
        ({"joints": "guessed"}, ValueError, 'joints must be "reference" or "measured"'),
        ({"rk4_steps": 2}, ValueError, "rk4_steps must be an int in"),
        ({"plan": "plan"}, TypeError, "plan must be a hoprs.Result"),
    ],
)
def test_bad_settings_are_refused_by_name(
    plan: hoprs.Result, kwargs: dict[str, object], error: type[Exception], match: str
) -> None:
    settings: dict[str, object] = {"plan": plan} | kwargs
    with pytest.raises(error, match=match):
        hoprs.Replanner(hoprs.Problem(), **settings)  # type: ignore[arg-type]


def test_a_plan_of_another_problem_or_basis_is_refused(plan: hoprs.Result) -> None:
    with pytest.raises(ValueError, match=r"plan must be a plan of problem"):
        hoprs.Replanner(hoprs.Problem(duration=4.0), plan=plan)
    with pytest.raises(ValueError, match=r'problem.basis must be "spline"'):
        hoprs.Replanner(hoprs.Problem(basis="fourier"))
    with pytest.raises(TypeError, match=r"problem must be a hoprs.Problem"):
        hoprs.Replanner("problem")  # type: ignore[arg-type]


def test_fly_refuses_a_used_replanner_and_bad_disturbances(plan: hoprs.Result) -> None:
    path = EXAMPLES / "paper_20kg.xml"
    rp = hoprs.Replanner(hoprs.Problem(), plan=plan, budget=None)
    with pytest.raises(ValueError, match=r"servo_lag must be finite and >= 0"):
        fly(path, rp, servo_lag=-0.01)
    with pytest.raises(ValueError, match=r"noise must be finite and >= 0"):
        fly(path, rp, noise=math.nan)
    with pytest.raises(ValueError, match=r"body_rate must be a finite float"):
        fly(path, rp, body_rate=math.inf)
    with pytest.raises(ValueError, match=r"seed must be an int >= 0"):
        fly(path, rp, seed=-1)
    rp.step(1.0, **measured(rp, 1.0))
    with pytest.raises(ValueError, match=r"replanner must be fresh"):
        fly(path, rp)


def test_the_fly_command_prints_both_landings_and_draws_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from hoprs.cli import main

    path = str(EXAMPLES / "paper_20kg.xml")
    args = ["fly", path, "--body-rate", "0.02", "--mass-error", "0.1", "--servo-lag", "0.01", "--noise", "1e-4"]
    assert main([*args, "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "open loop    psi" in out and "closed loop  psi" in out and "replanned" in out
    assert (tmp_path / "flight.png").stat().st_size > 10_000
    assert main(["fly", path, "--mass-error", "-2"]) == 2
    assert "--mass-error must be > -1" in capsys.readouterr().err


def test_a_replan_starts_the_joints_on_the_reference_or_where_measured(plan: hoprs.Result) -> None:
    off = {"psi": 0.01, "l": 0.002}
    rp = hoprs.Replanner(hoprs.Problem(), plan=plan, budget=None)
    ref = rp.reference(1.0)
    seen = measured(rp, 1.0, psi=ref[0] + off["psi"], l=ref[1] + off["l"])
    assert rp.step(1.0, **seen).replanned
    start = rp.plan.problem.start
    # On the reference, with the body turned as the joints' catching up will turn it (Eq. 3: b = 0).
    robot = hoprs.Robot()
    j = robot.body_inertia + robot.leg_mass * (seen["l"] + robot.upper_leg) ** 2
    a = j - robot.body_inertia
    assert start[:2] == pytest.approx(ref[:2], abs=1e-15)
    assert start[2] == pytest.approx(seen["theta"] + a * off["psi"] / j, rel=1e-12)
    measuring = hoprs.Replanner(hoprs.Problem(), plan=plan, budget=None, joints="measured")
    assert measuring.step(1.0, **seen).replanned
    assert measuring.plan.problem.start == pytest.approx((seen["psi"], seen["l"], seen["theta"]), abs=1e-15)
    assert measuring.plan.problem.start_controls == pytest.approx(ref[2:], abs=1e-15)


@pytest.mark.parametrize("intervals", [5, 8])
def test_the_replans_default_rk4_steps_keep_theta_far_below_a_sensors_noise(intervals: int) -> None:
    # A replan's knots are uniform over the flight left: four RK4 steps per interval, whatever its length.
    problem = hoprs.Problem(duration=0.4, intervals=intervals, target=(-0.4, 0.15, 0.1))
    plan = hoprs.optimize(problem, seed=0)
    rp = hoprs.Replanner(problem, rate=500.0, plan=plan, budget=None)
    assert rp.rk4_steps == 4 * intervals

    def theta(steps: int) -> float:
        flown = dataclasses.replace(problem, rk4_steps=steps, rk4_tolerance=None)
        return float(hoprs.simulate(flown, plan.params).final_state[2])

    exact = theta(4000)
    error, finer = abs(theta(rp.rk4_steps) - exact), abs(theta(2 * rp.rk4_steps) - exact)
    assert error < 1e-6  # a hundredth of a sensor's noise of 1e-4 rad
    assert 12.0 < error / finer < 20.0  # RK4's fourth order: twice the steps, 16 times less error
