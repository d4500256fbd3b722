"""The hopper of examples/hopper.xml hops in MuJoCo: 20 hops in a row without falling, in place (after a push)
and at 0.5 m/s, every touchdown's body angle and leg angle within 0.5 deg of what its stance asked for, with
ideal motors and behind servos that lag 10 ms (believed 8 ms); the stance's laws (hoprs.stance) in arithmetic;
bad input refused by name."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import hoprs
from hoprs import mujoco_hop, stance

pytest.importorskip("mujoco")

HOPPER = str(Path(__file__).resolve().parent.parent / "examples" / "hopper.xml")
HALF_DEGREE = math.radians(0.5)


@pytest.fixture(scope="module")
def in_place() -> mujoco_hop.Hops:
    return mujoco_hop.hop(HOPPER, hops=20, push=0.3)


@pytest.fixture(scope="module")
def forward() -> mujoco_hop.Hops:
    return mujoco_hop.hop(HOPPER, hops=20, speed=0.5)


@pytest.fixture(scope="module")
def lagging_in_place() -> mujoco_hop.Hops:
    return mujoco_hop.hop(HOPPER, hops=20, push=0.3, servo_lag=0.01, believed_lag=0.008)


@pytest.fixture(scope="module")
def lagging_forward() -> mujoco_hop.Hops:
    return mujoco_hop.hop(HOPPER, hops=20, speed=0.5, servo_lag=0.01, believed_lag=0.008)


def _lands_as_asked(run: mujoco_hop.Hops, length_tolerance: float = 2e-3) -> None:
    assert run.fell is None, run.fell
    assert [h.number for h in run.hops] == list(range(1, 21))
    body, leg, length = run.worst
    assert body < HALF_DEGREE and leg < HALF_DEGREE, run.table()
    assert length < length_tolerance, run.table()
    for h in run.hops:
        assert abs(h.flight_time - h.planned_time) < 5e-3  # the flight lands when its plan ends
        assert h.replans > 0.5 * h.ticks  # replanned every tick but the held end


def test_the_hopper_is_read_as_the_planners_robot() -> None:
    robot = hoprs.Robot.from_mjcf(HOPPER)
    assert robot.model == "multibody"
    assert robot.upper_leg == pytest.approx(0.4)
    assert robot.body_mass == pytest.approx(10.0) and robot.leg_mass == pytest.approx(1.0)
    assert robot.limits.hip == pytest.approx((-1.0, 1.0)) and robot.limits.leg == pytest.approx((0.0, 0.15))


def test_it_hops_in_place_20_times_after_a_push(in_place: mujoco_hop.Hops) -> None:
    _lands_as_asked(in_place)
    assert in_place.hops[0].speed[0] > 0.2  # the push
    assert all(abs(h.speed[0]) < 0.02 for h in in_place.hops[5:])  # and Raibert's placement took it back
    assert all(abs(h.speed[1] - 1.6) < 0.1 for h in in_place.hops[5:])  # the thrust: the takeoff asked for


def test_it_hops_forward_20_times_at_half_a_metre_a_second(forward: mujoco_hop.Hops) -> None:
    _lands_as_asked(forward)
    assert all(abs(h.speed[0] - 0.5) < 0.1 for h in forward.hops[5:])
    assert all(h.target[0] + h.target[2] < 0 for h in forward.hops[5:])  # the foot placed forward
    assert forward.x[-1] > 0.5 * (forward.t[-1] - 2.0)


@pytest.mark.parametrize("case", ["lagging_in_place", "lagging_forward"])
def test_it_hops_20_times_behind_servos_that_lag_10_ms_believed_8_ms(case: str, request: pytest.FixtureRequest) -> None:
    # The replanner leads the servos (Replanner.command) and fits their lag from the ticks. The leg lands at the
    # end of its range, where the command is held within it: the lag's output closes in on the range's end
    # exponentially, and the leg lands up to 2-3 mm short.
    run: mujoco_hop.Hops = request.getfixturevalue(case)
    assert run.servo_lag == 0.01 and run.believed_lag == 0.008
    print(run.describe())
    _lands_as_asked(run, length_tolerance=3e-3)


def test_the_log_describes_the_hops(forward: mujoco_hop.Hops) -> None:
    text = forward.describe()
    assert text.startswith("20 hops at +0.4") and "without falling" in text
    table = forward.table().splitlines()
    assert len(table) == 22 and table[0].startswith("| hop | flight [s]")
    assert len(forward.t) == len(forward.theta) == len(forward.contact) > 100
    with pytest.raises(ValueError):
        forward.t[0] = 1.0  # frozen


def test_foot_placement_is_raiberts_rule() -> None:
    assert stance.foot_placement(0.5, 0.2, 0.5, 0.1) == pytest.approx(0.05)  # the neutral point, v T_s / 2
    assert stance.foot_placement(0.5, 0.2, 0.0, 0.1) == pytest.approx(0.1)  # forward, to slow down
    assert stance.leg_angle(0.1, 0.5) == pytest.approx(-math.asin(0.2))  # forward is a negative leg angle
    assert stance.leg_angle(10.0, 0.5) == pytest.approx(-math.pi / 3)


def test_the_thrust_balances_the_extensions_energy() -> None:
    m, g, k, s, v = 11.0, 9.81, 6000.0, 0.08, 1.6
    force = stance.thrust(mass=m, gravity=g, stiffness=k, stroke=s, cos_leg=1.0, takeoff_speed=v)
    assert 0.5 * k * s**2 + force * s == pytest.approx(0.5 * m * v**2 + m * g * s)
    assert stance.thrust(mass=m, gravity=g, stiffness=k, stroke=0.0, cos_leg=1.0, takeoff_speed=v) == 0.0
    assert stance.thrust(mass=m, gravity=g, stiffness=1e6, stroke=s, cos_leg=1.0, takeoff_speed=v) == 0.0


def test_the_hip_torque_turns_the_body_back() -> None:
    # The body feels minus the hip's torque: a body turned forward (+) gets a positive hip torque.
    args = {"target": 0.0, "inertia": 1.0, "body_inertia": 0.4, "bandwidth": 20.0}
    assert stance.hip_torque(theta=0.1, momentum=0.0, **args) == pytest.approx(0.4 * 400 * 0.1)
    assert stance.hip_torque(theta=0.0, momentum=0.5, **args) == pytest.approx(0.4 * 40 * 0.5)


@pytest.mark.parametrize(
    ("field", "value", "error"),
    [
        ("hops", 0, ValueError),
        ("hops", 2.0, TypeError),
        ("speed", math.nan, ValueError),
        ("speed", "fast", TypeError),
        ("takeoff_speed", -1.0, ValueError),
        ("rate", 0.0, ValueError),
        ("replan", 1, TypeError),
        ("leg_length", 0.3, ValueError),
        ("mass_error", 0.9, ValueError),
        ("push", math.inf, ValueError),
        ("servo_lag", -0.01, ValueError),
        ("servo_lag", "10 ms", TypeError),
        ("believed_lag", math.nan, ValueError),
    ],
)
def test_bad_input_is_refused_by_name(field: str, value: object, error: type[Exception]) -> None:
    with pytest.raises(error, match=field):
        mujoco_hop.hop(HOPPER, **{field: value})  # type: ignore[arg-type]


def test_a_model_that_is_no_springy_planar_hopper_is_refused() -> None:
    stiff = Path(HOPPER).read_text(encoding="utf-8").replace('stiffness="6000"', 'stiffness="0"')
    with pytest.raises(ValueError, match="springy leg"):
        mujoco_hop.hop(stiff)
    with pytest.raises(ValueError, match="planar root"):
        mujoco_hop.hop(str(Path(HOPPER).parent / "heavy_thigh.xml"))


def test_the_hop_command_flies_behind_lagging_servos_and_refuses_a_bad_lag() -> None:
    import subprocess
    import sys

    def hoprs_hop(*args: str) -> subprocess.CompletedProcess[str]:
        command = [sys.executable, "-m", "hoprs", "hop", HOPPER, "--hops", "3", *args]
        return subprocess.run(command, capture_output=True, text=True)

    done = hoprs_hop("--push", "0.2", "--servo-lag", "0.01", "--believed-lag", "0.008")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert "servos lagging 0.01 s (believed 0.008 s)" in lines[0]
    assert len([line for line in lines if line.startswith("| ")]) == 2 + 3
    assert lines[-2].startswith("3 hops at") and "without falling" in lines[-2]
    refused = hoprs_hop("--servo-lag", "-0.01")
    assert refused.returncode == 2
    assert "servo_lag must be finite and >= 0, got -0.01" in refused.stderr
