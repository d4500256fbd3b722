"""The flight itself: its time from the hop, and the shortest flight in which a maneuver fits the limits."""

import dataclasses

import pytest

import hoprs


def test_flight_time_is_twice_the_rise_time() -> None:
    assert hoprs.flight_time(2.0) == pytest.approx(2 * 2.0 / 9.81, rel=1e-15)
    assert hoprs.flight_time(0.5, gravity=1.62) == pytest.approx(2 * 0.5 / 1.62, rel=1e-15)  # the Moon
    for bad, field in [((0.0,), "takeoff_speed"), ((1.0, -9.81), "gravity"), ((float("inf"),), "takeoff_speed")]:
        with pytest.raises(ValueError, match=field):
            hoprs.flight_time(*bad)
    with pytest.raises(TypeError, match="gravity"):
        hoprs.flight_time(1.0, gravity="9.81")  # type: ignore[arg-type]


def test_a_problem_from_the_hop_flies_for_its_flight_time() -> None:
    problem = hoprs.Problem.from_hop(12.0, gravity=9.81, target=(-0.5, 0.1, 0.2))
    assert problem.duration == hoprs.flight_time(12.0) and problem.target == (-0.5, 0.1, 0.2)
    with pytest.raises(TypeError, match="takes the duration from the hop"):
        hoprs.Problem.from_hop(2.0, duration=1.0)
    with pytest.raises(ValueError, match=r"Problem\.duration"):
        hoprs.Problem.from_hop(1.0, gravity=1e-9)  # a flight of 2e9 s: outside the allowed range


def fits(problem: hoprs.Problem, duration: float) -> bool:
    try:
        res = hoprs.optimize(dataclasses.replace(problem, duration=duration))
    except hoprs.InfeasibleError:
        return False
    return res.polish_converged and res.within_limits


def test_shortest_duration_is_the_edge_of_feasibility() -> None:
    problem = hoprs.Problem(robot=hoprs.Robot(limits=hoprs.Limits(speed=(0.3, 0.3))))
    shortest = hoprs.shortest_duration(problem, tolerance=1e-3)
    assert fits(problem, shortest) and not fits(problem, shortest - 2e-3)
    # A speed limit and the leg's swing bound it from below: psi must travel pi/4 at 0.3 rad/s at most.
    assert shortest > (3.14159 / 4) / 0.3


def test_shortest_duration_needs_a_bound_on_the_motors() -> None:
    with pytest.raises(ValueError, match=r"Robot\.limits\.speed or Robot\.limits\.acceleration"):
        hoprs.shortest_duration(hoprs.Problem())
    limited = hoprs.Problem(robot=hoprs.Robot(limits=hoprs.Limits(speed=(0.3, 0.3))))
    with pytest.raises(ValueError, match="polish=True"):
        hoprs.shortest_duration(limited, polish=False)
    with pytest.raises(ValueError, match="tolerance"):
        hoprs.shortest_duration(limited, tolerance=0.0)
