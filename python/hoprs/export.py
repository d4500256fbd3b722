"""The control law for a motor controller: samples at a fixed rate (CSV) or the exact spline pieces (JSON).

A controller that plays samples needs them on its own clock: :func:`to_csv` resamples the motion at ``rate``
samples per second, both ends included, so ``rate * T`` must be a whole number of steps; when it is not the
nearest whole number is used and the rate actually used is returned (the command line says so). A controller
that evaluates the spline itself needs the pieces: :func:`to_json` writes, per control and knot interval, the
coefficients ``(a, b, c, d)`` of ``a + b s + c s^2 + d s^3`` with ``s = t - knots[i]``, exactly as computed
(floats written by ``repr``, which reads back to the same double), with the units and the configuration.

A planar tree's plan (:class:`hoprs.TreeResult`) exports the same way, its joints named as in its MJCF file:
the CSV columns are ``t``, every joint's position, ``theta`` and every joint's rate (``<joint>_rate``), the JSON
document (format ``hoprs-tree-controls``) has one control per joint, by name, and the tree and problem it was
planned for (an infinite mass written as the string ``"inf"``, which JSON's numbers cannot hold).
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import re
from typing import Any, Union

import numpy as np

from ._hoprs import __version__
from .config import Problem
from .planning import simulate
from .results import Result, Trajectory
from .tree import PlanarTree, TreeMotion
from .tree_planning import TreeResult

__all__ = ["COLUMNS", "UNITS", "columns", "sample_rate", "sampled", "to_csv", "to_json", "tree_pieces", "units"]

#: What a control law is exported from: a two-joint robot's plan, or a tree's.
Plan = Union[Trajectory, TreeResult]  # noqa: UP007 (an alias evaluated at import)

COLUMNS = ("t", "u1", "u2", "psi", "l", "theta")
UNITS = {"t": "s", "u1": "rad/s", "u2": "m/s", "psi": "rad", "l": "m", "theta": "rad"}
CONVENTION = (
    "On knot interval i (knots[i] <= t <= knots[i+1]) each control is a + b*s + c*s^2 + d*s^3 with s = t - knots[i] "
    "in seconds; pieces[i] = [a, b, c, d]. u1 = dpsi/dt, u2 = dl/dt; both are zero at t = knots[0] and "
    "t = knots[-1] (natural cubic splines, zero ends)."
)
TREE_CONVENTION = (
    "On knot interval i (knots[i] <= t <= knots[i+1]) each joint's rate is a + b*s + c*s^2 + d*s^3 with "
    "s = t - knots[i] in seconds; controls[joint].pieces[i] = [a, b, c, d]. Every rate is zero at t = knots[0] "
    "and t = knots[-1] (natural cubic splines, zero ends); theta follows from the tree's angular momentum."
)
# The relative slack within which rate * T counts as a whole number of steps.
_WHOLE = 1e-9


def sample_rate(duration: float, rate: float) -> tuple[int, float]:
    """The number of steps of the samples nearest to ``rate`` over ``duration`` (at least 1), and the rate that
    number gives, ``steps / duration``; equal to ``rate`` when ``rate * duration`` is whole."""
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate must be finite and > 0, got {rate}")
    exact = rate * duration
    steps = max(1, round(exact))
    if abs(exact - steps) <= _WHOLE * max(1.0, exact):
        return steps, float(rate)
    return steps, steps / duration


def columns(traj: Plan) -> tuple[str, ...]:
    """The CSV's columns: ``COLUMNS`` for a two-joint robot; for a tree ``t``, its joints by name,
    ``theta`` and each joint's rate ``<joint>_rate`` (a tree whose names make two columns alike is refused)."""
    if not isinstance(traj, TreeResult):
        return COLUMNS
    joints = traj.joints
    names = ("t", *joints, "theta", *(f"{joint}_rate" for joint in joints))
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"the tree's joint names {joints} make columns alike: {twice}")
    return names


def units(traj: Plan) -> dict[str, str]:
    """Each column's unit: a hinge's position in rad and its rate in rad/s, a slide's in m and m/s."""
    if not isinstance(traj, TreeResult):
        return dict(UNITS)
    position = ["m" if kind == "slide" else "rad" for kind in traj.problem.tree.kinds]
    return dict(zip(columns(traj), ["s", *position, "rad", *(f"{unit}/s" for unit in position)], strict=True))


def sampled(traj: Plan, rate: float) -> tuple[Trajectory | TreeMotion, float]:
    """The motion at ``rate`` (or the nearest rate that divides ``T``) and that rate."""
    steps, used = sample_rate(traj.problem.duration, rate)
    if isinstance(traj, TreeResult):
        problem = traj.problem
        start = np.array(problem.values[0])
        motion = problem.tree.simulate(
            traj.params,
            problem.duration,
            start=start,
            momentum=problem.momentum,
            steps=problem.rk4_steps,
            samples=steps + 1,
        )
        return motion, used
    return simulate(traj.problem, traj.params, samples=steps + 1), used


def _table(traj: Plan, rate: float) -> tuple[Any, float]:
    """The samples, one row each in the order of :func:`columns`, and the rate used."""
    motion, used = sampled(traj, rate)
    if isinstance(traj, TreeResult):
        return np.column_stack([motion.t, motion.q, motion.u]), used
    return np.column_stack([motion.t, motion.u, motion.q]), used


def to_csv(traj: Plan, rate: float) -> tuple[str, float]:
    """The CSV text (one header line of :func:`columns`, ``t,u1,u2,psi,l,theta`` for a two-joint robot, then one
    line per sample, floats by ``repr``) and the rate used."""
    table, used = _table(traj, rate)
    out = io.StringIO()
    out.write(",".join(columns(traj)) + "\n")
    for row in table:
        out.write(",".join(repr(float(v)) for v in row) + "\n")
    return out.getvalue(), used


def _plain(value: Any) -> Any:
    """A settings value as JSON (tuples as arrays, dataclasses as objects)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    return value


def _finite(value: Any) -> Any:
    """``value`` as :func:`_plain` gives it, an infinite float as the string ``"inf"`` or ``"-inf"``."""
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if isinstance(value, list):
        return [_finite(v) for v in value]
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    return value


def tree_pieces(result: TreeResult) -> Any:
    """Each joint's rate as cubic pieces, ``(k, N, 4)``: row ``[j, i]`` is ``(a, b, c, d)`` of joint ``j`` on
    knot interval ``i``, as the core's natural spline computes them (the same spline as a two-joint robot's
    controls, whose pieces the core gives)."""
    problem = result.problem
    per = problem.intervals - 1
    basis = Problem(duration=problem.duration, intervals=problem.intervals)
    pieces = []
    for j in range(len(result.joints)):
        values = np.r_[result.params[j * per : (j + 1) * per], np.zeros(per)]
        pieces.append(simulate(basis, values, samples=2).u_pieces[0])
    return np.stack(pieces)


def _tree_document(result: TreeResult) -> dict[str, Any]:
    """The JSON document of a tree's control law, without samples."""
    problem = result.problem
    start, target, ranges = problem.values
    names = (*result.joints, "theta")
    unit = units(result)
    pieces = tree_pieces(result)
    tree: PlanarTree = problem.tree
    return {
        "format": "hoprs-tree-controls",
        "format_version": 1,
        "hoprs_version": __version__,
        "joints": list(result.joints),
        "kinds": list(tree.kinds),
        "units": unit,
        "convention": TREE_CONVENTION,
        "duration": problem.duration,
        "knots": _plain(np.linspace(0.0, problem.duration, problem.intervals + 1)),
        "controls": {
            joint: {"unit": unit[f"{joint}_rate"], "pieces": _plain(pieces[j])} for j, joint in enumerate(result.joints)
        },
        "params": _plain(result.params),
        "start": dict(zip(names, start, strict=True)),
        "target": dict(zip(names, target, strict=True)),
        "final_state": dict(zip(names, _plain(result.final_state), strict=True)),
        "energy": result.energy,
        "configuration": {
            "problem": {
                "duration": problem.duration,
                "intervals": problem.intervals,
                "momentum": problem.momentum,
                "rk4_steps": problem.rk4_steps,
                "ranges": {joint: _plain(span) for joint, span in zip(result.joints, ranges, strict=True)},
                **{
                    name: dict(zip(result.joints, bounds, strict=True))
                    for name, bounds in zip(("speed", "acceleration"), problem.bounds, strict=True)
                },
            },
            "tree": _finite(_plain(tree)),
        },
    }


def to_json(traj: Plan, rate: float | None = None) -> str:
    """The JSON document of the exact control law (see the module docstring); with ``rate``, also the samples
    that :func:`to_csv` gives, so firmware can check its own evaluation."""
    document = _tree_document(traj) if isinstance(traj, TreeResult) else _document(traj)
    if rate is not None:
        table, used = _table(traj, rate)
        document["samples"] = {"rate": used, "columns": list(columns(traj)), "rows": _plain(table)}
    text = json.dumps(document, indent=1, allow_nan=False)
    # One line per innermost array of numbers (a piece, a sample), so a person can read the file too.
    return re.sub(r"\[[^\[\]{}\"]*\]", lambda m: " ".join(m.group(0).split()), text) + "\n"


def _document(traj: Trajectory) -> dict[str, Any]:
    """The JSON document of a two-joint robot's control law, without samples."""
    configuration: dict[str, Any] = {"problem": _plain(traj.problem)}
    if isinstance(traj, Result):
        configuration.update(swarm=_plain(traj.swarm), seed=traj.seed)
    document: dict[str, Any] = {
        "format": "hoprs-controls",
        "format_version": 1,
        "hoprs_version": __version__,
        "units": UNITS,
        "convention": CONVENTION,
        "duration": traj.problem.duration,
        "knots": _plain(traj.knots),
        "controls": {
            name: {"unit": UNITS[name], "pieces": _plain(traj.u_pieces[c])} for c, name in enumerate(("u1", "u2"))
        },
        "params": _plain(traj.params),
        "start": _plain(traj.problem.start),
        "target": _plain(traj.problem.target),
        "final_state": _plain(traj.final_state),
        "energy": traj.energy,
        "configuration": configuration,
    }
    return document
