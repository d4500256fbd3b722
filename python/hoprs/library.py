"""Motion libraries: the exact optima over a grid of targets, solved by continuation and kept in one file, so
that a plan for any target inside the grid is a warm-started polish away; for the two-joint robot and for any
planar tree (a :class:`~hoprs.Problem` of a :class:`~hoprs.PlanarTree`, its targets every joint and
``theta``)."""

from __future__ import annotations

import dataclasses
import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Generic, TypeVar, overload

import numpy as np
import numpy.typing as npt

from . import storage, tree_planning
from ._hoprs import InfeasibleError, UndecidedError
from .batch import target_rows
from .config import Problem, R, Robot, Swarm, checked_int
from .planning import POLISHED_SWARM, optimize, warm_only
from .results import Result
from .tree import PlanarTree
from .tree_planning import TreeProblem, TreeResult

__all__ = ["Library"]

Array = npt.NDArray[Any]
_L = TypeVar("_L", bound="Library[Any]")
Plan = Result | TreeResult

#: Cells warm-started from, per cell: the nearest solved ones.
NEIGHBOURS = 2

#: Slices of the grid solved by continuations of their own, in parallel.
REGIONS = 8


def _frozen(a: Any, dtype: Any = np.float64) -> Array:
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out


def _warm(cell: Problem[Any], swarm: Swarm, initial: Array, seed: int, samples: int) -> Plan | None:
    """``cell`` polished from ``initial`` alone, or ``None`` where that polish does not converge."""
    if isinstance(cell.robot, PlanarTree):
        return tree_planning.warm_only(TreeProblem.of(cell), initial, samples=samples)
    return warm_only(cell, swarm, initial, seed=seed, samples=samples)


def _cold(cell: Problem[Any], swarm: Swarm, seed: int) -> Plan | None:
    """``cell``'s default cold plan on one core, or ``None`` where it is refused or undecided (an unsolved cell:
    a plan for its target says why)."""
    try:
        if isinstance(cell.robot, PlanarTree):
            return optimize(TreeProblem.of(cell), seed=seed, samples=2, parallel=False)
        return optimize(cell, swarm, seed=seed, samples=2, parallel=False)
    except (InfeasibleError, UndecidedError):
        return None


def _from_neighbours(
    cell: Problem[Any], swarm: Swarm, seed: int, targets: Array, params: Array, solved: Any, samples: int
) -> Plan | None:
    """The best plan of ``cell`` polished from the :data:`NEIGHBOURS` cells among ``solved`` (indices into
    ``targets`` and ``params``) nearest its target, or ``None`` where none of those polishes converges within
    the limits."""
    distances = np.linalg.norm(targets[solved] - np.asarray(cell.target), axis=1)
    nearest = np.argsort(distances, kind="stable")[:NEIGHBOURS]
    tries = [_warm(cell, swarm, params[solved[j]], seed, samples) for j in nearest]
    return _best([r for r in tries if r is not None])


def _good(plan: Plan) -> bool:
    """A converged plan within the limits (a tree's plan converged where it was returned)."""
    if isinstance(plan, TreeResult):
        return plan.breach <= 1e-9
    return plan.polish_converged and plan.within_limits


def _best(results: list[Plan]) -> Plan | None:
    """The lowest-energy result that converged within the limits, or ``None``."""
    good = [r for r in results if _good(r)]
    return min(good, key=lambda r: r.energy) if good else None


@dataclass(frozen=True, eq=False)
class Library(Generic[R]):
    """The exact optima of ``problem`` over the grid ``targets`` (M, 3), or (M, k + 1) for a tree of ``k``
    joints: ``params`` (M, D) and ``energy`` (M,) per cell (``NaN`` where no plan converged within the limits,
    ``ok`` False), and ``cold`` (M,): True where the cell needed a cold search rather than a warm start from its
    neighbours. Build with :meth:`build`, plan with :meth:`plan`, keep with :meth:`save` and :meth:`load`."""

    problem: Problem[R]
    swarm: Swarm
    seed: int
    targets: Array
    params: Array
    energy: Array
    ok: Array
    cold: Array
    build_time: float = 0.0

    def __len__(self) -> int:
        return int(self.targets.shape[0])

    @overload
    @classmethod
    def build(
        cls,
        problem: Problem[PlanarTree],
        targets: npt.ArrayLike,
        *,
        swarm: None = None,
        seed: int = 0,
        callback: Callable[[int, int], Any] | None = None,
    ) -> Library[PlanarTree]: ...

    @overload
    @classmethod
    def build(
        cls,
        problem: Problem[Robot] | None,
        targets: npt.ArrayLike,
        *,
        swarm: Swarm | None = None,
        seed: int = 0,
        callback: Callable[[int, int], Any] | None = None,
    ) -> Library[Robot]: ...

    @classmethod
    def build(
        cls,
        problem: Problem[Any] | None,
        targets: npt.ArrayLike,
        *,
        swarm: Swarm | None = None,
        seed: int = 0,
        callback: Callable[[int, int], Any] | None = None,
    ) -> Library[Any]:
        """Solves ``problem`` at every row of ``targets`` (an ``(M, 3)`` array, e.g. the points of an
        ``np.meshgrid`` over 1-3 axes) by continuation: the grid is cut into :data:`REGIONS` slices of its
        lexicographic order, solved in parallel; within a slice the cells are visited outward from its first,
        each polished from its :data:`NEIGHBOURS` nearest solved cells (the lowest energy kept), with the
        default cold plan (seed ``seed``) where none of those polishes converges within the limits.
        ``callback(cells_done, M)`` follows the build (called from the build's worker threads, one at a time).
        ``targets`` not of shape ``(M, 3)`` with ``M >= 1``, or not finite, raise ``ValueError``.

        For a :class:`~hoprs.PlanarTree`'s problem the rows of ``targets`` are ``(M, k + 1)`` (every joint in
        ``robot.joints`` order, then ``theta``), each cell planned as :func:`hoprs.optimize` plans a tree (no
        ``swarm``), warm starts by the polish alone."""
        problem = Problem() if problem is None else problem
        if not isinstance(problem, Problem):
            raise TypeError(f"problem must be a hoprs.Problem, got {type(problem).__name__}")
        if isinstance(problem.robot, PlanarTree) and swarm is not None:
            raise TypeError("swarm: a tree's plan takes no swarm (hoprs.optimize plans a tree with its own)")
        swarm = POLISHED_SWARM if swarm is None else swarm
        seed = checked_int("seed", seed, 0, 2**64 - 1)
        grid = target_rows(targets, "M", len(problem.joints) + 1)
        if not np.all(np.isfinite(grid)):
            raise ValueError(f"targets must be finite; row {int(np.argmax(~np.isfinite(grid).all(axis=1)))} is not")
        started = time.perf_counter()
        m, d = grid.shape[0], problem.dimension
        params = np.full((m, d), np.nan)
        energy = np.full(m, np.nan)
        cold = np.zeros(m, dtype=bool)
        # The grid in REGIONS contiguous slices of its lexicographic order, each solved by its own continuation:
        # the regions run on as many threads as there are cores (the core releases the GIL), and the result
        # does not depend on how many, since the slices do not.
        order = np.lexsort(grid.T[::-1])
        regions = [r for r in np.array_split(order, min(REGIONS, m)) if r.size]
        progress = _Counter(m, callback)

        def solve(region: Array) -> None:
            _continue(problem, swarm, seed, grid, region, params, energy, cold, progress)

        with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
            futures = [pool.submit(solve, region) for region in regions]
            try:
                for future in futures:
                    future.result()
            except BaseException:
                # Ctrl-C, or a region that failed: the others stop after their current cell.
                progress.cancel.set()
                raise
        return cls(
            problem=problem,
            swarm=swarm,
            seed=seed,
            targets=_frozen(grid),
            params=_frozen(params),
            energy=_frozen(energy),
            ok=_frozen(np.isfinite(energy), bool),
            cold=_frozen(cold, bool),
            build_time=time.perf_counter() - started,
        )

    @overload
    def plan(self: Library[Robot], target: npt.ArrayLike) -> Result: ...

    @overload
    def plan(self: Library[PlanarTree], target: npt.ArrayLike) -> TreeResult: ...

    def plan(self, target: npt.ArrayLike) -> Plan:
        """The exact optimum for ``target``: polished from the :data:`NEIGHBOURS` nearest cells of the library
        (the lowest energy kept), or the default cold plan where ``target`` lies outside the grid's bounding box
        or none of those polishes converges. ``result.warm_start`` says which (a tree's result: ``swarms`` is 0
        for a warm start)."""
        goal = np.asarray(target, dtype=np.float64)
        names = (*self.problem.joints, "theta")
        if goal.shape != (len(names),) or not np.all(np.isfinite(goal)):
            raise ValueError(f"target must be {len(names)} finite floats {names}, got {target!r}")
        cell: Problem[Any] = dataclasses.replace(self.problem, target=tuple(float(v) for v in goal))
        inside = self.ok.any() and np.all(
            (goal >= self.targets[self.ok].min(axis=0) - 1e-12) & (goal <= self.targets[self.ok].max(axis=0) + 1e-12)
        )
        if inside:
            solved = np.flatnonzero(self.ok)
            best = _from_neighbours(cell, self.swarm, self.seed, self.targets, self.params, solved, 201)
            if best is not None:
                return best
        if isinstance(cell.robot, PlanarTree):
            return optimize(TreeProblem.of(cell), seed=self.seed)
        return optimize(cell, self.swarm, seed=self.seed)

    def save(self, path: str | Path) -> Path:
        """Writes the library to ``path`` (an ``.npz`` archive); :meth:`load` reads it back equal."""
        return storage.write(self, path)

    @classmethod
    def load(cls: type[_L], path: str | Path, problem: Problem[Any] | None = None) -> _L:
        """Reads a library written by :meth:`save`. With ``problem``, refuses a library built for another one
        (the target aside, every setting must match)."""
        library = storage.read(path, cls)
        if problem is not None:
            mine = dataclasses.replace(library.problem, target=problem.target)
            if mine != problem:
                differ = [
                    f.name for f in dataclasses.fields(problem) if getattr(mine, f.name) != getattr(problem, f.name)
                ]
                raise ValueError(f"{path}: a library of another problem (it differs in {', '.join(differ)})")
        return library

    def __repr__(self) -> str:
        return f"Library({len(self)} cells, {int(self.ok.sum())} solved, {int(self.cold.sum())} cold)"


class _Counter:
    """Cells done over all regions, reported to ``callback`` under a lock, and the flag that stops them."""

    def __init__(self, total: int, callback: Callable[[int, int], Any] | None) -> None:
        self.total, self.callback, self.done, self.lock = total, callback, 0, threading.Lock()
        self.cancel = threading.Event()

    def tick(self) -> None:
        with self.lock:
            self.done += 1
            if self.callback is not None:
                self.callback(self.done, self.total)


def _continue(
    problem: Problem[Any],
    swarm: Swarm,
    seed: int,
    grid: Array,
    region: Array,
    params: Array,
    energy: Array,
    cold: Array,
    progress: _Counter,
) -> None:
    """Solves the cells ``region`` of ``grid`` by continuation outward from its first cell, writing their rows
    of ``params``, ``energy`` and ``cold`` (no other region writes them)."""
    order = region[np.argsort(np.linalg.norm(grid[region] - grid[region[0]], axis=1), kind="stable")]
    solved: list[int] = []
    for i in order:
        if progress.cancel.is_set():
            return
        cell = dataclasses.replace(problem, target=tuple(float(v) for v in grid[i]))
        best = _from_neighbours(cell, swarm, seed, grid, params, solved, 2) if solved else None
        if best is None:
            cold[i] = True
            planned = _cold(cell, swarm, seed)
            best = None if planned is None else _best([planned])
        if best is not None:
            params[i], energy[i] = best.params, best.energy
            solved.append(int(i))
        progress.tick()
