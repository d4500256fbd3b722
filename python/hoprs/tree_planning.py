"""Planning a planar tree's motion (SPEC, "Any planar tree"): :class:`TreeProblem` names the target of every
joint and of ``theta``, and :func:`hoprs.optimize` plans it into a :class:`TreeResult`: the exact constrained
optimum ``min sum_j integral u_j^2 dt`` subject to every joint's end, ``theta(T) = theta_f`` and every joint's
range, speed and acceleration bound at every instant, found by independent particle swarms over the knot values
that meet the joints' ends, each best polished by SQP."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Union, cast

import numpy as np
import numpy.typing as npt

from . import _hoprs, joints, storage
from .config import Problem, checked_int
from .joints import State
from .tree import Array, PlanarTree, TreeMotion

__all__ = ["TreeProblem", "TreeResult", "plan_tree", "warm_only"]

#: The joints' ranges: ``"tree"`` (the tree's own, from the MJCF ``range``), ``None`` (no range),
#: ``{joint: (low, high) or None}`` (a joint left out has none), or one ``(low, high)`` or ``None`` per joint in
#: ``tree.joints`` order (as :attr:`TreeProblem.values` gives them).
Ranges = Union[  # noqa: UP007
    str,
    None,
    Mapping[str, Union[tuple[float, float], None]],  # noqa: UP007
    Sequence[Union[tuple[float, float], None]],  # noqa: UP007
]
#: The joints' speed (or acceleration) bounds: ``None`` (none), ``{joint: bound or None}`` (a joint left out has
#: none), or one bound or ``None`` per joint in ``tree.joints`` order; each bound ``> 0`` (rad/s or m/s, rad/s^2
#: or m/s^2), held as ``|u_j(t)| <= bound`` (``|du_j/dt| <= bound``) at every instant.
Bounds = Union[None, Mapping[str, Union[float, None]], Sequence[Union[float, None]]]  # noqa: UP007


_number = joints.finite


def _state(tree: PlanarTree, name: str, value: State) -> tuple[float, ...]:
    """``value`` as ``k + 1`` floats: the joints in ``tree.joints`` order, then ``theta``."""
    return joints.state(f"TreeProblem.{name}", tree.joints, value)


def _rates(tree: PlanarTree, value: Mapping[str, float] | Sequence[float] | None) -> tuple[float, ...]:
    """``start_controls`` as ``k`` floats in ``tree.joints`` order (zeros where ``None``)."""
    return joints.rates("TreeProblem.start_controls", tree.joints, value)


def _span(where: str, span: Any) -> tuple[float, float]:
    if isinstance(span, (str, bytes)) or not isinstance(span, Sequence | np.ndarray) or len(span) != 2:
        raise TypeError(f"{where} must be (low, high) or None, got {span!r}")
    low, high = (_number(where, v) for v in span)
    if not low < high:
        raise ValueError(f"{where} must have low < high, got ({low}, {high})")
    return (low, high)


def _ranges(tree: PlanarTree, value: Ranges) -> tuple[tuple[float, float] | None, ...]:
    if value == "tree":
        return tree.ranges or (None,) * len(tree.joints)
    if value is None:
        return (None,) * len(tree.joints)
    allowed = '"tree", None, a mapping by joint or one entry per joint'
    return joints.per_joint("TreeProblem.ranges", tree.joints, value, _span, allowed)


def _bounds(tree: PlanarTree, name: str, value: Bounds) -> tuple[float | None, ...]:
    """A speed or acceleration field as one bound or ``None`` per joint, in ``tree.joints`` order."""
    if value is None:
        return (None,) * len(tree.joints)
    allowed = "None, a mapping by joint or one bound per joint"
    return joints.per_joint(f"TreeProblem.{name}", tree.joints, value, joints.positive, allowed)


@storage.savable
@dataclass(frozen=True)
class TreeProblem:
    """A tree's motion to plan: from ``start`` to ``target`` (each ``{joint: value, ..., "theta": value}`` or
    the values in ``tree.joints`` order then ``theta``; rad for hinges and ``theta``, m for slides; ``start``
    all zeros by default) in ``duration`` s, with angular momentum ``momentum`` [kg m^2/s] about the centre of
    mass, each joint's rate a natural cubic spline through ``intervals + 1`` equally spaced knots, zero at both
    ends (``intervals`` >= 3: with two, each joint's one knot value is fixed by its end), the flight integrated
    by ``rk4_steps`` RK4 steps. ``start_controls`` (``{joint: rate}`` or one rate per joint in ``tree.joints``
    order; zeros by default) are the joints' rates at ``t = 0``, each spline's first knot value, for a motion
    planned from mid-flight (the energy then gains a linear and a constant term). ``ranges``: each joint's
    position range held at every instant: ``"tree"`` (the tree's own, read from the MJCF ``range``), ``None``,
    ``{joint: (low, high)}`` or one ``(low, high)`` or ``None`` per joint in order. A start or target outside
    its range raises :class:`hoprs.InfeasibleError` when planned. ``speed`` and ``acceleration`` bound each
    joint's rate ``|u_j(t)| <= speed[j]`` and its slope ``|du_j/dt| <= acceleration[j]`` at every instant
    (``None``, ``{joint: bound}`` or one bound or ``None`` per joint in order; rad/s, rad/s^2 for hinges, m/s,
    m/s^2 for slides); a start rate beyond its speed bound, or a joint no motion within its bounds brings to its
    target, raises :class:`hoprs.InfeasibleError` when planned."""

    tree: PlanarTree
    target: State
    start: State | None = None
    duration: float = 0.5
    intervals: int = 5
    momentum: float = 0.0
    ranges: Ranges = "tree"
    rk4_steps: int = 200
    start_controls: Mapping[str, float] | Sequence[float] | None = None
    speed: Bounds = None
    acceleration: Bounds = None

    def __post_init__(self) -> None:
        if not isinstance(self.tree, PlanarTree):
            raise TypeError(f"TreeProblem.tree must be a hoprs.PlanarTree, got {type(self.tree).__name__}")
        k = len(self.tree.joints)
        object.__setattr__(self, "target", _state(self.tree, "target", self.target))
        begin = (0.0,) * (k + 1) if self.start is None else _state(self.tree, "start", self.start)
        object.__setattr__(self, "start", begin)
        duration = _number("TreeProblem.duration", self.duration)
        if duration <= 0:
            raise ValueError(f"TreeProblem.duration must be > 0 s, got {duration}")
        object.__setattr__(self, "duration", duration)
        object.__setattr__(self, "intervals", checked_int("TreeProblem.intervals", self.intervals, 3, 1000))
        object.__setattr__(self, "momentum", _number("TreeProblem.momentum", self.momentum))
        object.__setattr__(self, "ranges", _ranges(self.tree, self.ranges))
        object.__setattr__(self, "rk4_steps", checked_int("TreeProblem.rk4_steps", self.rk4_steps, 1, 10_000_000))
        object.__setattr__(self, "start_controls", _rates(self.tree, self.start_controls))
        object.__setattr__(self, "speed", _bounds(self.tree, "speed", self.speed))
        object.__setattr__(self, "acceleration", _bounds(self.tree, "acceleration", self.acceleration))

    @classmethod
    def of(cls, problem: Problem[PlanarTree]) -> TreeProblem:
        """The tree's problem of a :class:`hoprs.Problem` whose robot is a :class:`hoprs.PlanarTree`: its fields,
        the tree's ranges, speed and acceleration bounds and momentum (``tree.ranges``, ``tree.speeds``,
        ``tree.accelerations``, ``tree.momentum``)."""
        if not isinstance(problem, Problem) or not isinstance(problem.robot, PlanarTree):
            raise TypeError(f"problem must be a hoprs.Problem of a hoprs.PlanarTree, got {problem!r:.80}")
        return cls(
            tree=problem.robot,
            target=problem.target,
            start=problem.start,
            duration=problem.duration,
            intervals=problem.intervals,
            momentum=problem.robot.momentum,
            rk4_steps=cast(int, problem.rk4_steps),
            start_controls=problem.start_controls,
            speed=problem.robot.speeds or None,
            acceleration=problem.robot.accelerations or None,
        )

    @property
    def rates(self) -> tuple[float, ...]:
        """``start_controls`` as checked: one rate per joint, in ``tree.joints`` order."""
        return cast(tuple[float, ...], self.start_controls)

    @property
    def values(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[tuple[float, float] | None, ...]]:
        """``(start, target, ranges)`` as checked: ``k + 1`` floats each (the joints, then ``theta``), and one
        range or ``None`` per joint."""
        return (
            cast(tuple[float, ...], self.start),
            cast(tuple[float, ...], self.target),
            cast(tuple[tuple[float, float] | None, ...], self.ranges),
        )

    @property
    def bounds(self) -> tuple[tuple[float | None, ...], tuple[float | None, ...]]:
        """``(speed, acceleration)`` as checked: one bound or ``None`` per joint each."""
        return (
            cast(tuple[Union[float, None], ...], self.speed),  # noqa: UP007
            cast(tuple[Union[float, None], ...], self.acceleration),  # noqa: UP007
        )

    @property
    def dimension(self) -> int:
        """``k (N - 1)``: the length of ``params``."""
        return len(self.tree.joints) * (self.intervals - 1)


@dataclass(frozen=True)
class TreeResult:
    """A tree's planned motion: ``params`` ``(k (N - 1),)`` (one joint's knot values after the other, in
    ``tree.joints`` order), its ``energy`` (``sum_j integral u_j^2 dt``, exact), ``final_state`` ``(k + 1,)``
    (the joints then ``theta``, on the problem's RK4 steps), ``multiplier`` (``theta(T)``'s: about ``-dE /
    dtheta_f``), ``breach`` (the largest breach of a range, a speed or an acceleration bound at any instant, 0
    where all hold), ``iterations``
    of the kept polish, ``swarms`` and ``evaluations`` of the search, and ``motion``, the flight sampled at
    ``t``, ``q`` ``(samples, k + 1)`` and ``u`` ``(samples, k)``."""

    problem: TreeProblem
    params: Array
    energy: float
    final_state: Array
    multiplier: float
    breach: float
    iterations: int
    swarms: int
    evaluations: int
    motion: TreeMotion

    @property
    def joints(self) -> tuple[str, ...]:
        return self.problem.tree.joints

    @property
    def t(self) -> Array:
        return self.motion.t

    @property
    def q(self) -> Array:
        return self.motion.q

    @property
    def u(self) -> Array:
        return self.motion.u

    def save(self, path: str | Path) -> Path:
        """Writes every field to ``path`` (an ``.npz`` archive, see :mod:`hoprs.storage`: the tree, the problem
        and the motion with it); :meth:`load` reads it back equal, arrays bit for bit."""
        return storage.write(self, path)

    @classmethod
    def load(cls, path: str | Path) -> TreeResult:
        """Reads a result written by :meth:`save`; a file of another class or format is a ``ValueError``."""
        return storage.read(path, cls)

    def summary(self) -> str:
        """The plan in a few lines: energy, each joint's and ``theta``'s end against its target, the ranges, the
        speed and acceleration bounds (each with the largest reached)."""
        names = (*self.joints, "theta")
        _, target, ranges = self.problem.values
        speeds, accelerations = self.problem.bounds
        width = max(len(n) for n in names)
        lines = [f"energy {self.energy:.10g}, {self.swarms} swarms, {self.evaluations} evaluations"]
        for j, name in enumerate(names):
            span = ranges[j] if j < len(self.joints) else None
            lowest, highest = self.q[:, j].min(), self.q[:, j].max()
            bound = f"  range [{span[0]:g}, {span[1]:g}]" if span else ""
            if j < len(self.joints) and speeds[j] is not None:
                bound += f"  speed |u| <= {speeds[j]:g} (reached {np.abs(self.u[:, j]).max():.4g})"
            if j < len(self.joints) and accelerations[j] is not None:
                slope = np.abs(np.gradient(self.u[:, j], self.t)).max()
                bound += f"  acceleration |du/dt| <= {accelerations[j]:g} (about {slope:.4g})"
            lines.append(
                f"{name:<{width}}  end {self.final_state[j]: .10f} (target {target[j]: .10f})  "
                f"spans [{lowest:.4g}, {highest:.4g}]{bound}"
            )
        return "\n".join(lines)


def plan_tree(
    problem: TreeProblem,
    *,
    seed: int = 0,
    starts: int = 4,
    parallel: bool = True,
    samples: int = 201,
    initial: npt.ArrayLike | None = None,
) -> TreeResult:
    """Plans ``problem`` (see :func:`hoprs.optimize`): ``starts`` independent swarms from ``seed`` (the same
    seed, the same plan at any thread count), the motion sampled at ``samples`` times. ``initial`` (knot
    values ``(k (N - 1),)``, e.g. a nearby target's ``params``) is a warm start: the polish alone runs from
    there (moved onto the motions that meet every joint's end) and ``swarms`` is 0; where it does not
    converge, the search runs as without it. Raises :class:`hoprs.InfeasibleError` where a start or target
    lies outside its range, a start rate beyond its speed bound, a joint's target beyond what its speed and
    acceleration bounds allow, or ``theta_f`` beyond the reach of ``theta(T)`` within the limits (the message
    gives the reach found), :class:`hoprs.UndecidedError` where no polish converged and the reach found does
    not exclude the target."""
    planned = _planned(
        problem, seed=seed, starts=starts, parallel=parallel, samples=samples, initial=initial, fallback=True
    )
    assert planned is not None  # with the fallback, a plan or an exception
    return planned


def warm_only(problem: TreeProblem, initial: npt.ArrayLike, *, samples: int = 201) -> TreeResult | None:
    """The plan polished from ``initial`` (knot values ``(k (N - 1),)``) with no search, or ``None`` where that
    polish does not converge (a motion library's continuation, which tries another start instead)."""
    return _planned(problem, seed=0, starts=1, parallel=False, samples=samples, initial=initial, fallback=False)


def _planned(
    problem: TreeProblem,
    *,
    seed: int,
    starts: int,
    parallel: bool,
    samples: int,
    initial: npt.ArrayLike | None,
    fallback: bool,
) -> TreeResult | None:
    """:func:`plan_tree`; without the ``fallback`` a warm start's polish alone, ``None`` where it does not
    converge."""
    if not isinstance(problem, TreeProblem):
        raise TypeError(f"problem must be a hoprs.TreeProblem, got {type(problem).__name__}")
    seed = checked_int("seed", seed, 0, 2**64 - 1)
    starts = checked_int("starts", starts, 1, 256)
    samples = checked_int("samples", samples, 2, 1_000_001)
    start, target, ranges = problem.values
    for joint, rate, speed in zip(problem.tree.joints, problem.rates, problem.bounds[0], strict=True):
        if speed is not None and abs(rate) > speed:
            raise _hoprs.InfeasibleError(
                f"TreeProblem.start_controls[{joint!r}] = {rate} is beyond its speed bound "
                f"TreeProblem.speed[{joint!r}] = {speed}: the motion starts there"
            )
    warm = None
    if initial is not None:
        values = np.asarray(initial, dtype=np.float64)
        if values.shape != (problem.dimension,) or not np.isfinite(values).all():
            raise ValueError(f"initial must be finite knot values of shape ({problem.dimension},), got {values.shape}")
        warm = [float(v) for v in values]
    raw = _hoprs.tree_plan(
        problem.tree,
        duration=problem.duration,
        intervals=problem.intervals,
        start=list(start),
        target=list(target),
        momentum=problem.momentum,
        ranges=list(ranges),
        steps=problem.rk4_steps,
        seed=seed,
        starts=starts,
        parallel=bool(parallel),
        initial=warm,
        start_controls=list(problem.rates),
        speeds=list(problem.bounds[0]),
        accelerations=list(problem.bounds[1]),
        fallback=fallback,
    )
    if raw is None:
        return None
    motion = problem.tree.simulate(
        raw["params"],
        problem.duration,
        start=np.array(start),
        momentum=problem.momentum,
        steps=problem.rk4_steps,
        samples=samples,
        start_controls=np.array(problem.rates),
    )
    return TreeResult(
        problem=problem,
        params=raw["params"],
        energy=float(raw["energy"]),
        final_state=raw["final_state"],
        multiplier=float(raw["multiplier"]),
        breach=float(raw["breach"]),
        iterations=int(raw["iterations"]),
        swarms=int(raw["swarms"]),
        evaluations=int(raw["evaluations"]),
        motion=motion,
    )
