"""A planar tree of rigid bodies (SPEC, "Any planar tree"): a base and ``k`` joints, each a hinge about the
plane's normal or a slide along a direction of the plane, each carrying the link below it; and its angular
momentum about the centre of mass, ``L = J(r) theta' + a(r) . u``, with exact derivatives from the core."""

from __future__ import annotations

import dataclasses
import math
import operator
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _hoprs, joints
from .limits import Limits

__all__ = ["PlanarTree", "TreeMotion"]

Array = npt.NDArray[np.float64]

#: Most samples of a simulated motion.
MAX_SAMPLES = 1_000_001
#: Most RK4 steps of a flight.
MAX_STEPS = 10_000_000


def _count(name: str, value: Any, low: int, high: int) -> int:
    """``value`` as an integer in ``[low, high]``, or a ``TypeError``/``ValueError`` naming ``name``."""
    try:
        count = operator.index(value)
    except TypeError:
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}") from None
    if not low <= count <= high:
        raise ValueError(f"{name} must be an integer in [{low}, {high}], got {count}")
    return count


@dataclass(frozen=True)
class TreeMotion:
    """A tree's flight under spline controls (:meth:`PlanarTree.simulate`): ``t`` ``(samples,)`` [s], ``q``
    ``(samples, k + 1)`` (the joints' positions in ``tree.joints`` order, then ``theta`` [rad]), ``u``
    ``(samples, k)`` (the joints' rates), ``final_state`` ``(k + 1,)`` at ``T``, ``energy`` (``integral |u|^2
    dt``, exact), ``theta_gradient`` ``(k (N - 1),)`` and ``theta_hessian`` (``theta(T)``'s exact derivatives
    in ``params``), with the ``params``, ``duration``, ``momentum``, RK4 ``steps`` and ``start_controls``
    (``(k,)``, each joint's rate at ``t = 0``) it was flown with."""

    tree: PlanarTree
    params: Array
    duration: float
    momentum: float
    steps: int
    t: Array
    q: Array
    u: Array
    final_state: Array
    energy: float
    theta_gradient: Array
    theta_hessian: Array
    start_controls: Array | None = None


@dataclass(frozen=True)
class PlanarTree:
    """A planar tree at its reference configuration (every joint at ``r_j = 0``, the base's frame the plane's),
    in the plane's coordinates ``(z, x)`` of MuJoCo's x-z plane (a positive angle turns about +y).

    ``joints``: the joints' names, in order; ``parents[j]``: the index of the joint that carries joint ``j``
    (smaller than ``j``), or ``None`` where the base does; ``kinds[j]``: ``"hinge"`` (a turn by
    ``signs[j] * r_j`` about the point ``axes[j]`` [m]) or ``"slide"`` (a shift by ``r_j * axes[j]``, a unit
    vector); ``masses``, ``inertias`` and ``centres``: per link, the base first and then the link joint ``j``
    carries, the mass [kg] (the base's may be ``inf``: an infinitely heavy body), the inertia about the plane's
    normal through the link's centre of mass [kg m^2], and that centre of mass [m]; ``ranges[j]``: joint ``j``'s
    range ``(low, high)`` in ``r_j`` (rad or m), or ``None``. Every field is checked by the core when a map is
    evaluated (and their lengths when the tree is made): a bad one raises ``ValueError`` naming it."""

    joints: tuple[str, ...]
    parents: tuple[int | None, ...]
    kinds: tuple[str, ...]
    axes: tuple[tuple[float, float], ...]
    signs: tuple[float, ...]
    masses: tuple[float, ...]
    inertias: tuple[float, ...]
    centres: tuple[tuple[float, float], ...]
    ranges: tuple[tuple[float, float] | None, ...] = ()
    speeds: tuple[float | None, ...] = ()
    accelerations: tuple[float | None, ...] = ()
    momentum: float = 0.0

    def __post_init__(self) -> None:
        k = len(self.joints)
        for name in ("parents", "kinds", "axes", "signs"):
            if len(getattr(self, name)) != k:
                raise ValueError(
                    f"PlanarTree.{name} must have one entry per joint ({k}), got {len(getattr(self, name))}"
                )
        for name in ("masses", "inertias", "centres"):
            if len(getattr(self, name)) != k + 1:
                raise ValueError(
                    f"PlanarTree.{name} must have one entry per link, the base then one per joint ({k + 1}), got "
                    f"{len(getattr(self, name))}"
                )
        if self.ranges and len(self.ranges) != k:
            raise ValueError(
                f"PlanarTree.ranges must be empty or have one entry per joint ({k}), got {len(self.ranges)}"
            )
        for j, span in enumerate(self.ranges):
            if span is not None and not (len(span) == 2 and all(np.isfinite(span)) and span[0] <= span[1]):
                raise ValueError(f"PlanarTree.ranges[{j}] must be None or a finite (low, high), got {span!r}")
        for name in ("speeds", "accelerations"):
            bounds = getattr(self, name)
            if bounds and len(bounds) != k:
                raise ValueError(
                    f"PlanarTree.{name} must be empty or have one entry per joint ({k}), got {len(bounds)}"
                )
            for j, bound in enumerate(bounds):
                if bound is not None and not (math.isfinite(bound) and bound > 0):
                    raise ValueError(f"PlanarTree.{name}[{j}] must be None or finite and > 0, got {bound!r}")
        object.__setattr__(self, "momentum", joints.finite("PlanarTree.momentum", self.momentum))

    def with_limits(self, limits: Limits) -> PlanarTree:
        """This tree with ``limits`` (a :class:`hoprs.Limits` by joint name, e.g. ``Limits.by_joint(ranges={"knee":
        (-1.2, 0.0)}, speed={"hip": 8.0})``): a joint's range given replaces the tree's own (``None`` removes it), a
        speed or acceleration given bounds ``|u_j|`` or ``|du_j/dt|`` at every instant; a joint not named keeps
        what it had. Limits of the two-joint robot (``hip``, ``leg``, a pair of speeds) raise ``ValueError``
        saying so, as does a joint the tree does not have."""
        if not isinstance(limits, Limits):
            raise TypeError(f"limits must be a hoprs.Limits, got {type(limits).__name__}")
        for name in ("hip", "leg", "command_lead"):
            if getattr(limits, name) is not None:
                raise ValueError(
                    f"Limits.{name} is the two-joint robot's; a tree's limits go by joint name: "
                    f"Limits.by_joint(ranges={{joint: (low, high)}}, speed=..., acceleration=...)"
                )
        k = len(self.joints)
        spans = self.ranges or (None,) * k
        if limits.ranges is not None:
            given = joints.per_joint("Limits.ranges", self.joints, dict(limits.ranges), lambda _, span: span)
            named = set(limits.ranges)
            spans = tuple(given[j] if name in named else spans[j] for j, name in enumerate(self.joints))
        bounds: dict[str, tuple[float | None, ...]] = {}
        for name, field in (("speed", "speeds"), ("acceleration", "accelerations")):
            value = getattr(limits, name)
            own = getattr(self, field) or (None,) * k
            if value is None:
                bounds[field] = own
                continue
            if not isinstance(value, Mapping):
                raise ValueError(
                    f"Limits.{name} is a pair, the two-joint robot's; a tree's goes by joint: {{joint: bound}}"
                )
            given = joints.per_joint(f"Limits.{name}", self.joints, dict(value), joints.positive)
            bounds[field] = tuple(given[j] if n in value else own[j] for j, n in enumerate(self.joints))
        return dataclasses.replace(self, ranges=spans, speeds=bounds["speeds"], accelerations=bounds["accelerations"])

    @classmethod
    def from_mjcf(cls, model: Any) -> PlanarTree:
        """The tree of an MJCF model (a path, MJCF text or a ``mujoco.MjModel``) as MuJoCo compiles it, read at
        ``qpos0``: the root (free, or planar: slide x, slide z, hinge y) is the base, every other joint, in the
        file's order and named as there, a hinge about y or a slide in the x-z plane; ``r_j`` is
        ``qpos_j - qpos0_j``. A model that could leave the plane raises ``ValueError`` saying what was found.
        Needs MuJoCo (``pip install 'hoprs[mujoco]'``)."""
        from . import mjcf_tree

        fields = mjcf_tree.tree_fields(model)
        return cls(**{name: fields[name] for name in cls.__dataclass_fields__ if name in fields})

    def _state(self, name: str, values: npt.ArrayLike) -> Array:
        array = np.ascontiguousarray(values, dtype=np.float64)
        if array.shape != (len(self.joints),):
            raise ValueError(f"{name} must have one value per joint, shape ({len(self.joints)},), got {array.shape}")
        return array

    def positions(self, r: npt.ArrayLike) -> tuple[Array, Array, Array]:
        """The tree's kinematics at the joint positions ``r``, in the base's frame (``(z, x)``): every link's centre
        of mass ``(k + 1, 2)`` and angle relative to the base ``(k + 1,)`` (the base first, then the link joint
        ``j`` carries), and every joint's point ``(k, 2)``: a hinge's axis, or for a slide the point its link's
        centre of mass has at ``r_j = 0`` (so the slide's stroke runs from there to the centre). A joint turns or
        shifts everything it carries: a hinge by ``signs[j] * r_j`` about its axis, a slide by ``r_j * axes[j]``,
        both taken along with the joint that carries it."""
        position = self._state("r", r)
        k = len(self.joints)
        angles = np.zeros(k + 1)
        shifts = np.zeros((k + 1, 2))  # each link's map p -> turn(angle) p + shift of the reference frame

        def moved(link: int, point: Array) -> Array:
            c, s = np.cos(angles[link]), np.sin(angles[link])
            out: Array = np.array([c * point[0] - s * point[1], s * point[0] + c * point[1]]) + shifts[link]
            return out

        centres = np.empty((k + 1, 2))
        points = np.empty((k, 2))
        centres[0] = self.centres[0]
        for j in range(k):
            parent = 0 if self.parents[j] is None else int(self.parents[j]) + 1  # type: ignore[arg-type]
            axis = np.asarray(self.axes[j], dtype=np.float64)
            if self.kinds[j] == "hinge":
                turn = float(self.signs[j]) * position[j]
                angles[j + 1] = angles[parent] + turn
                points[j] = moved(parent, axis)
                c, s = np.cos(turn), np.sin(turn)
                # p -> the parent's map of axis + turn (p - axis): its angle grows by turn, its shift is this.
                shifts[j + 1] = moved(parent, axis - np.array([c * axis[0] - s * axis[1], s * axis[0] + c * axis[1]]))
            else:
                angles[j + 1] = angles[parent]
                points[j] = moved(parent, np.asarray(self.centres[j + 1], dtype=np.float64))
                shifts[j + 1] = moved(parent, position[j] * axis)
            centres[j + 1] = moved(j + 1, np.asarray(self.centres[j + 1], dtype=np.float64))
        return centres, angles, points

    def momentum_map(self, r: npt.ArrayLike) -> tuple[float, Array]:
        """``(J, a)`` at the joint positions ``r``: ``L = J theta' + a . u`` about the centre of mass [kg m^2]."""
        return _hoprs.tree_momentum(self, self._state("r", r))

    def momentum_derivatives(self, r: npt.ArrayLike) -> tuple[float, Array, Array, Array, Array, Array]:
        """``J``, ``dJ/dr`` ``(k,)``, ``d2J/dr2`` ``(k, k)``, ``a`` ``(k,)``, ``da/dr`` ``(k, k)`` (row ``j`` the
        gradient of ``a_j``) and ``d2a/dr2`` ``(k, k, k)`` (``[j]`` the Hessian of ``a_j``), exact (in closed form
        in the core, checked against dual numbers)."""
        return _hoprs.tree_momentum_derivatives(self, self._state("r", r))

    def rate(self, r: npt.ArrayLike, u: npt.ArrayLike, momentum: float = 0.0) -> float:
        """The body's rate ``theta' = (L0 - a(r) . u) / J(r)`` [rad/s] at joint rates ``u``."""
        return self.rate_derivatives(r, u, momentum)[0]

    def rate_derivatives(self, r: npt.ArrayLike, u: npt.ArrayLike, momentum: float = 0.0) -> tuple[float, Array, Array]:
        """The body's rate, its gradient ``(2k,)`` and Hessian ``(2k, 2k)`` in ``(r, u)``, exact."""
        return _hoprs.tree_rate_jet(self, self._state("r", r), self._state("u", u), float(momentum))

    def simulate(
        self,
        params: npt.ArrayLike,
        duration: float,
        *,
        start: npt.ArrayLike | None = None,
        momentum: float = 0.0,
        steps: int = 200,
        samples: int = 201,
        start_controls: npt.ArrayLike | None = None,
    ) -> TreeMotion:
        """Flies the tree for ``duration`` [s] under spline controls: each joint's rate is the natural cubic
        spline through zero at both ends (at its start through ``start_controls`` ``(k,)`` where given: a
        motion from mid-flight) and its ``N - 1`` interior knot values, ``params`` ``(k (N - 1),)``
        (one joint's after the other, in ``joints`` order; ``N`` equal intervals), with ``theta' = (momentum -
        a(r) . u) / J(r)``, integrated by ``steps`` RK4 steps from ``start`` (``(k + 1,)``, the joints then
        ``theta``; zeros by default) to ``final_state`` and its derivatives. The motion is sampled at ``samples``
        equally spaced times, each reached from the one before by RK4 steps of at most ``T / steps``: where
        ``samples - 1`` does not divide ``steps`` its last sample differs from ``final_state`` by RK4's error."""
        k = len(self.joints)
        values = np.ascontiguousarray(params, dtype=np.float64)
        if values.ndim != 1 or values.size == 0 or values.size % k:
            raise ValueError(f"params must have shape (k (N - 1),) with k = {k} joints, got {values.shape}")
        intervals = values.size // k + 1
        if intervals > 1000:
            raise ValueError(f"params must hold at most 999 knot values per joint, got {intervals - 1}")
        steps = _count("steps", steps, 1, MAX_STEPS)
        samples = _count("samples", samples, 2, MAX_SAMPLES)
        begin = np.zeros(k + 1) if start is None else np.ascontiguousarray(start, dtype=np.float64)
        if begin.shape != (k + 1,):
            raise ValueError(f"start must have shape ({k + 1},): the joints then theta, got {begin.shape}")
        rates = np.zeros(k) if start_controls is None else np.ascontiguousarray(start_controls, dtype=np.float64)
        if rates.shape != (k,):
            raise ValueError(f"start_controls must have shape ({k},): one rate per joint, got {rates.shape}")
        raw = _hoprs.tree_flight(
            self,
            values,
            duration=float(duration),
            intervals=intervals,
            start=begin,
            momentum=float(momentum),
            steps=steps,
            samples=samples,
            start_controls=rates,
        )
        return TreeMotion(
            tree=self,
            params=values,
            duration=float(duration),
            momentum=float(momentum),
            steps=steps,
            t=raw["t"],
            q=raw["q"],
            u=raw["u"],
            final_state=raw["final_state"],
            energy=float(raw["energy"]),
            theta_gradient=raw["gradient"],
            theta_hessian=raw["hessian"],
            start_controls=rates,
        )
