"""The robot's limits, held at every instant of a planned motion: the two-joint robot's stroke, hip range and
motor pairs, or any robot's ranges, speeds and accelerations by joint name."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, cast

from .joints import real as _real
from .joints import reals as _reals

__all__ = ["TWO_JOINTS", "Limits"]


def _set(obj: object, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


def _pair(name: str, value: Any) -> tuple[float, float] | None:
    if value is None:
        return None
    pair = _reals("Robot.limits", name, value, 2)
    return (pair[0], pair[1])


#: The two-joint robot's joints, by the names its :class:`Limits` use: the hip hinge (``psi``), the leg slide
#: (``l``).
TWO_JOINTS = ("hip", "leg")


def _bound_pair(name: str, value: Any) -> tuple[float, float] | dict[str, float] | None:
    """A speed or acceleration limit: a pair for the two-joint robot's motors, or ``{joint: bound}``."""
    if isinstance(value, Mapping):
        return {str(joint): _real("Limits", f"{name}[{joint!r}]", bound) for joint, bound in value.items()}
    return _pair(name, value)


def _ranges_by_joint(value: Any) -> dict[str, tuple[float, float] | None] | None:
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise TypeError(f"Limits.ranges must be a mapping {{joint: (low, high) or None}}, got {type(value).__name__}")
    return {str(joint): _pair(f"ranges[{joint!r}]", span) for joint, span in value.items()}


@dataclass(frozen=True)
class Limits:
    """The robot's limits, each held at every instant of a planned motion; ``None`` is no limit.

    ``leg=(low, high)``: the leg extension ``low <= l(t) <= high`` [m] (the paper's ``l = 0.5 m`` read as the
    stroke); ``hip=(low, high)``: the leg angle ``low <= psi(t) <= high`` [rad]; ``speed=(s1, s2)``: the motors'
    speeds ``|u1(t)| <= s1`` [rad/s], ``|u2(t)| <= s2`` [m/s]; ``acceleration=(a1, a2)``: ``|du1/dt| <= a1``
    [rad/s^2], ``|du2/dt| <= a2`` [m/s^2], the torque proxy; ``command_lead=(tau1, tau2)``: the servos' position
    commands ``psi(t) + tau1 u1(t)`` within ``hip`` and ``l(t) + tau2 u2(t)`` within ``leg``, ``tau`` [s] each
    servo's first-order lag (``p' = (c - p) / tau``, which follows the motion itself under that command, and
    only while it stays within the range; 0 adds nothing). A target on a bound of a range a command must keep
    within is refused (the servo reaches it only as ``t -> infinity``), as is a Fourier basis with a lead.

    By joint name, for any robot (its ``joints``: ``("hip", "leg")`` for :class:`Robot`, the MJCF names for a
    :class:`hoprs.PlanarTree`): ``ranges={joint: (low, high)}`` bounds the joints' positions, ``speed={joint:
    s}`` and ``acceleration={joint: a}`` their rates and accelerations; :meth:`by_joint` makes such limits
    without the paper's stroke. For :class:`Robot` a range by name replaces ``hip`` or ``leg``, and a speed or
    acceleration by name must give both joints (its motors' limits are a pair); a tree
    (:meth:`hoprs.PlanarTree.with_limits`) takes limits by name only.

    A bound that is not a pair of numbers raises ``TypeError`` or ``ValueError`` here; the :class:`Robot` that
    takes the limits raises ``ValueError`` for a pair that is not finite with ``low < high``, naming it."""

    leg: tuple[float, float] | None = (0.0, 0.5)
    hip: tuple[float, float] | None = None
    speed: tuple[float, float] | Mapping[str, float] | None = None
    acceleration: tuple[float, float] | Mapping[str, float] | None = None
    ranges: Mapping[str, tuple[float, float] | None] | None = None
    command_lead: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        for name in ("leg", "hip", "command_lead"):
            _set(self, name, _pair(name, getattr(self, name)))
        for name in ("speed", "acceleration"):
            _set(self, name, _bound_pair(name, getattr(self, name)))
        _set(self, "ranges", _ranges_by_joint(self.ranges))

    @classmethod
    def none(cls) -> Limits:
        """No limit at all, the paper's Eq. 6 as it stands."""
        return cls(leg=None)

    @classmethod
    def by_joint(
        cls,
        *,
        ranges: Mapping[str, tuple[float, float] | None] | None = None,
        speed: Mapping[str, float] | None = None,
        acceleration: Mapping[str, float] | None = None,
    ) -> Limits:
        """Limits by joint name only (no stroke by default): ``ranges={joint: (low, high)}``, ``speed={joint:
        s}``, ``acceleration={joint: a}``; a joint left out is not limited."""
        return cls(leg=None, ranges=ranges, speed=speed, acceleration=acceleration)

    @property
    def is_empty(self) -> bool:
        """True when no limit is set."""
        return all(
            getattr(self, name) is None for name in ("leg", "hip", "speed", "acceleration", "ranges", "command_lead")
        )

    def pair(self, name: str) -> tuple[float, float] | None:
        """``speed`` or ``acceleration`` as the two-joint robot's pair (a :class:`Robot`'s limits always are);
        ``TypeError`` where it is given by joint."""
        value = getattr(self, name)
        if isinstance(value, Mapping):
            raise TypeError(f"Limits.{name} is given by joint; Robot(limits=...) turns it into a pair")
        return cast("tuple[float, float] | None", value)

    def two_joint(self) -> Limits:
        """These limits as the two-joint robot's pairs (``ranges`` by name into ``hip`` and ``leg``, a speed or
        acceleration by name into its pair); ``ValueError`` names a joint it does not have."""
        spans = dict(self.ranges or {})
        unknown = sorted(set(spans) - set(TWO_JOINTS))
        if unknown:
            raise ValueError(f"Limits.ranges names joints the robot does not have: {unknown} (it has {TWO_JOINTS})")
        pairs: dict[str, Any] = {joint: spans.get(joint, getattr(self, joint)) for joint in TWO_JOINTS}
        pairs["command_lead"] = self.command_lead
        for name in ("speed", "acceleration"):
            value = getattr(self, name)
            if isinstance(value, Mapping):
                if sorted(value) != sorted(TWO_JOINTS):
                    raise ValueError(
                        f"Limits.{name} by joint for hoprs.Robot must give both of {TWO_JOINTS} (its motors' "
                        f"limits are a pair), got {sorted(value)}"
                    )
                value = (value["hip"], value["leg"])
            pairs[name] = value
        return Limits(**pairs)
