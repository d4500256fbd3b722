"""The two entry points: plan a motion (:func:`optimize`) and evaluate given knot values (:func:`simulate`)."""

from __future__ import annotations

import numbers
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _hoprs
from .config import Problem, Swarm
from .results import Result, Trajectory

__all__ = ["optimize", "simulate"]

Callback = Callable[[int, float], Any]


def _checked_int(name: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an int, got {type(value).__name__}")
    number = int(value)
    if not low <= number <= high:
        raise ValueError(f"{name} must be in [{low}, {high}], got {number}")
    return number


def optimize(
    problem: Problem | None = None,
    swarm: Swarm | None = None,
    *,
    seed: int = 0,
    samples: int = 201,
    callback: Callback | None = None,
    callback_every: int = 10,
    parallel: bool = True,
) -> Result:
    """Plans a minimum-energy motion for ``problem`` with the particle swarm ``swarm``.

    With no arguments this is the paper's Sec. 5 experiment. ``seed`` fixes the swarm's random stream: the
    same seed gives a bit-identical result at any thread count. ``callback(iteration, best_cost)`` is called
    every ``callback_every`` iterations from the calling thread; returning ``False`` stops the run early.
    The motion is sampled at ``samples`` equally spaced times. The GIL is released while the core runs and
    Ctrl-C raises ``KeyboardInterrupt``.
    """
    problem = Problem() if problem is None else problem
    swarm = Swarm() if swarm is None else swarm
    if not isinstance(problem, Problem):
        raise TypeError(f"problem must be a hoprs.Problem, got {type(problem).__name__}")
    if not isinstance(swarm, Swarm):
        raise TypeError(f"swarm must be a hoprs.Swarm, got {type(swarm).__name__}")
    seed = _checked_int("seed", seed, 0, 2**64 - 1)
    samples = _checked_int("samples", samples, 2, 10_000_000)
    callback_every = _checked_int("callback_every", callback_every, 1, 2**31)
    if callback is not None and not callable(callback):
        raise TypeError(f"callback must be callable, got {type(callback).__name__}")
    started = time.perf_counter()
    raw = _hoprs.optimize(
        problem,
        swarm,
        seed=seed,
        parallel=bool(parallel),
        callback=callback,
        callback_every=callback_every,
        samples=samples,
    )
    return Result.from_run(problem, swarm, seed, raw, time.perf_counter() - started)


def simulate(problem: Problem, params: npt.ArrayLike, *, samples: int = 201) -> Trajectory:
    """Integrates ``problem`` for the knot values ``params`` (length ``D = 2 (N - 1)``) and returns the motion,
    with ``samples`` equally spaced samples."""
    if not isinstance(problem, Problem):
        raise TypeError(f"problem must be a hoprs.Problem, got {type(problem).__name__}")
    samples = _checked_int("samples", samples, 2, 10_000_000)
    try:
        lam = np.ascontiguousarray(params, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise TypeError(f"params must be an array of floats: {e}") from None
    if lam.ndim != 1:
        raise ValueError(f"params must be one-dimensional of length {problem.dimension}, got shape {lam.shape}")
    return Trajectory.from_raw(problem, _hoprs.simulate(problem, lam, samples=samples))
