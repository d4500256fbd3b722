"""Figures of a motion: the paper's Fig. 2 (configuration), Fig. 3 (controls) and the swarm's convergence.

matplotlib is an optional extra (``pip install 'hoprs[plot]'``): it is imported only when a figure is made, and
its absence is a :class:`MissingDependency` that says what to install. Figures are built on
``matplotlib.figure.Figure`` directly, never through pyplot, so nothing depends on a GUI backend or global state.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .mujoco import Flight
    from .results import Result, Trajectory

__all__ = [
    "MissingDependency",
    "configuration_figure",
    "controls_figure",
    "convergence_figure",
    "flight_figure",
    "new_figure",
    "save",
]

DPI = 110
_LINE: dict[str, Any] = {"color": "C0", "linewidth": 1.8}
_TARGET: dict[str, Any] = {"color": "C3", "linestyle": "--", "linewidth": 1.0}


class MissingDependency(ImportError):
    """An optional dependency of a figure is not installed."""


def require(module: str, extra: str = "plot") -> Any:
    """Imports ``module`` or raises :class:`MissingDependency` naming the extra that brings it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingDependency(
            f"figures need {module.split('.')[0]}, which is not installed: pip install 'hoprs[{extra}]'"
        ) from None


def new_figure(width: float, height: float) -> Figure:
    """An Agg-rendered figure, independent of pyplot."""
    figure: Figure = require("matplotlib.figure").Figure(figsize=(width, height), layout="constrained")
    return figure


def save(figure: Figure, path: str | Path, dpi: int = DPI) -> Path:
    """Writes ``figure`` as a PNG to ``path``."""
    figure.savefig(path, dpi=dpi, format="png")
    return Path(path)


def _knots(axes: Axes, knots: np.ndarray[Any, Any]) -> None:
    for t in knots:
        axes.axvline(t, color="0.85", linewidth=0.8, zorder=0)


def _limit_lines(axes: Axes, bounds: tuple[float, float] | None, label: str) -> None:
    if bounds is not None:
        for k, bound in enumerate(bounds):
            axes.axhline(bound, color="0.4", linestyle=":", linewidth=1.0, label=label if k == 0 else None)


def configuration_figure(traj: Trajectory) -> Figure:
    """Fig. 2: ``psi``, ``l`` and ``theta`` against time, with the start and the target marked, and the hip and
    leg limits that are set drawn as lines."""
    problem = traj.problem
    figure = new_figure(6.4, 6.0)
    axes = figure.subplots(3, 1, sharex=True)
    labels = (r"$\psi$ [rad]  leg angle", r"$l$ [m]  leg extension", r"$\theta$ [rad]  body angle")
    for i, (ax, label) in enumerate(zip(axes, labels, strict=True)):
        _knots(ax, traj.knots)
        ax.plot(traj.t, traj.q[:, i], **_LINE, label="planned")
        ax.axhline(problem.target[i], **_TARGET, label="target")
        ax.plot([problem.duration], [problem.target[i]], "*", color="C3", markersize=13, clip_on=False, zorder=5)
        ax.plot([0.0], [problem.start[i]], "o", color="k", markersize=5, clip_on=False, zorder=5, label="start")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for i, name in ((0, "hip"), (1, "leg")):
        _limit_lines(axes[i], getattr(problem.two_joint_robot.limits, name), f"{name} limit")
    axes[0].legend(loc="best", fontsize=8)
    axes[1].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    axes[-1].set_xlim(0.0, problem.duration)
    error = f"{traj.final_error:.1e}"
    figure.suptitle(f"Fig. 2: configuration q(t) (final error {error}, knots in grey)")
    return figure


def _knot_values(traj: Trajectory) -> np.ndarray[Any, Any]:
    """u at every knot, (2, N + 1): each piece's constant term, and the last piece's value at its end."""
    pieces = traj.u_pieces
    h = np.diff(traj.knots)[-1]
    end = pieces[:, -1] @ np.array([1.0, h, h * h, h**3])
    return np.concatenate([pieces[:, :, 0], end[:, None]], axis=1)


def _slopes(traj: Trajectory) -> np.ndarray[Any, Any]:
    """``du/dt`` of both controls at the samples, (n, 2), exactly from the cubic pieces."""
    knots = traj.knots
    i = np.clip(np.searchsorted(knots, traj.t, side="right") - 1, 0, len(knots) - 2)
    s = traj.t - knots[i]
    p = traj.u_pieces[:, i]  # (2, n, 4)
    return (p[..., 1] + 2.0 * p[..., 2] * s + 3.0 * p[..., 3] * s * s).T


def controls_figure(traj: Trajectory) -> Figure:
    """Fig. 3: the controls ``u1 = dpsi/dt`` and ``u2 = dl/dt`` against time, the knot values marked, and the
    pinned zero ends shown as open squares on the zero line, and the speed limits that are set as lines; with
    an acceleration limit, ``du/dt`` and its limits below."""
    limits = traj.problem.two_joint_robot.limits
    accelerations = limits.acceleration is not None and traj.u_pieces.shape[1] > 0
    figure = new_figure(6.4, 8.4 if accelerations else 4.6)
    axes = figure.subplots(4 if accelerations else 2, 1, sharex=True)
    at_knots = _knot_values(traj)
    labels = (r"$u_1 = \dot\psi$ [rad/s]", r"$u_2 = \dot l$ [m/s]")
    for c, (ax, label) in enumerate(zip(axes[:2], labels, strict=True)):
        _knots(ax, traj.knots)
        ax.axhline(0.0, color="0.3", linewidth=0.8)
        ax.plot(traj.t, traj.u[:, c], **_LINE, label="natural cubic spline")
        ax.plot(traj.knots[1:-1], at_knots[c, 1:-1], "o", color="C1", markersize=6, label="free knot values")
        ends = traj.knots[[0, -1]]
        ax.plot(ends, at_knots[c, [0, -1]], "s", mfc="none", color="C3", ms=9, clip_on=False, zorder=5, label="u = 0")
        speed = limits.pair("speed")
        _limit_lines(ax, None if speed is None else (-speed[c], speed[c]), "speed limit")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    if accelerations:
        slopes = _slopes(traj)
        bounds = limits.pair("acceleration")
        assert bounds is not None
        for c, label in enumerate((r"$\dot u_1$ [rad/s$^2$]", r"$\dot u_2$ [m/s$^2$]")):
            ax = axes[2 + c]
            _knots(ax, traj.knots)
            ax.axhline(0.0, color="0.3", linewidth=0.8)
            ax.plot(traj.t, slopes[:, c], **_LINE, label="du/dt")
            _limit_lines(ax, (-bounds[c], bounds[c]), "acceleration limit")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        axes[2].legend(loc="best", fontsize=8)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    axes[-1].set_xlim(traj.knots[0], traj.knots[-1])
    figure.suptitle(f"Fig. 3: controls u(t) (energy {traj.energy:.4g}, zero at both ends)")
    return figure


def convergence_figure(result: Result) -> Figure:
    """The best cost after each swarm iteration, on a log scale."""
    figure = new_figure(6.4, 3.6)
    ax = figure.subplots()
    history = np.asarray(result.history)
    if history.size:
        iterations = np.arange(1, history.size + 1)
        ax.semilogy(iterations, np.maximum(history, np.finfo(float).tiny), **_LINE, label="best cost of the swarm")
        polished = " after the polish" if getattr(result, "polished", False) else ""
        ax.axhline(result.cost, **_TARGET, label=f"result cost {result.cost:.4g}{polished}")
        ax.set_xlim(1, max(history.size, 2))
        ax.legend(loc="best", fontsize=8)
    else:
        ax.text(0.5, 0.5, "no iterations", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("iteration")
    ax.set_ylabel("J (Eq. 6)")
    ax.grid(alpha=0.3, which="both")
    figure.suptitle(f"Convergence: {result.evaluations} evaluations" + (" (stopped early)" if result.stopped else ""))
    return figure


def flight_figure(flight: Flight) -> Figure:
    """A flight in MuJoCo (:func:`hoprs.mujoco.fly`): ``psi``, ``l`` and ``theta`` of the first plan, of that
    plan flown open loop and of the closed loop, with the target; below, each flight's ``theta`` less the
    first plan's, where the open loop drifts away and the closed loop is brought back."""
    figure = new_figure(6.4, 7.6)
    axes = figure.subplots(4, 1, sharex=True)
    labels = (r"$\psi$ [rad]", r"$l$ [m]", r"$\theta$ [rad]")
    for i, (ax, label) in enumerate(zip(axes[:3], labels, strict=True)):
        ax.plot(flight.t, flight.planned[:, i], color="0.55", linewidth=2.6, label="planned")
        ax.plot(flight.t, flight.open_loop_q[:, i], color="C1", linewidth=1.3, label="open loop (MuJoCo)")
        ax.plot(flight.t, flight.q[:, i], color="C0", linewidth=1.3, label="closed loop (MuJoCo)")
        ax.axhline(flight.target[i], **_TARGET, label="target")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[2].legend(loc="best", fontsize=8)
    deviation = axes[3]
    deviation.plot(flight.t, np.degrees(flight.open_loop_q[:, 2] - flight.planned[:, 2]), color="C1", label="open loop")
    deviation.plot(flight.t, np.degrees(flight.q[:, 2] - flight.planned[:, 2]), color="C0", label="closed loop")
    deviation.axhline(0.0, color="0.4", linewidth=0.8)
    deviation.set_ylabel(r"$\theta - \theta_{plan}$ [deg]")
    deviation.grid(alpha=0.3)
    deviation.legend(loc="best", fontsize=8)
    deviation.set_xlabel("t [s]")
    deviation.set_xlim(0.0, float(flight.t[-1]))
    figure.suptitle(
        f"theta lands {np.degrees(flight.open_loop_theta_error):+.2f} deg off open loop, "
        f"{np.degrees(flight.theta_error):+.3f} deg closed loop"
    )
    return figure
