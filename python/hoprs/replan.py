"""Closed loop in flight: a shrinking-horizon controller that replans the rest of the flight from the measured
state at every tick (model predictive control with one warm-started exact polish per tick, as acados'
real-time iteration does with one SQP step), each tick one call into the core (``hoprs._hoprs.ReplanCore``:
the momentum estimate, the shrunk problem, the polish, the servos' next command; no ``Problem`` or
``Result`` is built in Python per tick).

Each :meth:`Replanner.step` takes what the robot measures, estimates the angular momentum with the planner's
model (``L = J theta' + a psi' + b l'``, SPEC "The robot as built"; Eq. 3's ``J = I + m (l + d)^2``,
``a = m (l + d)^2``, ``b = 0``), and plans from there to the target in the time left, starting from the control
of the plan in force (``Problem.start_controls``) so that the motors go on from where they are. The polish
starts from the plan in force sampled at the new knots and runs alone, with no search: a replan that fails,
or takes longer than its budget, leaves the plan in force, and the log says so (a late plan is still the next
replan's warm start, so a large change, such as the first measured momentum, converges over a few ticks;
with ``iterations`` a replan stops after that many SQP iterations and the next tick goes on from there).
Near the end, where too little time is left to turn the body, the plan in force is held to the end.

A real servo lags its command. Told its lag (``servo_lag``, a first-order lag ``p' = (c - p) / tau`` per
joint), the replanner leads it: :meth:`Replanner.command` is ``c = r + tau r'`` of the planned motion ``r``, under
which the lagging joint follows ``r`` itself (the lag's exact inverse), so the joints land where the plan ends,
with ``r' = 0`` there (the plan's zero input), and the body turns as planned. A lag known only roughly is fitted
from the ticks (``fit_lag``): ``tau p' = c - p`` per joint and tick, by least squares with the believed lag as a
prior (the core's ``closed_loop::lag``).

A replan works until its tick's deadline (80% of ``budget``, the rest for putting its plan in force): no SQP
iteration or line-search trial of the polish begins after it, nor any iteration of the search's swarms; the
continuation in the limits that rescues a stalled polish may work four budgets longer (cut at the deadline,
none ever finished on ``examples/hopper.xml``'s 0.6 s hop, which then kept its first plan and landed 0.6 deg
off), and one that finishes late is the next tick's warm start. A polish the deadline stopped is the next
tick's warm start, as one out of iterations is (the real-time iteration); a continuation or a search stopped
is left. A replan never proves
inside a tick that the target is out of reach (``hoprs.optimize`` does, at length): one that finds nothing
keeps the plan in force and its tick says why. A tick that still ran over its budget (an SQP iteration
longer than the rest, or the process preempted) says so in its status whatever it found, and its plan is then
not put in force.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _hoprs
from .closed_loop import ClosedLoop, Tick, measured
from .config import Problem, checked_int, two_joint
from .planning import POLISHED_SWARM, optimize, warm_only
from .results import Result
from .tree import PlanarTree
from .tree_planning import TreeProblem, TreeResult
from .tree_replan import TreeReplanner

__all__ = ["Replanner", "Tick"]

Array = npt.NDArray[np.float64]


class Replanner(ClosedLoop):
    """Replans ``problem``'s flight from the measured state ``rate`` times a second (shrinking horizon).

    ``problem`` is the whole flight: its ``start`` at flight time 0, its ``duration`` the flight's end, its
    ``robot`` the planner's model (used for the plans and for the momentum estimate). ``plan`` is the first
    plan (default: ``hoprs.optimize(problem)``). ``budget`` is the time [s] a replan may take (default one
    tick, ``1 / rate``; ``None``: never late, for reproducible simulations); ``hold`` the time left [s] below
    which the plan in force is held to the end (default 5% of the flight, at least ten ticks: closer to the
    end a small correction of the attitude asks for fast joints, which the servos' lag then spoils; on
    ``examples/heavy_thigh.xml`` behind a 10 ms lag, replanning down to 50 ms left ends the joints 1e-2 off
    their targets, down to 250 ms left 7e-4). ``rk4_steps`` are the replans' fixed RK4 steps (default four
    per knot interval, 20 for the default 5: `theta(T)` within 2.3-2.8e-7 rad of a 2,000-step flight on the
    hops of ``examples/``'s robots, of any length, and within 1.4e-6 on the Sec. 5 task's wider swings,
    ``python benches/replan.py --rk4``; 70-400 times below a sensor's noise of 1e-4, for 0.4 of the flights'
    work of 50 steps). Measured joint positions within
    ``tolerance`` of a hip or leg limit are taken as on it; farther outside they are refused.

    ``joints`` says where a replan starts the hip and the leg. ``"reference"`` (the default): where the plan in
    force has them, so the servos' reference stays continuous and tracking them stays the servos' job; the
    body's ``theta`` and the momentum are measured, so the attitude is still corrected from what the robot
    does. ``"measured"``: at the measured ``psi``, ``l``; each replan then absorbs the servos' lag (behind a
    first-order lag of 10 ms on ``examples/heavy_thigh.xml`` the joints end 3e-2 off their targets) and the
    sensors' noise into the reference.

    ``servo_lag`` is the time constant [s] of the servos' first-order lag, as far as it is known (0: servos that
    follow their command at once): :meth:`command` leads the servos by it. With ``fit_lag`` (the default) each
    joint's lag is fitted to the ticks' measurements from there on (:attr:`servo_lags`), so that a lag known
    within some error still lands the joints. ``iterations`` bounds the SQP iterations of one replan (``None``:
    up to 100, the polish's own bound); a replan that runs out of them is kept out of force and the next tick
    goes on from where it stopped, as a real-time iteration does. With ``search`` (the default) a replan whose
    warm-started polish stalls (the measured state has left the basin of the plan in force, as a takeoff rate
    the plan was not told of can make it) and whose continuation in the limits stalls too is searched from
    scratch by :func:`hoprs.optimize`'s swarms and polishes, on one core with seed 0, but without its proof
    that no motion exists: with ``budget=None`` to its end; under a budget its swarms stop at the tick's
    deadline, and a search so stopped is left (the plan in force stays).

    Each :meth:`step` ``(t, psi=, l=, theta=, psi_rate=, l_rate=, theta_rate=)`` is one tick;
    :meth:`reference` ``(t)`` is the plan in force at any ``t``, ``(psi, l, u1, u2)``; :meth:`command` ``(t)``
    the servos' position command ``(psi, l)`` between ticks; :attr:`log` has a :class:`Tick` per step.

    A ``rate``, ``budget``, ``hold``, ``tolerance``, ``joints``, ``rk4_steps``, ``servo_lag`` or
    ``iterations`` out of range raises ``ValueError`` naming it (``TypeError`` for a ``fit_lag`` or ``search``
    that is not a bool).

    A planar tree's problem (a :class:`hoprs.TreeProblem`, or a :class:`Problem` whose robot is a
    :class:`hoprs.PlanarTree`) makes a :class:`hoprs.TreeReplanner` with the same arguments instead (``plan``
    then a :class:`hoprs.TreeResult`, ``iterations`` up to 150, and ``fit_masses``, the tree's setting, True
    where not given): ``hoprs.Replanner(problem, ...)`` is a closed loop for any robot, and
    :func:`hoprs.mujoco.fly` flies either. A ``fit_masses`` given for a two-joint robot raises ``TypeError``
    (its replanner fits no masses)."""

    def __new__(cls, problem: Any = None, *args: Any, **settings: Any) -> Any:
        # A tree's measurement, reference and plans have k joints (TreeReplanner's docstring says why it is a
        # class of its own); returning one here, not an instance of cls, skips Replanner.__init__.
        tree = isinstance(problem, TreeProblem) or (
            isinstance(problem, Problem) and isinstance(problem.robot, PlanarTree)
        )
        if tree:
            return TreeReplanner(problem, *args, **settings)
        return super().__new__(cls)

    def __init__(
        self,
        problem: Problem | Problem[PlanarTree] | TreeProblem,
        rate: float = 200.0,
        *,
        plan: Result | TreeResult | None = None,
        budget: float | None = -1.0,
        hold: float | None = None,
        tolerance: float = 1e-3,
        joints: str = "reference",
        rk4_steps: int | None = None,
        servo_lag: float = 0.0,
        fit_lag: bool = True,
        iterations: int | None = None,
        search: bool = True,
        fit_masses: bool | None = None,
    ) -> None:
        problem = two_joint(problem)
        if fit_masses is not None:
            raise TypeError(
                "fit_masses is a planar tree's setting (hoprs.TreeReplanner fits its links' masses to the ticks); "
                "a hoprs.Robot's replanner fits none: leave it out"
            )
        if problem.basis != "spline":
            raise ValueError(
                f'problem.basis must be "spline" to replan (a replan starts from the current control), '
                f"got {problem.basis!r}"
            )
        self.problem = problem
        self._settle(
            problem.duration,
            problem.intervals,
            rate=rate,
            budget=budget,
            hold=hold,
            tolerance=tolerance,
            joints=joints,
            rk4_steps=rk4_steps,
            servo_lag=servo_lag,
            fit_lag=fit_lag,
            search=search,
        )
        self.iterations = None if iterations is None else checked_int("iterations", iterations, 1, 100)
        if plan is None:
            plan = optimize(problem)
        if not isinstance(plan, Result):
            raise TypeError(f"plan must be a hoprs.Result, got {type(plan).__name__}")
        if plan.problem != problem:
            raise ValueError("plan must be a plan of problem (its problem differs)")
        if not plan.ok:
            raise ValueError(f"plan must be a good plan of problem: {plan.status_line}")
        self._first = plan
        self._core = _hoprs.ReplanCore(
            problem,
            np.ascontiguousarray(plan.params, dtype=np.float64),
            hold=self.hold,
            tolerance=self.tolerance,
            from_reference=joints == "reference",
            rk4_steps=self.rk4_steps,
            servo_lag=self.servo_lag,
            fit_lag=fit_lag,
            budget=self.budget,
            iterations=100 if self.iterations is None else self.iterations,
            swarm=POLISHED_SWARM if search else None,
        )
        self._plans: dict[int, Result] = {0: plan}

    @property
    def plan(self) -> Result:
        """The plan in force (its problem's time 0 is flight time :attr:`plan_start`), rebuilt from the core's
        knot values by a polish that starts at its optimum (a replan's robot carries the servos' command lead it
        held, ``Limits.command_lead``)."""
        index = len(self._core) - 1
        if index not in self._plans:
            _, params, q0, u0, momentum, duration = self._core.segment(index)
            robot = self.problem.two_joint_robot
            limits = dataclasses.replace(robot.limits, command_lead=self._core.command_lead(index))
            problem = dataclasses.replace(
                self.problem,
                robot=dataclasses.replace(robot, momentum=momentum, limits=limits),
                duration=duration,
                start=q0,
                start_controls=u0,
                rk4_steps=self.rk4_steps,
                rk4_tolerance=None,
            )
            rebuilt = warm_only(problem, POLISHED_SWARM, params, seed=0, samples=2)
            if rebuilt is None:
                raise RuntimeError("internal error in hoprs: a plan in force no longer polishes at its optimum")
            self._plans[index] = rebuilt
        return self._plans[index]

    @property
    def plan_start(self) -> float:
        """The flight time [s] at which the plan in force began."""
        return float(self._core.segment(-1)[0])

    @property
    def first_plan(self) -> Result:
        """The plan of the whole flight the replanner began with."""
        return self._first

    def reference(self, t: float) -> tuple[float, float, float, float]:
        """``(psi, l, u1, u2)`` of the plan in force at flight time ``t`` (the plan that began last at or
        before ``t``): the servos' reference between ticks."""
        out: tuple[float, float, float, float] = self._core.reference(self._time("t", t))
        return out

    def command(self, t: float) -> tuple[float, float]:
        """The servos' position command ``(psi, l)`` at flight time ``t``: the plan in force led by the
        servos' lag, ``r(t) + servo_lag * r'(t)``, under which a servo of that first-order lag follows
        :meth:`reference` itself, within the robot's hip and leg limits (a first-order lag's output is a
        running average of its input, so a command within a joint's range keeps the joint within it;
        :attr:`servo_lags` are the lags fitted so far). Every replan keeps this command within the ranges
        itself (its robot's ``Limits.command_lead`` is the lags), and so does the first plan, led before the
        flight, so that the servos follow the plan to the end; the clamp acts only on a plan in force without
        the lead (a first plan no led motion was found for, or a replan that went without it), on a joint whose
        target is on a bound (which a servo with its command in range reaches only as ``t -> infinity``) and on
        a lag fitted since the plan in force began. Without a lag it is the reference's ``(psi, l)``."""
        out: tuple[float, float] = self._core.command(self._time("t", t))
        return out

    @property
    def servo_lags(self) -> tuple[float, float]:
        """The lags [s] the commands lead the hip's and the leg's servos by: ``servo_lag`` as fitted to the
        ticks so far, or as given where ``fit_lag`` is False."""
        out: tuple[float, float] = self._core.servo_lags()
        return out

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
        t = self._tick_time(t)
        state = tuple(measured("Replanner", name, v) for name, v in (("psi", psi), ("l", l), ("theta", theta)))
        rates = tuple(
            measured("Replanner", name, v)
            for name, v in (("psi_rate", psi_rate), ("l_rate", l_rate), ("theta_rate", theta_rate))
        )
        return self._record(t, state, self._core.step(t, *state, *rates))
