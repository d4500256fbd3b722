"""The joints' servos as the closed loop sees them: a first-order lag ``p' = (c - p) / tau`` from the position
command ``c`` to the joint's position ``p``, and the lag ``tau`` fitted to what the robot measures.

A lag known to the planner is led by the command ``c = r + tau r'``, under which the joint follows the planned
``r`` itself (the lag's exact inverse). A lag believed ``tau_b`` where it is ``tau`` leaves the joint ``e`` off the
plan with ``tau e' = (tau_b - tau) r' - e``: on a 0.4 s hop whose hip turns at 5 rad/s, a lag of 10 ms believed
as 8 ms keeps the hip 1e-2 rad behind and lands it 6e-3 off (``examples/heavy_thigh.xml``). Each tick measures
``p``, ``p'`` and knows the command in force, so ``tau p' = c - p`` is one linear equation in ``tau`` per joint and
tick; their least-squares solution, with the believed lag as a prior worth :data:`PRIOR_WEIGHT`, is the lag the
next commands lead by (the same landing: 5e-4 rad off, the lag fitted within 1% after 0.1 s).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["PRIOR_WEIGHT", "LagFit"]

Array = npt.NDArray[np.float64]

#: The believed lag's weight in the fit, in the units of the data's ``sum p'^2 dt``: as much as 10 ms of a joint
#: moving at 1 rad/s (or m/s). A joint at rest says nothing of its lag, so the believed lag stands until the
#: joints move; at the hop's 5 rad/s one 2 ms tick outweighs it five times.
PRIOR_WEIGHT = 1e-2


class LagFit:
    """Least-squares fit of each joint's first-order lag from ticks of ``(command, position, rate)``, starting
    from the ``believed`` lag [s] (the same for every joint)."""

    def __init__(self, believed: float, joints: int = 2) -> None:
        self.believed = believed
        self._moments = np.zeros((2, joints))

    @property
    def lags(self) -> Array:
        """Each joint's lag [s] fitted so far (the believed lag before any motion), never negative."""
        cross, square = self._moments
        out: Array = np.maximum((PRIOR_WEIGHT * self.believed + cross) / (PRIOR_WEIGHT + square), 0.0)
        return out

    def add(self, dt: float, command: Array, position: Array, rate: Array) -> None:
        """One tick's equations ``tau rate = command - position``, each weighted by the time ``dt`` [s] it
        stands for."""
        self._moments[0] += dt * rate * (command - position)
        self._moments[1] += dt * rate**2
