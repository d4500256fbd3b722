"""The two entry points: plan a motion (:func:`optimize`) and evaluate given knot values (:func:`simulate`)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, overload

import numpy as np
import numpy.typing as npt

from . import _hoprs
from .config import Problem, Robot, Swarm, checked_int, two_joint
from .results import Result, Trajectory
from .tree import PlanarTree
from .tree_planning import TreeProblem, TreeResult, plan_tree

__all__ = ["PlanningError", "jacobian", "optimize", "simulate"]

Callback = Callable[[int, float], Any]

#: The swarm of a polished run when none is given: the paper's, for 100 iterations instead of 500. The swarms
#: only have to land in the best motion's basin for the polish; ``benches/reliability.py`` finds the same
#: optimum on 30 of 30 seeds from 25 iterations on, and on random targets 100 do as well as 500.
POLISHED_SWARM = Swarm(iterations=100)


@overload
def optimize(
    problem: TreeProblem | Problem[PlanarTree],
    swarm: None = None,
    *,
    seed: int = 0,
    starts: int | None = None,
    samples: int = 201,
    parallel: bool = True,
    initial: npt.ArrayLike | None = None,
) -> TreeResult: ...


@overload
def optimize(
    problem: Problem[Robot] | None = None,
    swarm: Swarm | None = None,
    *,
    seed: int = 0,
    method: str = "pso",
    polish: bool = True,
    starts: int | None = None,
    subspace: bool | None = None,
    search_steps: int | None = None,
    samples: int = 201,
    callback: Callback | None = None,
    callback_every: int = 10,
    parallel: bool = True,
    initial: npt.ArrayLike | None = None,
    strict: bool = False,
) -> Result: ...


def optimize(
    problem: Problem[Robot] | Problem[PlanarTree] | TreeProblem | None = None,
    swarm: Swarm | None = None,
    *,
    seed: int = 0,
    method: str = "pso",
    polish: bool = True,
    starts: int | None = None,
    subspace: bool | None = None,
    search_steps: int | None = None,
    samples: int = 201,
    callback: Callback | None = None,
    callback_every: int = 10,
    parallel: bool = True,
    initial: npt.ArrayLike | None = None,
    strict: bool = False,
) -> Result | TreeResult:
    """Plans a minimum-energy motion for ``problem`` with the particle swarm ``swarm``.

    With no arguments this plans the paper's Sec. 5 experiment. Without ``swarm`` a polished run uses
    :data:`POLISHED_SWARM` (the paper's swarm for 100 iterations) and an unpolished one the paper's
    ``Swarm()``. ``seed`` fixes the random streams: the same seed gives a bit-identical result at any thread
    count.

    By default (``polish=True``) ``starts`` independent swarms (4) search the knot values that meet
    ``psi(T)`` and ``l(T)`` exactly (``subspace``), and each swarm's best is polished by SQP into the exact
    constrained optimum ``min E  s.t.  q(T) = q_f``; the lowest-energy converged one is returned.
    ``polish=False`` is the paper's pure PSO: one swarm (``starts=1``) over all of ``lambda`` against the full
    penalty of Eq. 6 (``subspace=False``). ``starts`` and ``subspace`` can be set either way. Where the best
    motion presses on one of the robot's limits, ``starts`` more swarms search, then stages of ``2 * starts``
    (one at least, more while their polishes reach different optima, at most 16 ``starts`` swarms in all); the
    result's ``swarms`` says how many ran.

    A request that no motion within the limits meets raises :class:`hoprs.InfeasibleError`, with the range of
    ``theta(T)`` that SQPs from many starts reach within the limits; where no motion was found but that search
    cannot prove there is none, :class:`hoprs.UndecidedError`.

    ``method`` chooses the search before the polish: ``"pso"``, the paper's swarm; ``"bfgs"``, quasi-Newton
    from a random start in ``swarm.bounds`` per start, with exact gradients from the sensitivities; ``"ga"``, a
    real-coded genetic algorithm (tournament selection, SBX crossover, Gaussian mutation, elitism; 50
    individuals) on ``swarm.bounds`` with about the swarm's evaluation budget.

    ``search_steps`` is the number of fixed RK4 steps per knot interval for the swarms' evaluations. By default
    a polished spline run searches at 5 (an error in ``q(T)`` near ``1e-7``: enough to pick the basin) and
    polishes and reports at the problem's own accuracy; other runs search at the problem's accuracy. The
    ``history`` of a run is then at the search's accuracy (and over the subspace), so its last value need not
    equal ``cost``; ``evaluations`` counts the search's evaluations (a BFGS gradient counts as one), not the
    polish's.

    ``initial`` (knot values of shape ``(D,)``, e.g. the ``params`` of a nearby target's plan) is a warm start:
    the polish alone runs from there, with no search, and returns the exact optimum near it
    (``result.warm_start == "polished"``); where that polish does not converge, the search runs as without
    it (``"fell back to the search"``). It needs ``polish=True``.

    ``callback(iteration, best_cost)`` is called every ``callback_every`` iterations from the calling thread;
    returning ``False`` stops the swarms early (the polish still runs on what they found).
    The motion is sampled at ``samples`` equally spaced times. The GIL is released while the core runs and
    Ctrl-C raises ``KeyboardInterrupt``.

    A :class:`hoprs.TreeProblem`, or a :class:`Problem` whose robot is a :class:`hoprs.PlanarTree` (a planar
    tree of any number of joints; as :meth:`hoprs.TreeProblem.of` makes it), is planned by
    :func:`hoprs.tree_planning.plan_tree` into a :class:`hoprs.TreeResult`; it takes ``seed``, ``starts`` (4 by
    default), ``samples``, ``parallel`` and ``initial`` only.
    """
    if isinstance(problem, Problem) and isinstance(problem.robot, PlanarTree):
        problem = TreeProblem.of(problem)
    if isinstance(problem, TreeProblem):
        given = {
            name: value
            for name, value, default in [
                ("swarm", swarm, None),
                ("method", method, "pso"),
                ("polish", polish, True),
                ("subspace", subspace, None),
                ("search_steps", search_steps, None),
                ("callback", callback, None),
                ("strict", strict, False),
            ]
            if value is not default and value != default
        }
        if given:
            raise TypeError(
                f"optimize(TreeProblem) takes seed, starts, samples, parallel and initial only; got {sorted(given)}"
            )
        return plan_tree(
            problem,
            seed=seed,
            starts=4 if starts is None else starts,
            parallel=parallel,
            samples=samples,
            initial=initial,
        )
    if not isinstance(strict, bool):
        raise TypeError(f"strict must be a bool, got {type(strict).__name__}")
    result = _plan(
        problem,
        swarm,
        seed=seed,
        method=method,
        polish=polish,
        starts=starts,
        subspace=subspace,
        search_steps=search_steps,
        samples=samples,
        callback=callback,
        callback_every=callback_every,
        parallel=parallel,
        initial=initial,
        fallback=True,
    )
    if strict and not result.ok:
        raise PlanningError(result)
    return result


class PlanningError(RuntimeError):
    """A plan that is not good, raised by ``optimize(..., strict=True)``; ``.result`` is the plan."""

    def __init__(self, result: Result) -> None:
        super().__init__(f"the plan is not good: {result.status_line}")
        self.result = result


def _plan(
    problem: Problem | None,
    swarm: Swarm | None,
    *,
    seed: int,
    method: str,
    polish: bool,
    starts: int | None,
    subspace: bool | None,
    search_steps: int | None,
    samples: int,
    callback: Callback | None,
    callback_every: int,
    parallel: bool,
    initial: npt.ArrayLike | None,
    fallback: bool,
) -> Result:
    """:func:`optimize`; without the ``fallback``, a warm start whose polish fails raises
    :class:`_WarmStartFailed` instead of searching."""
    problem = Problem() if problem is None else problem
    if swarm is None:
        swarm = POLISHED_SWARM if polish is True else Swarm()
    two_joint(problem)
    if not isinstance(swarm, Swarm):
        raise TypeError(f"swarm must be a hoprs.Swarm, got {type(swarm).__name__}")
    seed, starts, subspace, search_steps = search_options(problem, seed, method, polish, starts, subspace, search_steps)
    samples = checked_int("samples", samples, 2, 10_000_000)
    callback_every = checked_int("callback_every", callback_every, 1, 2**31)
    if not isinstance(parallel, bool):
        raise TypeError(f"parallel must be a bool, got {type(parallel).__name__}")
    if callback is not None and not callable(callback):
        raise TypeError(f"callback must be callable, got {type(callback).__name__}")
    start = None if initial is None else _initial(problem, initial, polish)
    started = time.perf_counter()
    raw = _hoprs.optimize(
        problem,
        swarm,
        seed=seed,
        method=method,
        polish=polish,
        starts=starts,
        subspace=subspace,
        search_steps=search_steps,
        parallel=bool(parallel),
        callback=callback,
        callback_every=callback_every,
        samples=samples,
        initial=start,
        fallback=fallback,
    )
    if raw.get("warm_start") == "not converged":
        raise _WarmStartFailed
    run = {"seed": seed, "method": method, "starts": starts, "subspace": subspace, "search_steps": search_steps}
    return Result.from_run(problem, swarm, run, raw, time.perf_counter() - started)


def simulate(problem: Problem, params: npt.ArrayLike, *, samples: int = 201) -> Trajectory:
    """Integrates ``problem`` for the knot values ``params`` (length ``problem.dimension``) and returns the
    motion, with ``samples`` equally spaced samples. ``params`` of another length or not finite raise
    ``ValueError`` naming them."""
    two_joint(problem)
    samples = checked_int("samples", samples, 2, 10_000_000)
    return Trajectory.from_raw(problem, _hoprs.simulate(problem, _params(problem, params), samples=samples))


def jacobian(problem: Problem, params: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """``dq(T) / dlambda`` at ``params``: the ``(3, D)`` forward sensitivities of the final state (rows
    ``psi, l, theta``), integrated alongside the same RK4 steps as the state. ``params`` of another length or
    not finite raise ``ValueError`` naming them."""
    two_joint(problem)
    return _hoprs.jacobian(problem, _params(problem, params))


def search_options(
    problem: Problem,
    seed: Any,
    method: Any,
    polish: Any,
    starts: Any,
    subspace: Any,
    search_steps: Any,
) -> tuple[int, int, bool, int | None]:
    """The checked ``seed`` and the search's ``starts``, ``subspace`` and ``search_steps`` with their
    defaults, for :func:`optimize` and :func:`hoprs.plan_many`; ``method`` and ``polish`` are checked."""
    seed = checked_int("seed", seed, 0, 2**64 - 1)
    if method not in ("pso", "bfgs", "ga"):
        raise ValueError(f'method must be "pso", "bfgs" or "ga", got {method!r}')
    if not isinstance(polish, bool):
        raise TypeError(f"polish must be a bool, got {type(polish).__name__}")
    starts = (4 if polish else 1) if starts is None else checked_int("starts", starts, 1, 1024)
    subspace = polish if subspace is None else subspace
    if not isinstance(subspace, bool):
        raise TypeError(f"subspace must be a bool or None, got {type(subspace).__name__}")
    if search_steps is None:
        # The coarse search rests on RK4 being exact for cubic pieces in psi and l: splines only.
        search_steps = 5 if polish and problem.basis == "spline" else None
    else:
        search_steps = checked_int("search_steps", search_steps, 1, 10_000_000)
    return seed, starts, subspace, search_steps


class _WarmStartFailed(Exception):
    """A warm start without the fallback whose polish did not converge."""


def warm_only(problem: Problem, swarm: Swarm, initial: npt.ArrayLike, *, seed: int, samples: int) -> Result | None:
    """The plan polished from ``initial`` with no search, or ``None`` where that polish does not converge."""
    try:
        return _plan(
            problem,
            swarm,
            seed=seed,
            method="pso",
            polish=True,
            starts=None,
            subspace=None,
            search_steps=None,
            samples=samples,
            callback=None,
            callback_every=10,
            parallel=False,
            initial=initial,
            fallback=False,
        )
    except _WarmStartFailed:
        return None


def _initial(problem: Problem, initial: npt.ArrayLike, polish: bool) -> npt.NDArray[np.float64]:
    """``initial`` as a contiguous float64 vector of length ``D``, for a warm start."""
    if not polish:
        raise ValueError("initial needs polish=True: a warm start polishes from the knot values given")
    try:
        start = np.ascontiguousarray(initial, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(
            f"initial must be an array of {problem.dimension} floats, got {type(initial).__name__}"
        ) from None
    if start.shape != (problem.dimension,):
        raise ValueError(f"initial must have shape ({problem.dimension},), got {start.shape}")
    return start


def _params(problem: Problem, params: npt.ArrayLike) -> npt.NDArray[np.float64]:
    try:
        lam = np.ascontiguousarray(params, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise TypeError(f"params must be an array of floats: {e}") from None
    if lam.ndim != 1:
        raise ValueError(f"params must be one-dimensional of length {problem.dimension}, got shape {lam.shape}")
    return lam
