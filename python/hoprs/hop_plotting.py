"""The figure of a run of hops (:class:`hoprs.mujoco_hop.Hops`): the body's path over the floor, its angle and
the leg's against time with each touchdown's targets, and each touchdown's errors.

Built as :mod:`hoprs.plotting`'s are (matplotlib's ``Figure`` without pyplot, an optional extra:
``pip install 'hoprs[plot]'``)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .plotting import new_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .mujoco_hop import Hops

__all__ = ["hops_figure"]


def hops_figure(run: Hops) -> Figure:
    """Three panels: the body's height against its forward position (stances shaded where the foot is down);
    the body's angle ``theta`` and the leg's angle ``theta + psi`` [deg] against time, each touchdown's
    targets starred; and each hop's touchdown errors of both angles [deg], within the +-0.5 deg band."""
    figure = new_figure(7.0, 7.2)
    path, angles, errors = figure.subplots(3, 1)
    down = np.asarray(run.contact)
    path.plot(run.x, run.z, color="C0", linewidth=1.4)
    path.plot(run.x[down], run.z[down], ".", color="C3", markersize=2, label="stance")
    path.set_xlabel("body x [m]")
    path.set_ylabel("body z [m]")
    path.legend(loc="lower right", fontsize=8)
    path.grid(alpha=0.3)
    angles.plot(run.t, np.degrees(run.theta), color="C0", linewidth=1.2, label="theta (body)")
    angles.plot(run.t, np.degrees(run.phi), color="C1", linewidth=1.2, label="theta + psi (leg)")
    for h in run.hops:
        at = h.takeoff + h.flight_time
        angles.plot([at], [math.degrees(h.target[2])], "*", color="C0", markersize=8)
        angles.plot([at], [math.degrees(h.target[0] + h.target[2])], "*", color="C1", markersize=8)
    angles.set_xlabel("t [s]")
    angles.set_ylabel("angle [deg]")
    angles.legend(loc="best", fontsize=8)
    angles.grid(alpha=0.3)
    numbers = [h.number for h in run.hops]
    errors.axhspan(-0.5, 0.5, color="C2", alpha=0.12, label="+-0.5 deg")
    errors.plot(numbers, [math.degrees(h.body_angle_error) for h in run.hops], "o-", color="C0", label="theta")
    errors.plot(numbers, [math.degrees(h.leg_angle_error) for h in run.hops], "s-", color="C1", label="leg angle")
    errors.set_xlabel("hop")
    errors.set_ylabel("touchdown error [deg]")
    errors.legend(loc="best", fontsize=8)
    errors.grid(alpha=0.3)
    figure.suptitle(
        f"{len(run.hops)} hops in MuJoCo at {run.desired_speed:+.2f} m/s asked, every flight planned by hoprs"
    )
    return figure
