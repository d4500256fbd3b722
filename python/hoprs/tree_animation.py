"""A planar tree in the plane: a filmstrip of poses (PNG) and an animation of its planned motion (GIF), every
link drawn from the tree's kinematics (:meth:`hoprs.PlanarTree.positions`).

The picture is MuJoCo's x-z plane as seen with x to the right and z up, the system's centre of mass fixed at
the origin (in flight it falls, but does not move relative to the falling frame) and the base turned by
``theta`` about +y, as MuJoCo turns it. A link is drawn as a bone from the joint that carries it to its centre of
mass and on to each joint it carries; a link that carries none as a uniform rod, its far end as far beyond its
centre of mass as its joint is before it. A slide's stroke runs from where its link's centre of mass is at
``r_j = 0`` to where it is. Centres of mass are dots whose area grows with the mass; the base's "up" (+z) is a
line. The masses and inertias are the model's; the drawn shapes are only a picture of them. The GIF is written
by matplotlib's Pillow writer (the ``plot`` extra), at a low dpi and ~50 frames as :mod:`hoprs.animation`'s.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .plotting import DPI, new_figure, require, save

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .tree import PlanarTree, TreeMotion
    from .tree_planning import TreeResult

__all__ = ["animate_tree", "tree_pose", "tree_snapshots_figure", "write_tree_snapshots"]

Points = np.ndarray[Any, Any]
#: Length of the base's "up" line from its centre of mass, in units of the farthest drawn point from it.
_UP = 0.5


def tree_pose(tree: PlanarTree, q: Points) -> dict[str, Any]:
    """The drawing of ``tree`` at ``q = (r_1, ..., r_k, theta)`` in the picture's ``(x, z)``, the centre of mass
    at the origin: ``"centres"`` ``(k + 1, 2)`` (the base first), ``"joints"`` ``(k, 2)``, ``"bones"`` (a list
    of ``(2, 2)`` segments of the links, a hinge's link from its joint), ``"strokes"`` (the slides' segments)
    and ``"up"``, the base's +z from its centre of mass."""
    k = len(tree.joints)
    centres, _, points = tree.positions(np.asarray(q[:k], dtype=np.float64))
    masses = np.asarray(tree.masses, dtype=np.float64)
    finite = np.isfinite(masses)
    if not finite.all():
        # An infinitely heavy base holds the centre of mass at its own.
        origin = centres[0]
    else:
        origin = (masses[:, None] * centres).sum(axis=0) / masses.sum()
    theta = float(q[k])
    turn = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])

    def picture(p: Points) -> Points:
        zx: Points = (np.atleast_2d(p) - origin) @ turn.T
        xz: Points = zx[:, ::-1]  # (z, x) -> (x, z)
        return xz

    drawn_centres, drawn_joints = picture(centres), picture(points)
    children: dict[int, list[int]] = {link: [] for link in range(k + 1)}
    for j, parent in enumerate(tree.parents):
        children[0 if parent is None else int(parent) + 1].append(j)
    bones, strokes = [], []
    for link in range(k + 1):
        centre = drawn_centres[link]
        for j in children[link]:
            bones.append(np.array([centre, drawn_joints[j]]))
        if link == 0:
            continue
        joint = drawn_joints[link - 1]
        if tree.kinds[link - 1] == "slide":
            strokes.append(np.array([joint, centre]))
        elif not children[link]:
            bones.append(np.array([joint, 2.0 * centre - joint]))
        else:
            bones.append(np.array([joint, centre]))
    size = float(np.linalg.norm(np.concatenate([drawn_centres, drawn_joints]) - drawn_centres[0], axis=1).max())
    up = drawn_centres[0] + _UP * max(size, 1e-3) * np.array([math.sin(theta), math.cos(theta)])
    return {"centres": drawn_centres, "joints": drawn_joints, "bones": bones, "strokes": strokes, "up": up}


class _Tree:
    """The artists of one drawn tree, moved by :meth:`update`."""

    def __init__(self, ax: Axes, tree: PlanarTree) -> None:
        self.tree = tree
        masses = np.asarray(tree.masses, dtype=np.float64)
        finite = np.where(np.isfinite(masses), masses, np.nan)
        heaviest = float(np.nanmax(finite)) if np.isfinite(finite).any() else 1.0
        sizes = np.where(np.isfinite(finite), 20.0 + 160.0 * np.nan_to_num(finite) / max(heaviest, 1e-12), 200.0)
        pose = tree_pose(tree, np.zeros(len(tree.joints) + 1))
        self.bones = [ax.plot([], [], color="0.15", lw=3.0, solid_capstyle="round")[0] for _ in pose["bones"]]
        self.strokes = [ax.plot([], [], color="0.55", lw=2.0, solid_capstyle="round")[0] for _ in pose["strokes"]]
        (self.up,) = ax.plot([], [], color="#08519c", lw=1.2)
        colours = ["#9ecae1"] + ["C3"] * len(tree.joints)
        self.centres = ax.scatter(np.zeros(len(masses)), np.zeros(len(masses)), s=sizes, c=colours, zorder=5)
        self.centres.set_edgecolor(["#08519c"] + ["0.2"] * len(tree.joints))
        (self.joints,) = ax.plot([], [], "o", color="k", markersize=3.5, zorder=6)

    def update(self, q: Points) -> None:
        pose = tree_pose(self.tree, q)
        for line, segment in zip([*self.bones, *self.strokes], [*pose["bones"], *pose["strokes"]], strict=True):
            line.set_data(segment[:, 0], segment[:, 1])
        base = pose["centres"][0]
        self.up.set_data([base[0], pose["up"][0]], [base[1], pose["up"][1]])
        self.centres.set_offsets(pose["centres"])
        self.joints.set_data(pose["joints"][:, 0], pose["joints"][:, 1])


def _motion(result: TreeResult, samples: int) -> TreeMotion:
    problem = result.problem
    return problem.tree.simulate(
        result.params,
        problem.duration,
        start=np.array(problem.values[0]),
        momentum=problem.momentum,
        steps=problem.rk4_steps,
        samples=samples,
    )


def _stage(ax: Axes, reach: float) -> None:
    ax.axvline(0.0, color="0.8", lw=0.8, ls="--", zorder=0)
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-reach, reach)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def _reach(tree: PlanarTree, motion: TreeMotion) -> float:
    """Half the side of a square that holds every drawn point of the motion, with a margin."""
    farthest = 0.0
    for q in motion.q:
        pose = tree_pose(tree, q)
        drawn = [pose["centres"], pose["joints"], pose["up"][None, :], *pose["bones"]]
        farthest = max(farthest, float(np.abs(np.concatenate(drawn)).max()))
    return 1.15 * farthest + 1e-3


def _caption(tree: PlanarTree, t: float, q: Points) -> str:
    """The time, ``theta`` and every joint (a hinge in degrees, a slide in m), two joints a line."""
    values = [
        f"{name} {q[j]:+.3f} m" if kind == "slide" else f"{name} {math.degrees(q[j]):+.0f}°"
        for j, (name, kind) in enumerate(zip(tree.joints, tree.kinds, strict=True))
    ]
    lines = [f"t = {t:4.2f} s   θ = {math.degrees(q[-1]):+5.1f}°"]
    lines += ["   ".join(values[i : i + 2]) for i in range(0, len(values), 2)]
    return "\n".join(lines)


def tree_snapshots_figure(result: TreeResult, count: int = 6) -> Figure:
    """The tree at ``count`` equally spaced times of ``result``'s motion, side by side, each captioned with
    the time, ``theta`` and every joint by name."""
    tree = result.problem.tree
    frames = _motion(result, count)
    reach = _reach(tree, _motion(result, 41))
    rows = 1 + math.ceil(len(tree.joints) / 2)
    figure = new_figure(2.0 * count, 2.3 + 0.18 * rows)
    axes = np.atleast_1d(figure.subplots(1, count))
    for ax, t, q in zip(axes, frames.t, frames.q, strict=True):
        _stage(ax, reach)
        _Tree(ax, tree).update(q)
        ax.set_title(_caption(tree, float(t), q), fontsize=6.5)
    figure.suptitle(
        f"The tree over the motion ({', '.join(tree.joints)}; base blue, its up-axis a line; centres of mass red)",
        fontsize=9,
    )
    return figure


def animate_tree(result: TreeResult, path: str | Path, *, frames: int = 50, dpi: int = 60) -> Path:
    """Writes a GIF of ``result``'s motion to ``path``: ``frames`` poses over ``[0, T]``, played in real
    time."""
    require("PIL")
    writer_class = require("matplotlib.animation").PillowWriter
    tree = result.problem.tree
    motion = _motion(result, frames)
    figure = new_figure(4.0, 4.3)
    ax = figure.subplots()
    _stage(ax, _reach(tree, _motion(result, 41)))
    drawn = _Tree(ax, tree)
    title = ax.set_title("", fontsize=8)
    writer = writer_class(fps=(frames - 1) / result.problem.duration)
    with writer.saving(figure, str(path), dpi):
        for t, q in zip(motion.t, motion.q, strict=True):
            drawn.update(q)
            title.set_text(_caption(tree, float(t), q))
            writer.grab_frame()
    return Path(path)


def write_tree_snapshots(result: TreeResult, path: str | Path) -> Path:
    """Writes :func:`tree_snapshots_figure` as a PNG."""
    return save(tree_snapshots_figure(result), path, dpi=DPI)
