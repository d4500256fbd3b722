"""The flight itself: its duration from the hop, and the shortest flight in which a maneuver fits the limits."""

from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Any

from ._hoprs import InfeasibleError
from .config import Problem
from .planning import optimize

__all__ = ["flight_time", "shortest_duration"]


def _positive(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a float, got {type(value).__name__}")
    number = float(value)
    if not (math.isfinite(number) and number > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return number


def flight_time(takeoff_speed: float, gravity: float = 9.81) -> float:
    """The time of flight ``T = 2 v / g`` of a hop that leaves the ground at vertical speed ``takeoff_speed``
    [m/s] under ``gravity`` [m/s^2] (any value > 0: a small one for microgravity), landing at the height it
    took off from. Use it as ``Problem(duration=flight_time(v))``."""
    return 2.0 * _positive("takeoff_speed", takeoff_speed) / _positive("gravity", gravity)


def _fits(problem: Problem, duration: float, kwargs: dict[str, Any]) -> bool:
    """True when a motion within the limits reaches the target in ``duration``: the plan converged (an
    :class:`InfeasibleError`, or a polish that did not converge, counts as no)."""
    try:
        result = optimize(dataclasses.replace(problem, duration=duration), **kwargs)
    except InfeasibleError:
        return False
    return result.polish_converged and result.within_limits


def shortest_duration(problem: Problem, *, tolerance: float = 1e-3, longest: float = 1e3, **kwargs: Any) -> float:
    """The shortest flight ``T`` in which ``problem``'s maneuver fits the robot's limits, to ``tolerance``
    seconds, by bisection on feasibility: each trial plans the maneuver with ``hoprs.optimize(**kwargs)`` and
    counts as feasible when the plan converged within the limits. Returns the feasible end of the final
    bracket. Where ``problem.duration`` does not fit, longer flights are tried up to ``longest`` seconds.

    Only a speed or acceleration limit bounds how fast the leg can move: without one every flight is long
    enough, and this raises ``ValueError``. :class:`InfeasibleError` where no flight up to ``longest`` fits.
    """
    if not isinstance(problem, Problem):
        raise TypeError(f"problem must be a hoprs.Problem, got {type(problem).__name__}")
    tolerance = _positive("tolerance", tolerance)
    longest = _positive("longest", longest)
    limits = problem.robot.limits
    if limits.speed is None and limits.acceleration is None:
        raise ValueError(
            "shortest_duration needs Robot.limits.speed or Robot.limits.acceleration: without a bound on how "
            "fast the leg moves, every flight is long enough"
        )
    kwargs.setdefault("polish", True)
    if kwargs["polish"] is not True:
        raise ValueError("shortest_duration needs polish=True: only the polish holds the limits")
    high = problem.duration
    while not _fits(problem, high, kwargs):
        if high >= longest:
            raise InfeasibleError(
                f"no flight up to {longest:g} s fits the maneuver to {problem.target} within the robot's limits"
            )
        high = min(2.0 * high, longest)
    low = 0.0
    while high - low > tolerance:
        middle = 0.5 * (low + high)
        if _fits(problem, middle, kwargs):
            high = middle
        else:
            low = middle
    return high
