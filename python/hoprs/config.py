"""The settings of a run: the robot, the planning problem and the swarm (paper Secs. 2-5).

Each is a frozen dataclass whose defaults are the paper's Sec. 5 experiment. Types are checked here, ranges by
the compiled core, so every bad value raises at construction with a message naming the field.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Generic, cast, overload

from typing_extensions import TypeVar

from . import _hoprs, joints
from .hop import flight_time
from .joints import State
from .joints import real as _real
from .joints import reals as _reals
from .limits import TWO_JOINTS, Limits
from .tree import PlanarTree

__all__ = ["Limits", "Problem", "Robot", "Swarm"]


def checked_int(name: str, value: Any, low: int, high: int) -> int:
    """``value`` as an int in ``[low, high]``; ``TypeError`` for a non-integer (``bool`` included),
    ``ValueError`` outside the range, both naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an int, got {type(value).__name__}")
    number = int(value)
    if not low <= number <= high:
        raise ValueError(f"{name} must be an int in [{low}, {high}], got {number}")
    return number


def _integer(owner: str, name: str, value: Any) -> int:
    # The core checks the field's own range; this bound only keeps the value within a machine integer.
    return checked_int(f"{owner}.{name}", value, 0, 2**63 - 1)


def _set(obj: object, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class Robot:
    """The robot in flight (Sec. 2): body inertia ``I`` [kg m^2] about the body's centre of mass, the mass ``m``
    of the foot (or lower leg) [kg], the upper-leg length ``d`` [m] from the hip to the foot's centre of mass at
    ``l = 0``, the conserved angular momentum ``momentum`` [kg m^2/s] (Eq. 2 takes it as zero), and the
    ``limits`` of its leg and motors (by default the leg within its 0.5 m stroke, Sec. 5's ``l = 0.5 m``).

    The rest describes the robot as it is built (SPEC "The robot as built"); the defaults are the paper's
    model, Eq. 3, exact only for an infinitely heavy body:

    - ``body_mass`` [kg]: the body's mass ``M``; ``None`` is infinitely heavy. A finite mass with nothing else
      set is Eq. 3 with the foot's reduced mass ``m M / (m + M)``.
    - ``hip`` [m]: the hip relative to the body's centre of mass, in the body's frame, as ``(along, across)``
      the leg's axis at ``psi = 0`` (across: that axis turned by +90 deg, the sense of positive ``psi``).
    - ``thigh_mass`` [kg], ``thigh_inertia`` [kg m^2] about its own centre of mass, ``thigh_com`` [m]: the
      link between hip and foot, its centre of mass relative to the hip as ``(along, across)`` its axis.
    - ``foot_inertia`` [kg m^2]: the foot's own inertia about its centre of mass, at ``d + l`` on the axis.

    A value of the wrong type raises ``TypeError``, one outside its range (a mass or inertia not finite and
    > 0, say) ``ValueError``, both naming the field and what it allows."""

    body_inertia: float = 16.66
    leg_mass: float = 10.0
    upper_leg: float = 0.5
    momentum: float = 0.0
    limits: Limits = field(default_factory=Limits)
    body_mass: float | None = None
    hip: tuple[float, float] = (0.0, 0.0)
    thigh_mass: float = 0.0
    thigh_inertia: float = 0.0
    thigh_com: tuple[float, float] = (0.0, 0.0)
    foot_inertia: float = 0.0

    def __post_init__(self) -> None:
        for name in (
            "body_inertia",
            "leg_mass",
            "upper_leg",
            "momentum",
            "thigh_mass",
            "thigh_inertia",
            "foot_inertia",
        ):
            _set(self, name, _real("Robot", name, getattr(self, name)))
        if self.body_mass is not None:
            _set(self, "body_mass", _real("Robot", "body_mass", self.body_mass))
        for name in ("hip", "thigh_com"):
            value = _reals("Robot", name, getattr(self, name), 2)
            _set(self, name, (value[0], value[1]))
        if not isinstance(self.limits, Limits):
            raise TypeError(f"Robot.limits must be a hoprs.Limits, got {type(self.limits).__name__}")
        _set(self, "limits", self.limits.two_joint())
        _hoprs.check_robot(self)

    @overload
    @classmethod
    def from_mjcf(cls, model: Any, *, hip: str, leg: str | None = None) -> Robot: ...

    @overload
    @classmethod
    def from_mjcf(cls, model: Any, *, hip: str | None = None, leg: str) -> Robot: ...

    @overload
    @classmethod
    def from_mjcf(cls, model: Any, *, hip: str | None = None, leg: str | None = None) -> Robot | PlanarTree: ...

    @classmethod
    def from_mjcf(cls, model: Any, *, hip: str | None = None, leg: str | None = None) -> Robot | PlanarTree:
        """The robot of an MJCF model (a path, MJCF text or a ``mujoco.MjModel``) as MuJoCo compiles it.

        A model whose joints below the root are one hinge (the hip) and one slide below it (the leg) is this
        class's robot: the masses, inertias and centres of mass of its base, thigh and foot, the hip, and as
        the limits the joints' ranges (``hip`` and ``leg``; a joint without a range is not limited). ``hip`` and
        ``leg`` name the hinge and the slide when the model has other joints of their kind, and then the model
        must be such a robot. Any other planar tree (a knee, a tail, several legs) is read as a
        :class:`hoprs.PlanarTree` (:meth:`hoprs.PlanarTree.from_mjcf`), which :class:`Problem` and
        :func:`hoprs.optimize` take as they take a robot. See :mod:`hoprs.mjcf` for what a model must be; one
        that is not planar raises ``ValueError`` saying what was found. Needs MuJoCo (``pip install
        'hoprs[mujoco]'``)."""
        from . import mjcf

        model = mjcf.load_model(model)
        if hip is None and leg is None and not mjcf.is_hip_and_leg(model):
            return PlanarTree.from_mjcf(model)
        return two_joint_from_mjcf(model, hip=hip, leg=leg)

    @property
    def joints(self) -> tuple[str, str]:
        """The joints' names, as :class:`Limits` and a :class:`Problem`'s ``start`` and ``target`` by name use
        them: ``("hip", "leg")`` (``psi`` and ``l``)."""
        return TWO_JOINTS

    def describe(self) -> str:
        """The robot in one line: its model and the parameters that count for it."""
        text = f"{self.model}: I = {self.body_inertia:g}, m = {self.leg_mass:g}, d = {self.upper_leg:g}"
        text += "; infinitely heavy body" if self.body_mass is None else f"; body {self.body_mass:g} kg"
        if self.hip != (0.0, 0.0):
            text += f", hip at ({self.hip[0]:g}, {self.hip[1]:g}) m"
        if self.thigh_mass or self.thigh_inertia:
            com = self.thigh_com
            text += f", thigh {self.thigh_mass:g} kg, {self.thigh_inertia:g} kg m^2 at ({com[0]:g}, {com[1]:g}) m"
        if self.foot_inertia:
            text += f", foot {self.foot_inertia:g} kg m^2"
        if self.momentum:
            text += f"; momentum {self.momentum:g} kg m^2/s"
        return text

    @property
    def model(self) -> str:
        """Which model plans for this robot: ``"Eq. 3"`` (the paper's: an infinitely heavy body, a point
        foot), ``"Eq. 3, reduced mass"`` (a finite body, a point foot, no thigh, the hip at the body's centre
        of mass) or ``"multibody"`` (the whole robot's momentum map)."""
        point = self.hip == (0.0, 0.0) and self.thigh_mass == 0.0 and self.thigh_inertia == 0.0
        if not (point and self.foot_inertia == 0.0):
            return "multibody"
        return "Eq. 3" if self.body_mass is None else "Eq. 3, reduced mass"


#: The robot of a :class:`Problem`: the two-joint :class:`Robot` (the default) or a :class:`hoprs.PlanarTree`.
R = TypeVar("R", bound=Robot | PlanarTree, default=Robot)


@dataclass(frozen=True, init=False)
class Problem(Generic[R]):
    """A motion to plan (Sec. 3): reach ``target`` from ``start`` in ``duration`` seconds with minimum energy.

    Each control is a natural cubic spline through ``intervals + 1`` equally spaced knots, zero at both ends,
    so it has ``intervals - 1`` free values. ``penalty`` is ``mu`` of Eq. 6. The state equation is integrated
    with fixed-step RK4 (``rk4_steps`` over ``[0, T]``, 200 when neither is given) or adaptive RK4 with the
    local error tolerance ``rk4_tolerance``.

    ``basis="fourier"`` replaces the splines by the traditional Fourier series of the paper's ref. [8],
    ``u(t) = a_0 + sum_{k=1..K} (a_k cos(2 pi k t / T) + b_k sin(2 pi k t / T))`` with ``K = harmonics``
    (``2 K + 1`` values per control, ends not pinned); ``intervals`` then only splits the RK4 steps.
    ``harmonics`` is ignored for splines.

    ``start_controls = (u1, u2)`` are the controls' first knot values: where the motors are when the plan
    starts. They are zero for a plan from rest (the paper's); a replan from mid-flight goes on from the current
    control (:class:`hoprs.Replanner`), with the end still pinned to zero. They must be finite, within the speed
    limit where one is set, and ``(0, 0)`` for ``basis="fourier"``.

    ``start``, ``target`` and ``start_controls`` name the joints as ``robot.joints`` does: ``{"hip": psi, "leg":
    l, "theta": theta}`` (every one given) or ``(psi, l, theta)``, and ``{"hip": u1, "leg": u2}`` (a joint left
    out at rest) or ``(u1, u2)``; ``start`` and ``start_controls`` are zeros and ``target`` is the paper's Sec. 5
    target where not given.

    ``robot`` may be a :class:`hoprs.PlanarTree` (any planar robot, e.g. from :meth:`Robot.from_mjcf`): then
    ``start`` and ``target`` give every joint of ``robot.joints`` and ``theta`` (a target must be given),
    ``start_controls`` one rate per joint, the tree's ranges, speeds and accelerations
    (:meth:`hoprs.PlanarTree.with_limits`) hold, and
    :func:`hoprs.optimize` plans it as its :class:`hoprs.TreeProblem` (:meth:`hoprs.TreeProblem.of`) into a
    :class:`hoprs.TreeResult`. Such a problem takes splines and fixed RK4 steps only (``penalty``,
    ``rk4_tolerance``, ``basis`` and ``harmonics`` at their defaults).

    A value of the wrong type raises ``TypeError``, one outside its range ``ValueError`` (``intervals`` in
    ``[2, 1000]``, ``duration`` finite and > 0, a ``start`` or ``target`` within the hip's and the leg's
    limits, ...), both naming the field and what it allows.
    """

    # The fields as checked; __init__ takes them by name as well (a mapping by joint for the states).
    robot: R
    duration: float
    intervals: int
    start: tuple[float, ...]
    target: tuple[float, ...]
    penalty: float
    rk4_steps: int | None
    rk4_tolerance: float | None
    basis: str
    harmonics: int
    start_controls: tuple[float, ...]

    @overload
    def __init__(
        self: Problem[Robot],
        robot: Robot | None = None,
        duration: float = 5.0,
        intervals: int = 5,
        start: State | None = None,
        target: State | None = None,
        penalty: float = 1e6,
        rk4_steps: int | None = None,
        rk4_tolerance: float | None = None,
        basis: str = "spline",
        harmonics: int = 2,
        start_controls: Mapping[str, float] | Sequence[float] | None = None,
    ) -> None: ...

    @overload
    def __init__(
        self: Problem[PlanarTree],
        robot: PlanarTree,
        duration: float = 5.0,
        intervals: int = 5,
        start: State | None = None,
        target: State | None = None,
        penalty: float = 1e6,
        rk4_steps: int | None = None,
        rk4_tolerance: float | None = None,
        basis: str = "spline",
        harmonics: int = 2,
        start_controls: Mapping[str, float] | Sequence[float] | None = None,
    ) -> None: ...

    def __init__(
        self,
        robot: Robot | PlanarTree | None = None,
        duration: float = 5.0,
        intervals: int = 5,
        start: State | None = None,
        target: State | None = None,
        penalty: float = 1e6,
        rk4_steps: int | None = None,
        rk4_tolerance: float | None = None,
        basis: str = "spline",
        harmonics: int = 2,
        start_controls: Mapping[str, float] | Sequence[float] | None = None,
    ) -> None:
        given = dict(locals())
        given["robot"] = Robot() if robot is None else robot
        for name in (f.name for f in dataclasses.fields(self)):
            _set(self, name, given[name])
        self._check()

    def _check(self) -> None:
        if isinstance(self.robot, PlanarTree):
            self._tree_fields()
            return
        if not isinstance(self.robot, Robot):
            raise TypeError(
                f"Problem.robot must be a hoprs.Robot or a hoprs.PlanarTree, got {type(self.robot).__name__}"
            )
        _set(self, "duration", _real("Problem", "duration", self.duration))
        _set(self, "intervals", _integer("Problem", "intervals", self.intervals))
        start = (0.0, 0.0, 0.0) if self.start is None else self.start
        _set(self, "start", self._state("start", start))
        target = (-math.pi / 4, 0.25, math.pi / 12) if self.target is None else self.target
        _set(self, "target", self._state("target", target))
        _set(self, "penalty", _real("Problem", "penalty", self.penalty))
        if self.rk4_steps is not None:
            _set(self, "rk4_steps", _integer("Problem", "rk4_steps", self.rk4_steps))
        if self.rk4_tolerance is not None:
            _set(self, "rk4_tolerance", _real("Problem", "rk4_tolerance", self.rk4_tolerance))
        if self.basis not in ("spline", "fourier"):
            raise ValueError(f'Problem.basis must be "spline" or "fourier", got {self.basis!r}')
        _set(self, "harmonics", _integer("Problem", "harmonics", self.harmonics))
        controls = (0.0, 0.0) if self.start_controls is None else self.start_controls
        if isinstance(controls, Mapping):
            controls = joints.rates("Problem.start_controls", TWO_JOINTS, controls)
        _set(self, "start_controls", _reals("Problem", "start_controls", controls, 2))
        _hoprs.check_problem(self)

    def _state(self, name: str, value: Any) -> tuple[float, ...]:
        if isinstance(value, Mapping):
            return joints.state(f"Problem.{name}", TWO_JOINTS, value)
        return _reals("Problem", name, value, 3)

    def _tree_fields(self) -> None:
        """The fields of a tree's problem, checked as :class:`hoprs.TreeProblem` checks them."""
        for name, default in (("penalty", 1e6), ("rk4_tolerance", None), ("basis", "spline"), ("harmonics", 2)):
            if getattr(self, name) != default:
                raise ValueError(
                    f"Problem.{name} must be left at {default!r} for a hoprs.PlanarTree (a tree plans splines on "
                    f"fixed RK4 steps), got {getattr(self, name)!r}"
                )
        tree = cast(PlanarTree, self.robot)
        if self.target is None:
            raise ValueError(
                f"Problem.target must be given for a hoprs.PlanarTree: every one of {(*tree.joints, 'theta')}"
            )
        _set(self, "target", joints.state("Problem.target", tree.joints, self.target))
        start = (0.0,) * (len(tree.joints) + 1) if self.start is None else self.start
        _set(self, "start", joints.state("Problem.start", tree.joints, start))
        _set(self, "start_controls", joints.rates("Problem.start_controls", tree.joints, self.start_controls))
        duration = joints.finite("Problem.duration", self.duration)
        if duration <= 0:
            raise ValueError(f"Problem.duration must be > 0 s, got {duration}")
        _set(self, "duration", duration)
        _set(self, "intervals", checked_int("Problem.intervals", self.intervals, 3, 1000))
        steps = 200 if self.rk4_steps is None else self.rk4_steps
        _set(self, "rk4_steps", checked_int("Problem.rk4_steps", steps, 1, 10_000_000))

    @property
    def joints(self) -> tuple[str, ...]:
        """The robot's joints, in the order of ``start`` and ``target`` (``theta`` after them)."""
        return self.robot.joints

    @property
    def two_joint_robot(self) -> Robot:
        """``robot`` where it is a :class:`Robot`; a ``TypeError`` for a planar tree's problem."""
        if not isinstance(self.robot, Robot):
            raise TypeError("this takes a hoprs.Robot's problem; this problem's robot is a hoprs.PlanarTree")
        return self.robot

    @classmethod
    def from_hop(cls, takeoff_speed: float, gravity: float = 9.81, **fields: Any) -> Problem:
        """The problem of a hop that leaves the ground at vertical speed ``takeoff_speed`` [m/s] under
        ``gravity`` [m/s^2]: its flight lasts ``duration = 2 v / g`` (:func:`hoprs.flight_time`); ``fields`` are
        the other fields of :class:`Problem`."""
        if "duration" in fields:
            raise TypeError("Problem.from_hop takes the duration from the hop: give takeoff_speed, not duration")
        return cls(duration=flight_time(takeoff_speed, gravity), **fields)

    @property
    def dimension(self) -> int:
        """``D``, the length of ``lambda``: ``2 (N - 1)`` for splines, ``2 (2 K + 1)`` for Fourier series;
        ``k (N - 1)`` for a tree of ``k`` joints."""
        if isinstance(self.robot, PlanarTree):
            return len(self.robot.joints) * (self.intervals - 1)
        return 2 * (self.intervals - 1) if self.basis == "spline" else 2 * (2 * self.harmonics + 1)


def two_joint_from_mjcf(model: Any, *, hip: str | None = None, leg: str | None = None) -> Robot:
    """The two-joint :class:`Robot` of an MJCF model (see :meth:`Robot.from_mjcf`), refusing any other body
    plan with the reason."""
    from . import mjcf

    fields = mjcf.robot_fields(model, hip=hip, leg=leg)
    limits = Limits(hip=fields.pop("hip_range"), leg=fields.pop("leg_range"))
    return Robot(**fields, limits=limits)


def two_joint(problem: Any, name: str = "problem") -> Problem:
    """``problem`` where it is a :class:`Problem` of the two-joint :class:`Robot`; a ``TypeError`` naming
    ``name`` otherwise, pointing a planar tree's problem at the functions that take it."""
    if not isinstance(problem, Problem):
        raise TypeError(f"{name} must be a hoprs.Problem, got {type(problem).__name__}")
    if isinstance(problem.robot, PlanarTree):
        raise TypeError(
            f"{name} is a planar tree's (its robot is a hoprs.PlanarTree): this takes a hoprs.Robot's problem; a "
            "tree is planned by hoprs.optimize, batched by hoprs.plan_trees and replanned by hoprs.Replanner (a "
            "hoprs.TreeReplanner)"
        )
    return problem


@dataclass(frozen=True)
class Swarm:
    """The particle swarm (Sec. 4; defaults from Sec. 5): ``particles``, ``iterations``, acceleration factors
    ``c1`` and ``c2``, and the inertia ``w`` falling linearly from ``inertia[0]`` to ``inertia[1]``. Every knot
    value is searched in ``bounds`` with speed at most ``max_velocity`` per iteration. A bad value raises
    ``TypeError`` or ``ValueError`` naming the field and its range (``particles`` in ``[1, 1000000]``, ...)."""

    particles: int = 15
    iterations: int = 500
    c1: float = 1.494
    c2: float = 1.494
    inertia: tuple[float, float] = (0.9, 0.4)
    bounds: tuple[float, float] = (-0.5, 0.5)
    max_velocity: float = 0.1

    def __post_init__(self) -> None:
        _set(self, "particles", _integer("Swarm", "particles", self.particles))
        _set(self, "iterations", _integer("Swarm", "iterations", self.iterations))
        _set(self, "c1", _real("Swarm", "c1", self.c1))
        _set(self, "c2", _real("Swarm", "c2", self.c2))
        _set(self, "inertia", _reals("Swarm", "inertia", self.inertia, 2))
        _set(self, "bounds", _reals("Swarm", "bounds", self.bounds, 2))
        _set(self, "max_velocity", _real("Swarm", "max_velocity", self.max_velocity))
        _hoprs.check_swarm(self, 2)
