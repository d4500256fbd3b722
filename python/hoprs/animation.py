"""The robot in the plane: a filmstrip of poses (PNG) and an animation of the motion (GIF).

The drawing follows the model of Sec. 2: the body, a rectangle about the hip, turns by ``theta``
(counter-clockwise positive); the leg leaves the hip at ``psi`` from the body's downward axis, its upper part
of length ``d`` and its extension ``l`` drawn apart, and ends in the foot mass ``m``. The body's size is only
a picture (the model knows only its inertia). The GIF is written by matplotlib's Pillow writer (the ``plot``
extra), at a low dpi and ~50 frames so it stays a few hundred kB at most.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .planning import simulate
from .plotting import DPI, new_figure, require, save

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .results import Trajectory

__all__ = ["BODY", "animate", "pose", "snapshots_figure"]

BODY = (0.9, 0.36)  # drawn width and height of the body [m]


def pose(robot: Any, q: np.ndarray[Any, Any]) -> dict[str, np.ndarray[Any, Any]]:
    """Points of the robot at configuration ``q = (psi, l, theta)``: the body's corners (4, 2), the knee
    (end of the upper leg), the foot, and the tip of the body's "up" arrow, all with the hip at the origin."""
    psi, extension, theta = (float(v) for v in q)
    w, h = BODY
    rotation = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    corners = np.array([[-w / 2, -h / 2], [w / 2, -h / 2], [w / 2, h / 2], [-w / 2, h / 2]]) @ rotation.T
    leg = np.array([math.sin(theta + psi), -math.cos(theta + psi)])
    return {
        "body": corners,
        "knee": robot.upper_leg * leg,
        "foot": (robot.upper_leg + extension) * leg,
        "up": rotation @ np.array([0.0, h / 2 + 0.25]),
    }


class _Robot:
    """The artists of one drawn robot, moved by :meth:`update`."""

    def __init__(self, ax: Axes, traj: Trajectory) -> None:
        patches = require("matplotlib.patches")
        self.robot = traj.problem.robot
        self.body = patches.Polygon(np.zeros((4, 2)), closed=True, facecolor="#9ecae1", edgecolor="#08519c", lw=1.5)
        ax.add_patch(self.body)
        (self.up,) = ax.plot([], [], color="#08519c", lw=1.2)
        (self.upper,) = ax.plot([], [], color="0.15", lw=4.0, solid_capstyle="round")
        (self.extension,) = ax.plot([], [], color="0.45", lw=2.2, solid_capstyle="round")
        (self.foot,) = ax.plot([], [], "o", color="C3", markersize=9, zorder=5)
        (self.hip,) = ax.plot([0.0], [0.0], "o", color="k", markersize=4, zorder=6)

    def update(self, q: np.ndarray[Any, Any]) -> None:
        p = pose(self.robot, q)
        self.body.set_xy(p["body"])
        self.up.set_data([0.0, p["up"][0]], [0.0, p["up"][1]])
        self.upper.set_data([0.0, p["knee"][0]], [0.0, p["knee"][1]])
        self.extension.set_data([p["knee"][0], p["foot"][0]], [p["knee"][1], p["foot"][1]])
        self.foot.set_data([p["foot"][0]], [p["foot"][1]])


def _stage(ax: Axes, traj: Trajectory, reach: float) -> None:
    """Fixed axes, the world's vertical for reference and the foot's whole path, faint."""
    feet = np.array([pose(traj.problem.robot, q)["foot"] for q in traj.q])
    ax.plot(feet[:, 0], feet[:, 1], color="C3", alpha=0.25, lw=1.0)
    ax.axvline(0.0, color="0.8", lw=0.8, ls="--", zorder=0)
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-reach, 0.8 * reach)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def _reach(traj: Trajectory) -> float:
    return float(traj.problem.two_joint_robot.upper_leg + max(float(np.max(np.abs(traj.q[:, 1]))), BODY[0] / 2) + 0.25)


def _caption(t: float, q: np.ndarray[Any, Any]) -> str:
    return f"t = {t:4.2f} s   θ = {math.degrees(q[2]):+5.1f}°\nψ = {math.degrees(q[0]):+5.1f}°   l = {q[1]:.3f} m"


def snapshots_figure(traj: Trajectory, count: int = 6) -> Figure:
    """The robot at ``count`` equally spaced times, side by side."""
    frames = simulate(traj.problem, traj.params, samples=count)
    figure = new_figure(2.0 * count, 2.6)
    axes = figure.subplots(1, count)
    reach = _reach(traj)
    for ax, t, q in zip(np.atleast_1d(axes), frames.t, frames.q, strict=True):
        _stage(ax, traj, reach)
        _Robot(ax, traj).update(q)
        ax.set_title(_caption(float(t), q), fontsize=8)
    figure.suptitle("The robot over the motion (body blue, its up-axis as a line; leg grey; foot mass red)")
    return figure


def animate(traj: Trajectory, path: str | Path, *, frames: int = 50, dpi: int = 60) -> Path:
    """Writes a GIF of the motion to ``path``: ``frames`` poses over ``[0, T]``, played in real time."""
    require("PIL")
    writer_class = require("matplotlib.animation").PillowWriter
    motion = simulate(traj.problem, traj.params, samples=frames)
    figure = new_figure(4.0, 4.0)
    ax = figure.subplots()
    _stage(ax, traj, _reach(traj))
    robot = _Robot(ax, traj)
    title = ax.set_title("", fontsize=10)
    writer = writer_class(fps=(frames - 1) / traj.problem.duration)
    with writer.saving(figure, str(path), dpi):
        for t, q in zip(motion.t, motion.q, strict=True):
            robot.update(q)
            title.set_text(_caption(float(t), q))
            writer.grab_frame()
    return Path(path)


def write_snapshots(traj: Trajectory, path: str | Path) -> Path:
    """Writes :func:`snapshots_figure` as a PNG."""
    return save(snapshots_figure(traj), path, dpi=DPI)
