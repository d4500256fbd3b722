"""What every closed loop in flight shares, whatever its robot (:class:`hoprs.Replanner` for the two-joint
robots, :class:`hoprs.TreeReplanner` for a tree): the settings and their checks, the flight's clock, the
core's tick turned into a :class:`Tick` and the log of them."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from typing_extensions import Self

from .config import checked_int
from .hop import checked_nonnegative, checked_positive

#: A :class:`hoprs.Replanner`'s RK4 steps per knot interval where ``rk4_steps`` is not given: the knots are
#: uniform over the flight left, so the error of ``theta(T)`` depends on the steps per interval alone, not on
#: the flight's length (four: 2.3-2.8e-7 rad on the hops of examples/' robots with 5 intervals, 1.4e-6 at
#: most on the Sec. 5 task; ``benches/replan.py --rk4``). A tree's replanner keeps its 50 steps: a knee's or a
#: tail's swings are wider.
REPLAN_STEPS_PER_INTERVAL = 4

__all__ = ["Tick"]


@dataclass(frozen=True)
class Tick:
    """One row of :attr:`hoprs.Replanner.log`: the tick's ``time`` [s], the measured ``state`` ``(psi, l,
    theta)`` (for a :class:`hoprs.TreeReplanner`, the joints then ``theta``), the ``momentum`` estimated from
    it, the ``energy_left`` of the plan in force after the tick, the ``replan_time`` [s] spent (0 where none
    ran) and the ``status``: ``"replanned"``, ``"held: ..."`` (too close to the end), ``"kept: ..."`` (the
    replan failed or was late; the plan in force stays) or ``"refused: ..."`` (a measurement kept out of the
    plan); ``iterations`` are the replan's SQP iterations (for a :class:`hoprs.Replanner`, all of the tick's: the
    warm-started polish's, and the continuation's and the search's where they ran)."""

    time: float
    state: tuple[float, ...]
    momentum: float
    energy_left: float
    replan_time: float
    status: str
    iterations: int = 0

    @property
    def replanned(self) -> bool:
        """True where this tick's plan is in force after it."""
        return self.status == "replanned"


def measured(owner: str, name: str, value: Any) -> float:
    """A measured value as a float; ``TypeError`` naming ``owner.step``'s ``name`` for anything else."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"{owner}.step: {name} must be a float, got {type(value).__name__}")
    return float(value)


class ClosedLoop:
    """The settings, the clock and the log of a shrinking-horizon replanner of a flight of ``duration`` s on
    ``intervals`` knot intervals (see :class:`hoprs.Replanner` for what each setting does)."""

    _owner = "Replanner"

    def _settle(
        self,
        duration: float,
        intervals: int,
        *,
        rate: float,
        budget: float | None,
        hold: float | None,
        tolerance: float,
        joints: str,
        rk4_steps: int | None,
        servo_lag: float,
        fit_lag: bool,
        search: bool,
    ) -> None:
        """Checks every setting, naming it where it is out of range, and keeps it."""
        self.duration = duration
        self.rate = checked_positive("rate", rate)
        if budget is not None and budget == -1.0:
            budget = 1.0 / self.rate
        self.budget = None if budget is None else checked_positive("budget", budget)
        self.hold = max(10.0 / self.rate, 0.05 * duration) if hold is None else checked_positive("hold", hold)
        self.rk4_steps = (
            REPLAN_STEPS_PER_INTERVAL * intervals
            if rk4_steps is None
            else checked_int("rk4_steps", rk4_steps, intervals, 10_000_000)
        )
        if (
            isinstance(tolerance, bool)
            or not isinstance(tolerance, (int, float))
            or not (math.isfinite(tolerance) and tolerance >= 0)
        ):
            raise ValueError(f"tolerance must be a finite float >= 0, got {tolerance!r}")
        self.tolerance = float(tolerance)
        self.servo_lag = checked_nonnegative("servo_lag", servo_lag)
        for name, flag in (("fit_lag", fit_lag), ("search", search)):
            if not isinstance(flag, bool):
                raise TypeError(f"{name} must be a bool, got {type(flag).__name__}")
        self.fit_lag, self.search = fit_lag, search
        if joints not in ("reference", "measured"):
            raise ValueError(f'joints must be "reference" or "measured", got {joints!r}')
        self.joints = joints
        self._log: list[Tick] = []
        self._last: float | None = None

    def open_loop(self) -> Self:
        """A replanner of the same problem, settings and first plan that has not stepped: its ``reference`` and
        ``command`` are the first plan's, led by the believed lag (the open loop beside this one)."""
        # The problem, the first plan and the iterations' bound are the replanner's own (each checks its kind).
        build: Any = type(self)
        own = vars(self)
        return cast(
            Self,
            build(
                own["problem"],
                self.rate,
                plan=own["_first"],
                budget=self.budget,
                hold=self.hold,
                tolerance=self.tolerance,
                joints=self.joints,
                rk4_steps=self.rk4_steps,
                servo_lag=self.servo_lag,
                fit_lag=self.fit_lag,
                iterations=own["iterations"],
                search=self.search,
            ),
        )

    @property
    def end(self) -> float:
        """The flight's end [s]."""
        return self.duration

    @property
    def log(self) -> tuple[Tick, ...]:
        """A :class:`Tick` per step, in order."""
        return tuple(self._log)

    def _time(self, name: str, value: Any) -> float:
        t = measured(self._owner, name, value)
        slack = 1e-9 * max(1.0, self.end)
        if not (math.isfinite(t) and -slack <= t <= self.end + slack):
            raise ValueError(f"{name} must be a flight time in [0, {self.end}] s, got {t}")
        return min(max(t, 0.0), self.end)

    def _tick_time(self, value: Any) -> float:
        """The step's ``t``, checked to lie in the flight and after the last tick's."""
        t = self._time("t", value)
        if self._last is not None and t <= self._last:
            raise ValueError(f"t must increase from tick to tick: got {t} after {self._last}")
        return t

    def _record(self, t: float, state: tuple[float, ...], core: tuple[str, str, float, float, float, int]) -> Tick:
        """The core's tick ``(kind, why, momentum, energy_left, replan_time, iterations)`` at ``t`` as a
        :class:`Tick` in the log."""
        kind, why, momentum, energy_left, spent, iterations = core
        if kind == "held":
            why = f"{self.end - t:.4g} s left, below hold = {self.hold:.4g} s"
        tick = Tick(
            time=t,
            state=state,
            momentum=momentum,
            energy_left=energy_left,
            replan_time=spent,
            status=f"{kind}: {why}" if why else kind,
            iterations=iterations,
        )
        self._last = t
        self._log.append(tick)
        return tick
