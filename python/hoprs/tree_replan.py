"""Closed loop in flight for a planar tree (SPEC, "Any planar tree"): :class:`TreeReplanner` is
:class:`hoprs.Replanner` for a :class:`hoprs.TreeProblem`, each tick one call into the core
(``hoprs._hoprs.TreeReplanCore``): the momentum estimated with the planner's tree (``L = J(r) theta' + a(r) .
u``), the rest of the flight replanned from the measured state to the target in the time left, starting from
the rates of the plan in force (``TreeProblem.start_controls``) and warm-started from it, the servos'
command led by their lag (each joint's fitted from the ticks).

A class of its own rather than :class:`hoprs.Replanner` taking a tree: a tree's measurement is a joint per
name (``joints=``, ``joint_rates=``), its reference and command are arrays of ``k`` joints, and its plans are
:class:`hoprs.TreeResult`; the two-joint API (``psi=``, ``l=``, tuples of four) stays as it is.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _hoprs
from .config import checked_int
from .hop import checked_nonnegative as _nonnegative
from .hop import checked_positive as _positive
from .replan import Tick
from .tree_planning import TreeProblem, TreeResult, plan_tree

__all__ = ["TreeReplanner"]

Array = npt.NDArray[np.float64]


def _float(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"TreeReplanner.step: {name} must be a float, got {type(value).__name__}")
    return float(value)


class TreeReplanner:
    """Replans a :class:`hoprs.TreeProblem`'s flight from the measured state ``rate`` times a second
    (shrinking horizon), as :class:`hoprs.Replanner` does for the two-joint robots.

    ``problem`` is the whole flight, its ``tree`` the planner's model (used for the plans and the momentum
    estimate); ``plan`` the first plan (default: ``hoprs.optimize(problem)``). ``budget`` is the time [s] a
    replan may take (default one tick; ``None``: never late, for reproducible simulations), ``hold`` the time
    left [s] below which the plan in force is held (default 5% of the flight, at least ten ticks),
    ``rk4_steps`` the replans' RK4 steps, ``tolerance`` how far outside its range a measured joint is taken as
    on it (farther: refused). ``joints`` (``"reference"`` or ``"measured"``) says where a replan starts the
    joints, ``servo_lag`` the believed first-order lag [s] that :meth:`command` leads, ``fit_lag`` whether each
    joint's lag is fitted from the ticks, ``search`` whether a replan whose warm-started polish stalls is
    searched from scratch (4 swarms, one core, seed 0).

    Each :meth:`step` ``(t, joints=, theta=, joint_rates=, theta_rate=)`` is one tick (``joints`` and
    ``joint_rates`` a mapping by joint name or a sequence in ``tree.joints`` order); :meth:`reference` ``(t)``
    is the plan in force, ``(r, u)``; :meth:`command` ``(t)`` the servos' position command; :attr:`log` has a
    :class:`hoprs.Tick` per step. A setting out of range raises ``ValueError`` naming it."""

    def __init__(
        self,
        problem: TreeProblem,
        rate: float = 200.0,
        *,
        plan: TreeResult | None = None,
        budget: float | None = -1.0,
        hold: float | None = None,
        tolerance: float = 1e-3,
        joints: str = "reference",
        rk4_steps: int = 50,
        servo_lag: float = 0.0,
        fit_lag: bool = True,
        search: bool = True,
    ) -> None:
        if not isinstance(problem, TreeProblem):
            raise TypeError(f"problem must be a hoprs.TreeProblem, got {type(problem).__name__}")
        self.problem = problem
        self.rate = _positive("rate", rate)
        if budget is not None and budget == -1.0:
            budget = 1.0 / self.rate
        self.budget = None if budget is None else _positive("budget", budget)
        self.hold = max(10.0 / self.rate, 0.05 * problem.duration) if hold is None else _positive("hold", hold)
        self.rk4_steps = checked_int("rk4_steps", rk4_steps, problem.intervals, 10_000_000)
        self.tolerance = _nonnegative("tolerance", tolerance)
        self.servo_lag = _nonnegative("servo_lag", servo_lag)
        for name, flag in (("fit_lag", fit_lag), ("search", search)):
            if not isinstance(flag, bool):
                raise TypeError(f"{name} must be a bool, got {type(flag).__name__}")
        self.fit_lag, self.search = fit_lag, search
        if joints not in ("reference", "measured"):
            raise ValueError(f'joints must be "reference" or "measured", got {joints!r}')
        self.joints = joints
        if plan is None:
            plan = plan_tree(problem)
        if not isinstance(plan, TreeResult):
            raise TypeError(f"plan must be a hoprs.TreeResult, got {type(plan).__name__}")
        if plan.problem != problem:
            raise ValueError("plan must be a plan of problem (its problem differs)")
        self._first = plan
        start, target, ranges = problem.values
        self._core = _hoprs.TreeReplanCore(
            problem.tree,
            np.ascontiguousarray(plan.params, dtype=np.float64),
            joints=list(problem.tree.joints),
            duration=problem.duration,
            intervals=problem.intervals,
            start=list(start),
            target=list(target),
            start_controls=list(problem.rates),
            momentum=problem.momentum,
            ranges=list(ranges),
            steps=problem.rk4_steps,
            hold=self.hold,
            tolerance=self.tolerance,
            from_reference=joints == "reference",
            rk4_steps=self.rk4_steps,
            servo_lag=self.servo_lag,
            fit_lag=fit_lag,
            budget=self.budget,
            search=search,
        )
        self._log: list[Tick] = []
        self._last: float | None = None

    def open_loop(self) -> TreeReplanner:
        """A replanner of the same problem, settings and first plan that has not stepped: its
        :meth:`reference` and :meth:`command` are the first plan's, led by the believed lag."""
        return TreeReplanner(
            self.problem,
            self.rate,
            plan=self._first,
            budget=self.budget,
            hold=self.hold,
            tolerance=self.tolerance,
            joints=self.joints,
            rk4_steps=self.rk4_steps,
            servo_lag=self.servo_lag,
            fit_lag=self.fit_lag,
            search=self.search,
        )

    @property
    def end(self) -> float:
        """The flight's end [s]."""
        return self.problem.duration

    @property
    def first_plan(self) -> TreeResult:
        """The plan of the whole flight the replanner began with."""
        return self._first

    @property
    def plan_problem(self) -> TreeProblem:
        """The problem of the plan in force (its time 0 is flight time :attr:`plan_start`): the rest of the
        flight from the state it began at, with its momentum and the joints' rates there."""
        _, _, q0, u0, momentum, duration = self._core.segment(-1)
        return dataclasses.replace(
            self.problem,
            start=tuple(float(v) for v in q0),
            start_controls=tuple(float(v) for v in u0),
            momentum=float(momentum),
            duration=float(duration),
            rk4_steps=self.rk4_steps if len(self._core) > 1 else self.problem.rk4_steps,
        )

    @property
    def plan_params(self) -> Array:
        """The knot values of the plan in force."""
        params: Array = self._core.segment(-1)[1]
        return params

    @property
    def plan_start(self) -> float:
        """The flight time [s] at which the plan in force began."""
        return float(self._core.segment(-1)[0])

    @property
    def log(self) -> tuple[Tick, ...]:
        """A :class:`hoprs.Tick` per :meth:`step`, in order."""
        return tuple(self._log)

    @property
    def servo_lags(self) -> Array:
        """The lags [s] the commands lead each joint's servo by (as fitted so far where ``fit_lag``)."""
        lags: Array = self._core.servo_lags()
        return lags

    def _time(self, value: Any) -> float:
        t = _float("t", value)
        slack = 1e-9 * max(1.0, self.end)
        if not (math.isfinite(t) and -slack <= t <= self.end + slack):
            raise ValueError(f"t must be a flight time in [0, {self.end}] s, got {t}")
        return min(max(t, 0.0), self.end)

    def reference(self, t: float) -> tuple[Array, Array]:
        """``(r, u)`` of the plan in force at flight time ``t``: every joint's position and rate, in
        ``tree.joints`` order."""
        out: tuple[Array, Array] = self._core.reference(self._time(t))
        return out

    def command(self, t: float) -> Array:
        """The servos' position command at flight time ``t``: the plan in force led by each servo's lag,
        ``r(t) + lag * r'(t)``, within each joint's range; without a lag the reference's ``r``."""
        out: Array = self._core.command(self._time(t))
        return out

    def _joints(self, name: str, value: Mapping[str, float] | Sequence[float] | Array) -> list[float]:
        names = self.problem.tree.joints
        if isinstance(value, Mapping):
            if set(value) != set(names):
                raise ValueError(f"TreeReplanner.step: {name} must give every joint of {names} once")
            return [_float(f"{name}[{j!r}]", value[j]) for j in names]
        values = list(value)
        if len(values) != len(names):
            raise ValueError(f"TreeReplanner.step: {name} must have {len(names)} values {names}, got {len(values)}")
        return [_float(f"{name}[{i}]", v) for i, v in enumerate(values)]

    def step(
        self,
        t: float,
        *,
        joints: Mapping[str, float] | Sequence[float] | Array,
        theta: float,
        joint_rates: Mapping[str, float] | Sequence[float] | Array,
        theta_rate: float,
    ) -> Tick:
        """One tick at flight time ``t`` with the measured joints, ``theta`` and their rates: estimates the
        momentum and replans the rest of the flight from there (or holds, keeps or refuses, as the returned
        :class:`hoprs.Tick` says). A ``t`` outside the flight or before the last tick's raises ``ValueError``."""
        t = self._time(t)
        if self._last is not None and t <= self._last:
            raise ValueError(f"t must increase from tick to tick: got {t} after {self._last}")
        r = self._joints("joints", joints)
        u = self._joints("joint_rates", joint_rates)
        body, spin = _float("theta", theta), _float("theta_rate", theta_rate)
        self._last = t
        measured = np.array([*r, body, *u, spin], dtype=np.float64)
        kind, why, momentum, energy_left, spent, iterations = self._core.step(t, measured)
        if kind == "held":
            why = f"{self.end - t:.4g} s left, below hold = {self.hold:.4g} s"
        tick = Tick(
            time=t,
            state=(*r, body),
            momentum=momentum,
            energy_left=energy_left,
            replan_time=spent,
            status=f"{kind}: {why}" if why else kind,
            iterations=iterations,
        )
        self._log.append(tick)
        return tick
