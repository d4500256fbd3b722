"""The shortest flight in which a maneuver fits the robot's limits (the flight's time from the hop is in
:mod:`hoprs.hop`)."""

from __future__ import annotations

import dataclasses
from typing import Any

from ._hoprs import InfeasibleError
from .config import Problem, two_joint
from .hop import checked_positive
from .planning import optimize

__all__ = ["shortest_duration"]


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
    two_joint(problem)
    tolerance = checked_positive("tolerance", tolerance)
    longest = checked_positive("longest", longest)
    limits = problem.two_joint_robot.limits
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
