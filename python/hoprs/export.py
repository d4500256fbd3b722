"""The control law for a motor controller: samples at a fixed rate (CSV) or the exact spline pieces (JSON).

A controller that plays samples needs them on its own clock: :func:`to_csv` resamples the motion at ``rate``
samples per second, both ends included, so ``rate * T`` must be a whole number of steps; when it is not the
nearest whole number is used and the rate actually used is returned (the command line says so). A controller
that evaluates the spline itself needs the pieces: :func:`to_json` writes, per control and knot interval, the
coefficients ``(a, b, c, d)`` of ``a + b s + c s^2 + d s^3`` with ``s = t - knots[i]``, exactly as computed
(floats written by ``repr``, which reads back to the same double), with the units and the configuration.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import re
from typing import Any

import numpy as np

from ._hoprs import __version__
from .planning import simulate
from .results import Result, Trajectory

__all__ = ["COLUMNS", "UNITS", "sample_rate", "sampled", "to_csv", "to_json"]

COLUMNS = ("t", "u1", "u2", "psi", "l", "theta")
UNITS = {"t": "s", "u1": "rad/s", "u2": "m/s", "psi": "rad", "l": "m", "theta": "rad"}
CONVENTION = (
    "On knot interval i (knots[i] <= t <= knots[i+1]) each control is a + b*s + c*s^2 + d*s^3 with s = t - knots[i] "
    "in seconds; pieces[i] = [a, b, c, d]. u1 = dpsi/dt, u2 = dl/dt; both are zero at t = knots[0] and "
    "t = knots[-1] (natural cubic splines, zero ends)."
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


def sampled(traj: Trajectory, rate: float) -> tuple[Trajectory, float]:
    """The motion at ``rate`` (or the nearest rate that divides ``T``) and that rate."""
    steps, used = sample_rate(traj.problem.duration, rate)
    return simulate(traj.problem, traj.params, samples=steps + 1), used


def to_csv(traj: Trajectory, rate: float) -> tuple[str, float]:
    """The CSV text ``t,u1,u2,psi,l,theta`` (one header line, then one line per sample) and the rate used."""
    motion, used = sampled(traj, rate)
    table = np.column_stack([motion.t, motion.u, motion.q])
    out = io.StringIO()
    out.write(",".join(COLUMNS) + "\n")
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


def to_json(traj: Trajectory, rate: float | None = None) -> str:
    """The JSON document of the exact control law (see the module docstring); with ``rate``, also the samples
    that :func:`to_csv` gives, so firmware can check its own evaluation."""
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
    if rate is not None:
        motion, used = sampled(traj, rate)
        table = np.column_stack([motion.t, motion.u, motion.q])
        document["samples"] = {"rate": used, "columns": list(COLUMNS), "rows": _plain(table)}
    text = json.dumps(document, indent=1, allow_nan=False)
    # One line per innermost array of numbers (a piece, a sample), so a person can read the file too.
    return re.sub(r"\[[^\[\]{}\"]*\]", lambda m: " ".join(m.group(0).split()), text) + "\n"
