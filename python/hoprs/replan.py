"""Closed loop in flight: a shrinking-horizon controller that replans the rest of the flight from the measured
state at every tick (model predictive control with one warm-started exact polish per tick, as acados'
real-time iteration does with one SQP step).

Each :meth:`Replanner.step` takes what the robot measures, estimates the angular momentum with the planner's
model (``L = J theta' + a psi' + b l'``, SPEC "The robot as built"; Eq. 3's ``J = I + m (l + d)^2``,
``a = m (l + d)^2``, ``b = 0``), and plans from there to the target in the time left, starting from the control
of the plan in force (``Problem.start_controls``) so that the motors go on from where they are. The polish
starts from the plan in force sampled at the new knots and runs alone, with no search: a replan that fails,
or takes longer than its tick, leaves the plan in force, and the log says so (a late plan is still the next
replan's warm start, so a large change, such as the first measured momentum, converges over a few ticks).
Near the end, where too little time is left to turn the body, the plan in force is held to the end.

A real servo lags its command. Told its lag (``servo_lag``, a first-order lag ``p' = (c - p) / tau`` per
joint), the replanner leads it: :meth:`Replanner.command` is ``c = r + tau r'`` of the planned motion ``r``, under
which the lagging joint follows ``r`` itself (the lag's exact inverse), so the joints land where the plan ends,
with ``r' = 0`` there (the plan's zero input), and the body turns as planned. A lag believed ``tau_b`` where it is
``tau`` leaves the joint ``e' = ((tau_b - tau) r' - e) / tau`` off the plan: an error that follows the joints'
rate and dies out as it does at the end.

A replan is not interrupted: lateness is found when the polish returns (its SQP iterations are bounded), so a
replan can overrun its tick by the polish's own time; its plan is then not put in force.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _hoprs
from .config import Problem, checked_int
from .hop import checked_nonnegative as _nonnegative
from .hop import checked_positive as _positive
from .planning import POLISHED_SWARM, optimize, warm_only
from .results import Result
from .servo import LagFit

__all__ = ["Replanner", "Tick"]

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Tick:
    """One row of :attr:`Replanner.log`: the tick's ``time`` [s], the measured ``state`` ``(psi, l, theta)``,
    the ``momentum`` estimated from it, the ``energy_left`` of the plan in force after the tick, the
    ``replan_time`` [s] spent (0 where none ran) and the ``status``: ``"replanned"``, ``"held: ..."`` (too
    close to the end), ``"kept: ..."`` (the replan failed or was late; the plan in force stays) or
    ``"refused: ..."`` (a measurement kept out of the plan)."""

    time: float
    state: tuple[float, float, float]
    momentum: float
    energy_left: float
    replan_time: float
    status: str

    @property
    def replanned(self) -> bool:
        """True where this tick's plan is in force after it."""
        return self.status == "replanned"


@dataclass(frozen=True)
class _Segment:
    """A plan in force from ``start`` [s, flight time] on: its knots in flight time, pieces and start."""

    start: float
    knots: Array
    pieces: Array
    origin: Array
    plan: Result


def _segment(start: float, plan: Result) -> _Segment:
    knots = np.asarray(plan.knots, dtype=np.float64) + start
    pieces = np.asarray(plan.u_pieces, dtype=np.float64)
    widths = np.diff(knots)
    a, b, c, d = (pieces[..., i] for i in range(4))
    integrals = a * widths + b * widths**2 / 2 + c * widths**3 / 3 + d * widths**4 / 4
    origin = np.zeros((2, len(widths) + 1))
    origin[:, 0] = plan.problem.start[:2]
    origin[:, 1:] = origin[:, :1] + np.cumsum(integrals, axis=1)
    return _Segment(start=start, knots=knots, pieces=pieces, origin=origin, plan=plan)


def _evaluate(segment: _Segment, t: float) -> tuple[float, float, float, float]:
    """``psi, l, u1, u2`` of ``segment``'s plan at flight time ``t``, exactly from its cubic pieces."""
    knots = segment.knots
    i = min(max(int(np.searchsorted(knots, t, side="right")) - 1, 0), len(knots) - 2)
    s = t - knots[i]
    a, b, c, d = segment.pieces[:, i, 0], segment.pieces[:, i, 1], segment.pieces[:, i, 2], segment.pieces[:, i, 3]
    u = a + s * (b + s * (c + s * d))
    q = segment.origin[:, i] + s * (a + s * (b / 2 + s * (c / 3 + s * d / 4)))
    return float(q[0]), float(q[1]), float(u[0]), float(u[1])


def _within(value: float, bounds: tuple[float, float] | None) -> float:
    return value if bounds is None else min(max(value, bounds[0]), bounds[1])


def _measured(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"Replanner.step: {name} must be a float, got {type(value).__name__}")
    return float(value)


class Replanner:
    """Replans ``problem``'s flight from the measured state ``rate`` times a second (shrinking horizon).

    ``problem`` is the whole flight: its ``start`` at flight time 0, its ``duration`` the flight's end, its
    ``robot`` the planner's model (used for the plans and for the momentum estimate). ``plan`` is the first
    plan (default: ``hoprs.optimize(problem)``). ``budget`` is the time [s] a replan may take (default one
    tick, ``1 / rate``; ``None``: never late, for reproducible simulations); ``hold`` the time left [s] below
    which the plan in force is held to the end (default 5% of the flight, at least ten ticks: closer to the
    end a small correction of the attitude asks for fast joints, which the servos' lag then spoils; on
    ``examples/heavy_thigh.xml`` behind a 10 ms lag, replanning down to 50 ms left ends the joints 1e-2 off
    their targets, down to 250 ms left 7e-4). ``rk4_steps`` are the replans' fixed RK4 steps (50: an error
    near 1e-8 rad, SPEC "Structure worth exploiting", far below any sensor's noise, at a quarter of the
    time of 200). Measured joint positions within
    ``tolerance`` of a hip or leg limit are taken as on it; farther outside they are refused.

    ``joints`` says where a replan starts the hip and the leg. ``"reference"`` (the default): where the plan in
    force has them, so the servos' reference stays continuous and tracking them stays the servos' job; the
    body's ``theta`` and the momentum are measured, so the attitude is still corrected from what the robot
    does. ``"measured"``: at the measured ``psi``, ``l``; each replan then absorbs the servos' lag (behind a
    first-order lag of 10 ms on ``examples/heavy_thigh.xml`` the joints end 3e-2 off their targets) and the
    sensors' noise into the reference.

    ``servo_lag`` is the time constant [s] of the servos' first-order lag, as far as it is known (0: servos that
    follow their command at once): :meth:`command` leads the servos by it. With ``fit_lag`` (the default) each
    joint's lag is fitted to the ticks' measurements from there on (:class:`hoprs.servo.LagFit`;
    :attr:`servo_lags`), so that a lag known within some error still lands the joints.

    Each :meth:`step` ``(t, psi=, l=, theta=, psi_rate=, l_rate=, theta_rate=)`` is one tick;
    :meth:`reference` ``(t)`` is the plan in force at any ``t``, ``(psi, l, u1, u2)``; :meth:`command` ``(t)``
    the servos' position command ``(psi, l)`` between ticks; :attr:`log` has a :class:`Tick` per step.

    A ``rate``, ``budget``, ``hold``, ``tolerance``, ``joints``, ``rk4_steps`` or ``servo_lag`` out of range
    raises ``ValueError`` naming it."""

    def __init__(
        self,
        problem: Problem,
        rate: float = 200.0,
        *,
        plan: Result | None = None,
        budget: float | None = -1.0,
        hold: float | None = None,
        tolerance: float = 1e-3,
        joints: str = "reference",
        rk4_steps: int = 50,
        servo_lag: float = 0.0,
        fit_lag: bool = True,
    ) -> None:
        if not isinstance(problem, Problem):
            raise TypeError(f"problem must be a hoprs.Problem, got {type(problem).__name__}")
        if problem.basis != "spline":
            raise ValueError(
                f'problem.basis must be "spline" to replan (a replan starts from the current control), '
                f"got {problem.basis!r}"
            )
        self.problem = problem
        self.rate = _positive("rate", rate)
        if budget is not None and budget == -1.0:
            budget = 1.0 / self.rate
        self.budget = None if budget is None else _positive("budget", budget)
        self.hold = max(10.0 / self.rate, 0.05 * problem.duration) if hold is None else _positive("hold", hold)
        self.rk4_steps = checked_int("rk4_steps", rk4_steps, problem.intervals, 10_000_000)
        if (
            isinstance(tolerance, bool)
            or not isinstance(tolerance, (int, float))
            or not (math.isfinite(tolerance) and tolerance >= 0)
        ):
            raise ValueError(f"tolerance must be a finite float >= 0, got {tolerance!r}")
        self.tolerance = float(tolerance)
        self.servo_lag = _nonnegative("servo_lag", servo_lag)
        if not isinstance(fit_lag, bool):
            raise TypeError(f"fit_lag must be a bool, got {type(fit_lag).__name__}")
        self.fit_lag = fit_lag
        self._lags = LagFit(self.servo_lag)
        if joints not in ("reference", "measured"):
            raise ValueError(f'joints must be "reference" or "measured", got {joints!r}')
        self.joints = joints
        if plan is None:
            plan = optimize(problem)
        if not isinstance(plan, Result):
            raise TypeError(f"plan must be a hoprs.Result, got {type(plan).__name__}")
        if plan.problem != problem:
            raise ValueError("plan must be a plan of problem (its problem differs)")
        if not plan.ok:
            raise ValueError(f"plan must be a good plan of problem: {plan.status_line}")
        self._segments = [_segment(0.0, plan)]
        self._log: list[Tick] = []
        self._last: float | None = None
        self._late: _Segment | None = None

    @property
    def end(self) -> float:
        """The flight's end [s]."""
        return self.problem.duration

    @property
    def plan(self) -> Result:
        """The plan in force (its problem's time 0 is flight time :attr:`plan_start`)."""
        return self._segments[-1].plan

    @property
    def plan_start(self) -> float:
        """The flight time [s] at which the plan in force began."""
        return self._segments[-1].start

    @property
    def first_plan(self) -> Result:
        """The plan of the whole flight the replanner began with."""
        return self._segments[0].plan

    @property
    def log(self) -> tuple[Tick, ...]:
        """A :class:`Tick` per :meth:`step`, in order."""
        return tuple(self._log)

    def _time(self, name: str, value: Any) -> float:
        t = _measured(name, value)
        slack = 1e-9 * max(1.0, self.end)
        if not (math.isfinite(t) and -slack <= t <= self.end + slack):
            raise ValueError(f"{name} must be a flight time in [0, {self.end}] s, got {t}")
        return min(max(t, 0.0), self.end)

    def reference(self, t: float) -> tuple[float, float, float, float]:
        """``(psi, l, u1, u2)`` of the plan in force at flight time ``t`` (the plan that began last at or
        before ``t``): the servos' reference between ticks."""
        t = self._time("t", t)
        for segment in reversed(self._segments):
            if segment.start <= t:
                return _evaluate(segment, t)
        return _evaluate(self._segments[0], t)

    def command(self, t: float) -> tuple[float, float]:
        """The servos' position command ``(psi, l)`` at flight time ``t``: the plan in force led by the
        servos' lag, ``r(t) + servo_lag * r'(t)``, under which a servo of that first-order lag follows
        :meth:`reference` itself, within the robot's hip and leg limits (:attr:`servo_lags` are the lags
        fitted so far). Without a lag it is the reference's ``(psi, l)``."""
        psi, leg, u1, u2 = self.reference(t)
        if self.servo_lag == 0.0:
            return psi, leg
        lags = self.servo_lags
        limits = self.problem.robot.limits
        # A first-order lag's output is a running average of its input: a command within the joint's range
        # keeps the joint within it, where the lead alone would overshoot a range the plan touches.
        return _within(psi + lags[0] * u1, limits.hip), _within(leg + lags[1] * u2, limits.leg)

    @property
    def servo_lags(self) -> tuple[float, float]:
        """The lags [s] the commands lead the hip's and the leg's servos by: ``servo_lag`` as fitted to the
        ticks so far (:class:`hoprs.servo.LagFit`), or as given where ``fit_lag`` is False."""
        if not self.fit_lag:
            return self.servo_lag, self.servo_lag
        hip, leg = self._lags.lags
        return float(hip), float(leg)

    def _refusal(self, psi: float, leg: float, values: dict[str, float]) -> tuple[str | None, float, float]:
        """Why the measurement cannot be planned from (``None`` where it can), and ``psi``, ``l`` moved onto a
        limit they are within ``tolerance`` of."""
        for name, v in values.items():
            if not math.isfinite(v):
                return f"{name} = {v} is not finite", psi, leg
        limits = self.problem.robot.limits
        out = []
        for name, value, bounds, unit in (("psi", psi, limits.hip, "rad"), ("l", leg, limits.leg, "m")):
            if bounds is not None:
                low, high = bounds
                if not low - self.tolerance <= value <= high + self.tolerance:
                    return f"{name} = {value} {unit} is outside Robot.limits ({low}, {high})", psi, leg
                value = min(max(value, low), high)
            out.append(value)
        return None, out[0], out[1]

    def step(
        self,
        t: float,
        *,
        psi: float,
        l: float,  # noqa: E741 (the paper's name of the leg's extension)
        theta: float,
        psi_rate: float,
        l_rate: float,
        theta_rate: float,
    ) -> Tick:
        """One tick at flight time ``t`` with the measured state and rates: estimates the momentum and replans
        the rest of the flight from there (or holds, keeps or refuses, as the returned :class:`Tick` says).
        A ``t`` outside the flight or before the last tick's raises ``ValueError``."""
        t = self._time("t", t)
        if self._last is not None and t <= self._last:
            raise ValueError(f"t must increase from tick to tick: got {t} after {self._last}")
        since = t - (self._last or 0.0)
        self._last = t
        values = {
            "psi": _measured("psi", psi),
            "l": _measured("l", l),
            "theta": _measured("theta", theta),
            "psi_rate": _measured("psi_rate", psi_rate),
            "l_rate": _measured("l_rate", l_rate),
            "theta_rate": _measured("theta_rate", theta_rate),
        }
        state = (values["psi"], values["l"], values["theta"])
        if self.fit_lag and self.servo_lag > 0 and all(math.isfinite(v) for v in values.values()):
            self._lags.add(
                since,
                np.array(self.command(t)),
                np.array([values["psi"], values["l"]]),
                np.array([values["psi_rate"], values["l_rate"]]),
            )
        why, psi_c, l_c = self._refusal(values["psi"], values["l"], values)
        robot = self.problem.robot
        momentum = j = a = b = math.nan
        if why is None:
            j, a, b = _hoprs.momentum_coefficients(robot, psi_c, l_c)
            momentum = j * values["theta_rate"] + a * values["psi_rate"] + b * values["l_rate"]
        left = self.end - t
        if why is not None:
            return self._record(t, state, momentum, 0.0, f"refused: {why}")
        if left < self.hold:
            return self._record(t, state, momentum, 0.0, f"held: {left:.4g} s left, below hold = {self.hold:.4g} s")
        psi_ref, l_ref, u1, u2 = self.reference(t)
        theta_c = values["theta"]
        if self.joints == "reference":
            # The body where it will be once the servos have caught up with the reference: at a constant
            # momentum, moving the joints by (dpsi, dl) turns it by -(a dpsi + b dl) / J, to first order.
            theta_c -= (a * (psi_ref - psi_c) + b * (l_ref - l_c)) / j
            psi_c, l_c = psi_ref, l_ref
        began = time.perf_counter()
        status = "replanned"
        plan: Result | None = None
        try:
            problem = dataclasses.replace(
                self.problem,
                robot=dataclasses.replace(robot, momentum=momentum),
                duration=left,
                start=(psi_c, l_c, theta_c),
                start_controls=(u1, u2),
                rk4_steps=self.rk4_steps,
                rk4_tolerance=None,
            )
            plan = warm_only(problem, POLISHED_SWARM, self._initial(t, left), seed=0, samples=2)
            if plan is None:
                status = "kept: the replan did not converge"
            elif not plan.ok:
                status = f"kept: the replan is not good ({plan.status_line})"
                plan = None
        except ValueError as e:
            status = f"kept: the replan was refused ({e})"
        spent = time.perf_counter() - began
        if plan is not None and self.budget is not None and spent > self.budget:
            status = f"kept: the replan took {spent * 1e3:.3f} ms, over the budget of {self.budget * 1e3:.3f} ms"
            # Too late to be in force, but the best guess there is: the next replan starts from it.
            self._late = _segment(t, plan)
            plan = None
        if plan is not None:
            self._segments.append(_segment(t, plan))
            self._late = None
        return self._record(t, state, momentum, spent, status)

    def _initial(self, t: float, left: float) -> Array:
        """The warm start: the controls at the new plan's interior knots of the plan in force, or of a later
        plan that came too late to be put in force."""
        n = self.problem.intervals
        times = t + left * np.arange(1, n) / n
        late = self._late
        if late is not None:
            values = np.array([_evaluate(late, float(s))[2:] for s in times])
        else:
            values = np.array([self.reference(float(s))[2:] for s in times])
        out: Array = np.concatenate([values[:, 0], values[:, 1]])
        return out

    def _energy_left(self, t: float) -> float:
        segment = self._segments[-1]
        if segment.start == t:
            return float(segment.plan.energy)
        # The plan in force from t on: the integral of |u|^2 over its rest, by Gauss-Legendre on each piece.
        nodes, weights = np.polynomial.legendre.leggauss(4)
        total = 0.0
        knots = segment.knots
        for i in range(len(knots) - 1):
            lo, hi = max(knots[i], t), knots[i + 1]
            if hi <= lo:
                continue
            s = (lo - knots[i]) + (hi - lo) * (nodes + 1) / 2
            p = segment.pieces[:, i, :]
            u = p[:, :1] + s * (p[:, 1:2] + s * (p[:, 2:3] + s * p[:, 3:4]))
            total += float(((u**2).sum(axis=0) * weights).sum() * (hi - lo) / 2)
        return total

    def _record(self, t: float, state: tuple[float, float, float], momentum: float, spent: float, status: str) -> Tick:
        tick = Tick(
            time=t,
            state=state,
            momentum=momentum,
            energy_left=self._energy_left(t),
            replan_time=spent,
            status=status,
        )
        self._log.append(tick)
        return tick
