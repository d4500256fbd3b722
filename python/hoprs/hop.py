"""The hop's flight time, ``T = 2 v / g``, and the checks of a positive (or non-negative) number: arithmetic
only, so that every module may use it."""

from __future__ import annotations

import math
import numbers
from typing import Any

__all__ = ["flight_time"]


def checked_positive(name: str, value: Any) -> float:
    """``value`` as a finite float ``> 0``; ``TypeError`` for a non-number (``bool`` included), ``ValueError``
    otherwise, both naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a float, got {type(value).__name__}")
    number = float(value)
    if not (math.isfinite(number) and number > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return number


def checked_nonnegative(name: str, value: Any) -> float:
    """``value`` as a finite float ``>= 0``; ``TypeError`` for a non-number (``bool`` included), ``ValueError``
    otherwise, both naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a float, got {type(value).__name__}")
    number = float(value)
    if not (math.isfinite(number) and number >= 0):
        raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
    return number


def flight_time(takeoff_speed: float, gravity: float = 9.81) -> float:
    """The time of flight ``T = 2 v / g`` of a hop that leaves the ground at vertical speed ``takeoff_speed``
    [m/s] under ``gravity`` [m/s^2] (any value > 0: a small one for microgravity), landing at the height it
    took off from. Use it as ``Problem(duration=flight_time(v))``. Either not finite and > 0 raises
    ``ValueError`` (``TypeError`` for a non-number), naming it."""
    return 2.0 * checked_positive("takeoff_speed", takeoff_speed) / checked_positive("gravity", gravity)
