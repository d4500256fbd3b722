"""Values named by joint: a state ``{joint: value, ..., "theta": value}`` (or the values in the robot's joint
order, then ``theta``), one rate or one bound per joint (``{joint: value}`` or one per joint in order). The
two-joint robot's joints are ``("hip", "leg")`` (:attr:`hoprs.Robot.joints`), a planar tree's are named as in
its MJCF file (``joints`` of :class:`hoprs.PlanarTree`); both take their states, rates and limits through here, so
that a misspelt or a missing joint reads the same everywhere."""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from typing import Any, TypeVar, Union

import numpy as np

__all__ = ["State", "finite", "per_joint", "positive", "rates", "real", "reals", "state"]

#: A state: ``{joint: value, ..., "theta": value}``, or the values in the robot's joint order then ``theta``.
State = Union[Mapping[str, float], Sequence[float]]  # noqa: UP007 (an alias evaluated at import)

T = TypeVar("T")


def finite(name: str, value: Any) -> float:
    """``value`` as a finite float, or a ``TypeError``/``ValueError`` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a float, got {type(value).__name__}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    return float(value)


def positive(name: str, value: Any) -> float:
    """``value`` as a finite float > 0 (a bound), or a ``TypeError``/``ValueError`` naming ``name``."""
    number = finite(name, value)
    if number <= 0:
        raise ValueError(f"{name} must be > 0, got {number}")
    return number


def real(owner: str, name: str, value: Any) -> float:
    """``value`` as a float (``bool`` refused), or a ``TypeError`` naming ``owner.name``; ranges are checked where
    the value is used."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{owner}.{name} must be a float, got {type(value).__name__}")
    return float(value)


def reals(owner: str, name: str, value: Any, length: int) -> tuple[float, ...]:
    """``value`` as ``length`` floats, each as :func:`real` takes it."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise TypeError(f"{owner}.{name} must be a sequence of {length} floats, got {type(value).__name__}")
    if len(value) != length:
        raise ValueError(f"{owner}.{name} must have length {length}, got {len(value)}")
    return tuple(real(owner, f"{name}[{i}]", v) for i, v in enumerate(value))


def _sequence(name: str, value: Any, what: str) -> Any:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence | np.ndarray):
        raise TypeError(f"{name} must be a mapping or {what}, got {type(value).__name__}")
    return value


def _robot(names: tuple[str, ...]) -> str:
    """What a message calls the robot of ``names``: the two-joint robot, or a tree."""
    return "robot" if names == ("hip", "leg") else "tree"


def _unknown(name: str, value: Mapping[str, Any], names: tuple[str, ...]) -> None:
    unknown = sorted(str(n) for n in set(value) - set(names))
    if unknown:
        raise ValueError(f"{name} names joints the {_robot(names)} does not have: {unknown} (it has {names})")


def state(name: str, joints: tuple[str, ...], value: State) -> tuple[float, ...]:
    """``value`` as ``k + 1`` floats: the joints in ``joints`` order, then ``theta``; every one must be given."""
    names = (*joints, "theta")
    if isinstance(value, Mapping):
        unknown = sorted(str(n) for n in set(value) - set(names))
        missing = [n for n in names if n not in value]
        if unknown or missing:
            raise ValueError(
                f"{name} must give every one of {names} once"
                + (f"; unknown: {unknown}" if unknown else "")
                + (f"; missing: {missing}" if missing else "")
            )
        return tuple(finite(f"{name}[{n!r}]", value[n]) for n in names)
    values = _sequence(name, value, "a sequence of floats")
    if len(values) != len(names):
        raise ValueError(f"{name} must have {len(names)} values {names}, got {len(values)}")
    return tuple(finite(f"{name}[{i}]", v) for i, v in enumerate(values))


def rates(name: str, joints: tuple[str, ...], value: Mapping[str, float] | Sequence[float] | None) -> tuple[float, ...]:
    """``value`` as one float per joint in ``joints`` order: ``None`` is all zeros, a joint a mapping leaves out
    is zero."""
    if value is None:
        return (0.0,) * len(joints)
    if isinstance(value, Mapping):
        _unknown(name, value, joints)
        return tuple(finite(f"{name}[{j!r}]", value.get(j, 0.0)) for j in joints)
    values = _sequence(name, value, "a sequence of floats")
    if len(values) != len(joints):
        raise ValueError(f"{name} must have {len(joints)} values {joints}, got {len(values)}")
    return tuple(finite(f"{name}[{i}]", v) for i, v in enumerate(values))


def per_joint(
    name: str,
    joints: tuple[str, ...],
    value: Any,
    check: Callable[[str, Any], T],
    what: str = "a mapping by joint or one entry per joint",
) -> tuple[T | None, ...]:
    """``value`` (``{joint: entry}``, a joint left out ``None``; or one entry per joint in order) as one entry
    per joint, each ``None`` or ``check(where, entry)``; ``what`` says what ``value`` may be where it is
    neither."""
    if isinstance(value, Mapping):
        _unknown(name, value, joints)
        entries = [value.get(j) for j in joints]
    else:
        if isinstance(value, (str, bytes)) or not isinstance(value, Sequence | np.ndarray):
            raise TypeError(f"{name} must be {what}, got {type(value).__name__}")
        entries = list(value)
        if len(entries) != len(joints):
            raise ValueError(f"{name} must have one entry per joint {joints}, got {len(entries)}")
    return tuple(None if e is None else check(f"{name}[{j!r}]", e) for j, e in zip(joints, entries, strict=True))
