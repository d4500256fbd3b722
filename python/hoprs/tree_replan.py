"""Closed loop in flight for a planar tree (SPEC, "Any planar tree"): :class:`TreeReplanner` is
:class:`hoprs.Replanner` for a :class:`hoprs.TreeProblem`, each tick one call into the core
(``hoprs._hoprs.TreeReplanCore``): the tree's masses and inertias fitted to the ticks (whose momentum is
conserved), the momentum estimated with that tree (``L = J(r) theta' + a(r) . u``), the rest of the flight
replanned from the measured state to the target in the time left, starting from the rates of the plan in force
(``TreeProblem.start_controls``) and warm-started from it, the servos' command led by their lag (each joint's
fitted from the ticks).

A class of its own rather than :class:`hoprs.Replanner` taking a tree: a tree's measurement is a joint per
name (``joints=``, ``joint_rates=``), its reference and command are arrays of ``k`` joints, and its plans are
:class:`hoprs.TreeResult`; the two-joint API (``psi=``, ``l=``, tuples of four) stays as it is. But
``hoprs.Replanner(problem, ...)`` with a tree's problem makes one, with the same arguments, so that one call
makes the closed loop of any robot.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import numpy as np
import numpy.typing as npt

from . import _hoprs
from .closed_loop import ClosedLoop, Tick, measured
from .config import Problem, checked_int
from .tree import PlanarTree
from .tree_planning import TreeProblem, TreeResult, plan_tree

__all__ = ["TreeReplanner"]

#: The SQP iterations of a tree's polish at most (the core's ``tree_polish::MAX_ITERATIONS``): a replan's
#: ``iterations`` bound lies within ``[1, MAX_ITERATIONS]``.
MAX_ITERATIONS = 150

Array = npt.NDArray[np.float64]


class TreeReplanner(ClosedLoop):
    """Replans a :class:`hoprs.TreeProblem`'s flight from the measured state ``rate`` times a second
    (shrinking horizon), as :class:`hoprs.Replanner` does for the two-joint robots.

    ``problem`` is the whole flight, its ``tree`` the planner's model (used for the plans and the momentum
    estimate); ``plan`` the first plan (default: ``hoprs.optimize(problem)``). ``budget`` is the time [s] a
    replan may take (default one tick; ``None``: never late, for reproducible simulations), ``hold`` the time
    left [s] below which the plan in force is held (default 5% of the flight, at least ten ticks),
    ``rk4_steps`` the replans' RK4 steps, ``tolerance`` how far outside its range a measured joint is taken as
    on it (farther: refused). ``joints`` (``"reference"`` or ``"measured"``) says where a replan starts the
    joints, ``servo_lag`` the believed first-order lag [s] that :meth:`command` leads, ``fit_lag`` whether each
    joint's lag is fitted from the ticks, ``fit_masses`` whether the links' masses and inertias are: the
    momentum is conserved, so the scales on the tree's link masses and on their inertias that keep the measured
    momentum constant over the ticks make a tree that moves as the robot does (:attr:`link_scales`), and the
    replans plan with that tree and the momentum it gives, a fixed quantity averaged over the ticks (``False``:
    the problem's tree and each tick's own estimate, which swings with the joints' rates wherever a mass is
    off). ``iterations`` bounds the SQP
    iterations of one replan (``None``: up to 150, the tree polish's own bound), the real-time iteration: a
    replan that runs out of them is put in force where it already meets the target within ``1e-6`` and every
    range, otherwise the next tick goes on from where it stopped. A replan whose warm-started polish stalls is
    retried by the continuation in the ranges from the optimum without them (each polish within
    ``iterations`` too), then, with ``search``, searched from scratch (4 swarms, one core, seed 0).

    Each :meth:`step` ``(t, joints=, theta=, joint_rates=, theta_rate=)`` is one tick (``joints`` and
    ``joint_rates`` a mapping by joint name or a sequence in ``tree.joints`` order); :meth:`reference` ``(t)``
    is the plan in force, ``(r, u)``; :meth:`command` ``(t)`` the servos' position command; :attr:`log` has a
    :class:`hoprs.Tick` per step. A setting out of range raises ``ValueError`` naming it (``TypeError`` for an
    ``iterations`` that is not an integer or a ``fit_masses`` that is not a bool)."""

    _owner = "TreeReplanner"

    def __init__(
        self,
        problem: TreeProblem | Problem[PlanarTree],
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
        fit_masses: bool = True,
        iterations: int | None = None,
        search: bool = True,
    ) -> None:
        if isinstance(problem, Problem) and isinstance(problem.robot, PlanarTree):
            problem = TreeProblem.of(problem)
        if not isinstance(problem, TreeProblem):
            raise TypeError(
                f"problem must be a hoprs.TreeProblem or a hoprs.Problem of a hoprs.PlanarTree, got "
                f"{type(problem).__name__}"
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
        self.iterations = None if iterations is None else checked_int("iterations", iterations, 1, MAX_ITERATIONS)
        if plan is None:
            plan = plan_tree(problem)
        if not isinstance(plan, TreeResult):
            raise TypeError(f"plan must be a hoprs.TreeResult, got {type(plan).__name__}")
        if plan.problem != problem:
            raise ValueError("plan must be a plan of problem (its problem differs)")
        if not isinstance(fit_masses, bool):
            raise TypeError(f"fit_masses must be a bool, got {type(fit_masses).__name__}")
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
            iterations=self.iterations,
            search=search,
            speeds=list(problem.bounds[0]),
            accelerations=list(problem.bounds[1]),
            fit_masses=fit_masses,
        )

    @property
    def first_plan(self) -> TreeResult:
        """The plan of the whole flight the replanner began with."""
        return self._first

    @property
    def plan_problem(self) -> TreeProblem:
        """The problem of the plan in force (its time 0 is flight time :attr:`plan_start`): the rest of the
        flight from the state it began at, with its momentum and the joints' rates there, on the tree it was
        planned with (``problem.tree`` with its masses and inertias as fitted by then, where ``fit_masses``)."""
        _, _, q0, u0, momentum, duration = self._core.segment(-1)
        masses, inertias = self._core.segment_links(-1)
        tree = dataclasses.replace(
            self.problem.tree,
            masses=tuple(float(m) for m in masses),
            inertias=tuple(float(i) for i in inertias),
        )
        return dataclasses.replace(
            self.problem,
            tree=tree,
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
    def servo_lags(self) -> Array:
        """The lags [s] the commands lead each joint's servo by (as fitted so far where ``fit_lag``)."""
        lags: Array = self._core.servo_lags()
        return lags

    @property
    def link_scales(self) -> Array:
        """The scales on the masses (row 0) and the inertias (row 1) of ``problem.tree``'s links as fitted so far
        where ``fit_masses``, ``(2, k + 1)``, the base first (its mass's scale 1: only ratios show in a motion,
        and a short flight shows not every one of them, but the fitted tree turns the body as the robot does);
        all 1 before the joints move."""
        scales: Array = self._core.link_scales().reshape(2, -1)
        return scales

    def reference(self, t: float) -> tuple[Array, Array]:
        """``(r, u)`` of the plan in force at flight time ``t``: every joint's position and rate, in
        ``tree.joints`` order."""
        out: tuple[Array, Array] = self._core.reference(self._time("t", t))
        return out

    def command(self, t: float) -> Array:
        """The servos' position command at flight time ``t``: the plan in force led by each servo's lag,
        ``r(t) + lag * r'(t)``, within each joint's range; without a lag the reference's ``r``."""
        out: Array = self._core.command(self._time("t", t))
        return out

    def _joints(self, name: str, value: Mapping[str, float] | Sequence[float] | Array) -> list[float]:
        names = self.problem.tree.joints
        if isinstance(value, Mapping):
            if set(value) != set(names):
                raise ValueError(f"TreeReplanner.step: {name} must give every joint of {names} once")
            return [measured("TreeReplanner", f"{name}[{j!r}]", value[j]) for j in names]
        values = list(value)
        if len(values) != len(names):
            raise ValueError(f"TreeReplanner.step: {name} must have {len(names)} values {names}, got {len(values)}")
        return [measured("TreeReplanner", f"{name}[{i}]", v) for i, v in enumerate(values)]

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
        t = self._tick_time(t)
        r = self._joints("joints", joints)
        u = self._joints("joint_rates", joint_rates)
        body, spin = measured("TreeReplanner", "theta", theta), measured("TreeReplanner", "theta_rate", theta_rate)
        observed = np.array([*r, body, *u, spin], dtype=np.float64)
        return self._record(t, (*r, body), self._core.step(t, observed))
