"""Servos in the closed loop: the replanner's command leads a first-order servo lag so that the joints follow the
plan (checked against SciPy's integration of the lag), the lag is fitted from the ticks, and a real hop's flight
(0.3-0.6 s) flown in MuJoCo with a 10 ms lag believed as 8 ms, the model 10% heavy, an untold takeoff rate of
0.3 rad/s and noise at 500 Hz with a budget of one tick lands the body within 0.1 deg and the joints within
2e-3, every limit held."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import hoprs
from hoprs.mujoco import fly

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
TARGET = (-0.4, 0.15, 0.1)


def mistaken(path: Path, duration: float, target: tuple[float, float, float] = TARGET) -> hoprs.Problem:
    truth = hoprs.Robot.from_mjcf(path)
    assert truth.body_mass is not None
    model = dataclasses.replace(truth, body_mass=1.1 * truth.body_mass, thigh_mass=1.1 * truth.thigh_mass)
    return hoprs.Problem(duration=duration, target=target, robot=model)


@pytest.fixture(scope="module")
def hop() -> hoprs.Result:
    return hoprs.optimize(hoprs.Problem(duration=0.4, target=TARGET))


def test_the_command_leads_a_first_order_lag_onto_the_plan(hop: hoprs.Result) -> None:
    lag = 0.01
    rp = hoprs.Replanner(hop.problem, rate=500.0, plan=hop, servo_lag=lag, fit_lag=False)

    def servo(t: float, p: np.ndarray) -> np.ndarray:
        return (np.array(rp.command(min(t, hop.problem.duration))) - p) / lag

    times = np.linspace(0.0, hop.problem.duration, 401)
    flown = solve_ivp(servo, (0.0, times[-1]), hop.problem.start[:2], t_eval=times, rtol=1e-11, atol=1e-12)
    planned = np.array([rp.reference(float(t))[:2] for t in times])
    # The lag's exact inverse, but for the knots where the plan's acceleration jumps and the command with it.
    assert np.abs(flown.y.T - planned).max() < 1e-7
    np.testing.assert_allclose(flown.y[:, -1], TARGET[:2], atol=1e-7)
    # Without the lead the same servo ends behind the plan by about lag * rate.
    still = hoprs.Replanner(hop.problem, rate=500.0, plan=hop)
    assert still.command(0.2) == still.reference(0.2)[:2]
    behind = solve_ivp(
        lambda t, p: (np.array(still.command(min(t, times[-1]))) - p) / lag, (0.0, times[-1]), hop.problem.start[:2]
    )
    assert np.abs(behind.y[:, -1] - TARGET[:2]).max() > 1e-3


def test_the_command_stays_within_the_joints_limits() -> None:
    robot = hoprs.Robot.from_mjcf(EXAMPLES / "heavy_thigh.xml")
    problem = hoprs.Problem(duration=0.45, target=(-0.4, 0.15, 0.2), robot=robot)
    plan = hoprs.optimize(problem)
    rp = hoprs.Replanner(problem, rate=500.0, plan=plan, servo_lag=0.05, fit_lag=False)
    times = np.linspace(0.0, problem.duration, 2001)
    commands = np.array([rp.command(float(t)) for t in times])
    references = np.array([rp.reference(float(t)) for t in times])
    low, high = problem.robot.limits.leg
    # The plan presses the leg's stop, where the lead alone would overshoot it.
    assert references[:, 1].max() == pytest.approx(high, abs=1e-4)
    assert (references[:, 1] + 0.05 * references[:, 3]).max() > high + 1e-2
    assert commands[:, 1].max() <= high and commands[:, 1].min() >= low
    # Where the clamp is not engaged, the command is the plan led by the lag.
    free = (commands[:, 1] > low) & (commands[:, 1] < high)
    np.testing.assert_allclose(commands[free, 1], references[free, 1] + 0.05 * references[free, 3], atol=1e-12)


def test_the_lag_fit_finds_a_lag_believed_too_short_from_the_ticks(hop: hoprs.Result) -> None:
    # Ticks of an ideal first-order servo of 10 ms: the command in force, and a joint that lags it exactly.
    rp = hoprs.Replanner(hop.problem, rate=500.0, plan=hop, servo_lag=0.008, budget=None, hold=0.39)
    assert rp.servo_lags == (0.008, 0.008)
    moved = np.zeros(2)  # sum of rate^2 dt: what the data weigh against the prior's 1e-2
    for k in range(1, 300):
        t = k / 1000.0
        command = np.array(rp.command(t))
        u1, u2 = rp.reference(t)[2:]
        # The joint where the true lag has it: p = c - tau p', with p' = the plan's rate.
        position = command - 0.010 * np.array([u1, u2])
        rp.step(t, psi=position[0], l=position[1], theta=0.0, psi_rate=u1, l_rate=u2, theta_rate=0.0)
        moved += 1e-3 * np.array([u1, u2]) ** 2
    # Least squares with the believed lag as a prior of weight 1e-2: exact, and near the true lag.
    np.testing.assert_allclose(rp.servo_lags, (1e-2 * 0.008 + moved * 0.010) / (1e-2 + moved), rtol=1e-9)
    np.testing.assert_allclose(rp.servo_lags, 0.010, rtol=2e-2)
    fixed = hoprs.Replanner(hop.problem, rate=500.0, plan=hop, servo_lag=0.008, fit_lag=False)
    assert fixed.servo_lags == (0.008, 0.008)


def test_a_replan_keeps_the_servos_command_within_the_range_and_unclamped() -> None:
    # The plan of test_the_command_stays_within_the_joints_limits presses the leg's stop, where its command is
    # clamped; a replan, which knows the lag, keeps r + tau r' within the range itself.
    robot = hoprs.Robot.from_mjcf(EXAMPLES / "heavy_thigh.xml")
    problem = hoprs.Problem(duration=0.45, target=(-0.4, 0.15, 0.2), robot=robot)
    lag = 0.05
    rp = hoprs.Replanner(problem, rate=500.0, plan=hoprs.optimize(problem), servo_lag=lag, fit_lag=False, budget=None)
    psi, leg, u1, u2 = rp.reference(0.01)
    assert rp.step(0.01, psi=psi, l=leg, theta=1e-3, psi_rate=u1, l_rate=u2, theta_rate=0.0).replanned
    times = np.linspace(0.01, problem.duration, 4001)
    references = np.array([rp.reference(float(t)) for t in times])
    led = references[:, :2] + lag * references[:, 2:]
    commands = np.array([rp.command(float(t)) for t in times])
    low, high = robot.limits.leg
    assert led[:, 1].max() == pytest.approx(high, abs=1e-6) and led[:, 1].max() <= high + 1e-9
    assert led[:, 1].min() >= low - 1e-9
    np.testing.assert_allclose(commands, led, rtol=0, atol=1e-9)
    # The plan in force says so: its robot's command lead is the lag, and the leg's command is on its stop.
    assert rp.plan.problem.robot.limits.command_lead == (lag, lag)
    (report,) = (r for r in rp.plan.limits if r.name == "command[1]")
    assert report.active


def test_replans_no_motion_within_the_led_commands_meets_drop_the_lead() -> None:
    # The hopper's 0.15 m leg behind 16 ms servos, the body turning at 0.3 rad/s it was not told of: no motion
    # keeps r + tau r' within the ranges to the target, so the replan goes without the lead (its commands
    # clamped as before) rather than keep the first plan; the next tick tries the lead again.
    problem = hoprs.Problem(duration=0.6, target=(-0.4, 0.1, 0.1), robot=hoprs.Robot.from_mjcf(EXAMPLES / "hopper.xml"))
    rp = hoprs.Replanner(problem, rate=200.0, plan=hoprs.optimize(problem), servo_lag=0.016, fit_lag=False, budget=None)
    psi, leg, _, _ = rp.reference(0.005)
    assert rp.step(0.005, psi=psi, l=leg, theta=0.0, psi_rate=0.0, l_rate=0.0, theta_rate=0.3).replanned
    unled = rp.plan.problem
    assert unled.robot.limits.command_lead is None
    limits = dataclasses.replace(unled.robot.limits, command_lead=(0.016, 0.016))
    with pytest.raises(hoprs.InfeasibleError, match=r"command\[1\] l \+ 0\.016 s u2 in \[0, 0\.15\] m"):
        hoprs.optimize(dataclasses.replace(unled, robot=dataclasses.replace(unled.robot, limits=limits)))
    psi, leg, u1, u2 = rp.reference(0.01)
    assert rp.step(0.01, psi=psi, l=leg, theta=1.5e-3, psi_rate=u1, l_rate=u2, theta_rate=0.3).replanned


# Each robot of examples/ with two joints and its target: the hopper's leg (0 to 0.15 m) lands mid-stroke (a
# target on a range's end is one a lagging servo whose command keeps within the range reaches only as
# t -> infinity).
LANDINGS = {
    "paper_20kg.xml": TARGET,
    "paper_20kg_planar.xml": TARGET,
    "heavy_thigh.xml": TARGET,
    "hopper.xml": (-0.4, 0.1, 0.1),
}


@pytest.mark.parametrize("name", list(LANDINGS))
@pytest.mark.parametrize("duration", [0.3, 0.6])
def test_a_hop_behind_lagging_servos_lands_on_target(name: str, duration: float) -> None:
    path = EXAMPLES / name
    problem = mistaken(path, duration, LANDINGS[name])
    plan = hoprs.optimize(problem)
    limits = hoprs.Robot.from_mjcf(path).limits
    for seed in (0, 1, 2):
        replanner = hoprs.Replanner(problem, rate=500.0, plan=plan, servo_lag=0.008)  # budget: one tick
        # Every robot flown at MuJoCo's step of 1e-4 s (hopper.xml's own 2.5e-4 s is its stance's): the stiff
        # servo that plays the lag's output trails a joint that stops fast at the end of the flight, as the
        # hopper's hip does at 0.3 s, by more the longer the step: its hip lands 0.85-1.04e-3 rad off at 1e-4 s
        # and 2.0-2.3e-3 at 2e-4 s (seeds 0-3, four flights at once on two cores).
        flight = fly(path, replanner, body_rate=0.3, servo_lag=0.01, noise=1e-4, seed=seed, timestep=1e-4)
        assert abs(math.degrees(flight.open_loop_theta_error)) > 3.0
        assert abs(math.degrees(flight.theta_error)) < 0.1
        assert np.abs(flight.landing_error[:2]).max() < 2e-3
        # Every plan in force holds the ranges; the flown joints hold them to the softness of MuJoCo's joint
        # limits (the hopper's leg, commanded onto its stop, presses it by up to 6e-5 m).
        times = np.linspace(0.0, problem.duration, 1501)
        references = np.array([replanner.reference(float(t))[:2] for t in times])
        for c, bounds in ((0, limits.hip), (1, limits.leg)):
            if bounds is not None:
                assert bounds[0] - 1e-9 <= references[:, c].min() and references[:, c].max() <= bounds[1] + 1e-9
                assert bounds[0] - 1e-4 <= flight.q[:, c].min() and flight.q[:, c].max() <= bounds[1] + 1e-4
        # The fit found the true lag of both servos.
        np.testing.assert_allclose(replanner.servo_lags, 0.01, rtol=0.02)


def test_the_hopper_behind_lagging_servos_lands_its_longest_hop() -> None:
    # examples/hopper.xml's 0.6 s hop under the same conditions: its replans stall often, and the continuation in
    # the limits that rescues them takes longer than a tick; cut at the deadline, none ever finished and the
    # first plan was kept to the end, 0.6 deg off.
    path = EXAMPLES / "hopper.xml"
    problem = dataclasses.replace(mistaken(path, 0.6), target=(-0.4, 0.1, 0.1))
    plan = hoprs.optimize(problem)
    for seed in (0, 1):
        replanner = hoprs.Replanner(problem, rate=500.0, plan=plan, servo_lag=0.008)  # budget: one tick
        flight = fly(path, replanner, body_rate=0.3, servo_lag=0.01, noise=1e-4, seed=seed, timestep=1e-4)
        assert abs(math.degrees(flight.open_loop_theta_error)) > 3.0
        assert abs(math.degrees(flight.theta_error)) < 0.1
        assert np.abs(flight.landing_error[:2]).max() < 2e-3
        assert sum(tick.replanned for tick in replanner.log) > len(replanner.log) // 4


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"servo_lag": -0.01}, ValueError, "servo_lag must be finite and >= 0"),
        ({"servo_lag": "10 ms"}, TypeError, "servo_lag must be a float"),
        ({"fit_lag": 1}, TypeError, "fit_lag must be a bool"),
        ({"iterations": 0}, ValueError, r"iterations must be an int in \[1, 100\]"),
        ({"iterations": 2.5}, TypeError, "iterations must be an int"),
    ],
)
def test_bad_servo_settings_are_refused_by_name(
    hop: hoprs.Result, kwargs: dict[str, object], error: type[Exception], match: str
) -> None:
    with pytest.raises(error, match=match):
        hoprs.Replanner(hop.problem, plan=hop, **kwargs)  # type: ignore[arg-type]


def test_a_replan_whose_warm_start_stalls_is_searched_from_scratch() -> None:
    # The hopper's 0.3 s flight, then a body rate of 0.3 rad/s the plan was not told of: the warm-started
    # polish stalls in the plan's basin; the search finds the dearer motion that still lands on target.
    problem = hoprs.Problem(duration=0.3, target=(-0.4, 0.1, 0.1), robot=hoprs.Robot.from_mjcf(EXAMPLES / "hopper.xml"))
    plan = hoprs.optimize(problem)
    ticks = {}
    for search in (False, True):
        rp = hoprs.Replanner(problem, rate=500.0, plan=plan, budget=None, search=search)
        psi, leg, u1, u2 = rp.reference(0.002)
        ticks[search] = rp.step(0.002, psi=psi, l=leg, theta=6e-4, psi_rate=u1, l_rate=u2, theta_rate=0.3)
        if search:
            assert ticks[search].status == "replanned" and rp.plan.ok
            assert rp.plan.problem.robot.momentum == pytest.approx(ticks[search].momentum)
            assert rp.plan.energy > 5 * plan.energy  # another basin, not the plan in force nudged
    assert ticks[False].status == "kept: the replan did not converge"
    with pytest.raises(TypeError, match="search must be a bool"):
        hoprs.Replanner(problem, plan=plan, search="yes")  # type: ignore[arg-type]


def test_a_real_time_iteration_bounds_each_tick_and_still_lands() -> None:
    # At most three SQP iterations per tick: a replan that runs out is carried to the next tick, or put in
    # force where it already meets the target and the limits; the hop lands as the unbounded loop does.
    path = EXAMPLES / "heavy_thigh.xml"
    problem = mistaken(path, 0.4)
    replanner = hoprs.Replanner(problem, rate=500.0, servo_lag=0.008, budget=None, iterations=3)
    flight = fly(path, replanner, body_rate=0.3, servo_lag=0.01, noise=1e-4, seed=0)
    ran = [tick for tick in flight.log if tick.replan_time > 0]
    assert ran and max(tick.iterations for tick in ran) <= 3
    assert sum(tick.replanned for tick in ran) > len(ran) // 2
    assert any(tick.status == "kept: the replan did not converge" for tick in ran)
    assert abs(math.degrees(flight.theta_error)) < 0.1
    assert np.abs(flight.landing_error[:2]).max() < 2e-3


def test_a_plan_index_out_of_range_raises_index_error_across_the_binding(hop: hoprs.Result) -> None:
    rp = hoprs.Replanner(hop.problem, plan=hop, servo_lag=0.01)
    assert rp._core.command_lead(-1) == rp._core.command_lead(0)
    for call in (rp._core.segment, rp._core.command_lead):
        for index in (1, -2):
            with pytest.raises(IndexError, match=rf"segment index {index} out of range for 1 plans"):
                call(index)
