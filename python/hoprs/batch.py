"""Plans by the thousand: one problem for many rows of targets, in parallel in the compiled core."""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from . import _hoprs, storage
from .config import Problem, Swarm, checked_int, two_joint
from .planning import POLISHED_SWARM, search_options
from .progress import Progress
from .results import Status

__all__ = ["Batch", "plan_many", "row_seed"]

Array = npt.NDArray[Any]
_B = TypeVar("_B", bound="Batch")

#: A row counts as a good plan when its polish converged, every limit held and the target was met to this.
TARGET_TOLERANCE = 1e-9


def _frozen(a: Any, dtype: Any = np.float64) -> Array:
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out


def row_seed(seed: int, index: int) -> int:
    """The seed row ``index`` of a batch planned with ``seed`` uses: ``hoprs.optimize(row_problem,
    seed=row_seed(seed, index), parallel=False)`` plans that row alone, bit for bit. Both are integers in
    ``[0, 2^64 - 1]`` (``ValueError`` otherwise)."""
    return int(_hoprs.row_seed(checked_int("seed", seed, 0, 2**64 - 1), checked_int("index", index, 0, 2**64 - 1)))


@dataclass(frozen=True, eq=False)
class Batch:
    """The plans of :func:`plan_many`, one row per target: ``params`` (K, D), ``energy``, ``cost``,
    ``final_state`` (K, 3), whether each row's polish converged, its SQP iterations and KKT residual, the swarms
    it searched, the worst margin of each limit (``limit_margin``, (K, L), columns named by ``limit_names``),
    and ``error``: ``None`` for a planned row, else the message of what its plan raised (the row's numbers are
    then ``NaN``). ``targets``, ``start_states`` and ``momenta`` are the rows' inputs; row ``k`` was planned
    with seed :func:`row_seed` ``(seed, first_index + k)``."""

    problem: Problem
    swarm: Swarm
    seed: int
    targets: Array
    start_states: Array
    momenta: Array
    params: Array
    energy: Array
    cost: Array
    final_state: Array
    polish_converged: Array
    polish_iterations: Array
    kkt_residual: Array
    swarms: Array
    limit_names: tuple[str, ...] = ()
    limit_margin: Array = field(default_factory=lambda: _frozen(np.zeros((0, 0))))
    error: tuple[str | None, ...] = ()
    first_index: int = 0
    wall_time: float = 0.0

    def __len__(self) -> int:
        return int(self.targets.shape[0])

    @property
    def final_error(self) -> Array:
        """``|| q(T) - q_f ||`` per row."""
        error: Array = np.linalg.norm(self.final_state - self.targets, axis=1)
        return error

    @property
    def ok(self) -> Array:
        """Per row: planned without error, polish converged, every limit held (to 1e-9) and the target met."""
        held = np.all(self.limit_margin >= -1e-9, axis=1) if self.limit_margin.shape[1] else True
        planned = np.array([e is None for e in self.error], dtype=bool)
        converged = self.polish_converged & (self.final_error <= TARGET_TOLERANCE)
        ok: Array = planned & converged & held
        return ok

    @property
    def status(self) -> tuple[Status, ...]:
        """Per row, how its plan ended (see :class:`hoprs.Status`): ``infeasible`` where no motion within the
        limits meets the row, ``undecided`` where none was found but the search cannot refuse it, ``not
        converged`` for any other failure."""
        return tuple(
            Status.CONVERGED
            if ok
            else Status.INFEASIBLE
            if (error or "").startswith("InfeasibleError")
            else Status.UNDECIDED
            if (error or "").startswith("UndecidedError")
            else Status.NOT_CONVERGED
            for ok, error in zip(self.ok.tolist(), self.error, strict=True)
        )

    def to_pandas(self) -> Any:
        """The batch as a pandas DataFrame, one row per target (needs pandas: ``pip install pandas``)."""
        try:
            pd = importlib.import_module("pandas")
        except ModuleNotFoundError:
            raise ImportError("Batch.to_pandas needs pandas: pip install 'hoprs[pandas]'") from None
        columns: dict[str, Any] = {}
        for j, name in enumerate(("psi", "l", "theta")):
            columns[f"target_{name}"] = self.targets[:, j]
        columns |= {"energy": self.energy, "cost": self.cost, "final_error": self.final_error}
        columns |= {"ok": self.ok, "status": [s.value for s in self.status]}
        columns |= {"polish_converged": self.polish_converged, "error": list(self.error)}
        for j, name in enumerate(self.limit_names):
            columns[f"margin_{name}"] = self.limit_margin[:, j]
        for j in range(self.params.shape[1]):
            columns[f"lambda_{j}"] = self.params[:, j]
        return pd.DataFrame(columns)

    def save(self, path: str | Path) -> Path:
        """Writes every field to ``path`` (an ``.npz`` archive); :meth:`load` reads it back equal."""
        return storage.write(self, path)

    @classmethod
    def load(cls: type[_B], path: str | Path) -> _B:
        """Reads a file written by :meth:`save`."""
        return storage.read(path, cls)

    def __repr__(self) -> str:
        return f"Batch({len(self)} rows, {int(self.ok.sum())} ok, seed={self.seed})"


def target_rows(targets: npt.ArrayLike, rows: str = "K", width: int = 3) -> Array:
    """``targets`` as a contiguous ``(rows, width)`` float64 array with at least one row, or the ``TypeError``
    or ``ValueError`` that says what it is instead; shared by every function that takes rows of targets."""
    try:
        goals = np.ascontiguousarray(targets, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"targets must be an array of floats, got {type(targets).__name__}") from None
    if goals.ndim != 2 or goals.shape[1] != width or goals.shape[0] == 0:
        raise ValueError(f"targets must have shape ({rows}, {width}) with {rows} >= 1, got {goals.shape}")
    return goals


def _rows(name: str, value: npt.ArrayLike | None, shape: tuple[int, ...]) -> Array | None:
    if value is None:
        return None
    try:
        array = np.ascontiguousarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be an array of floats, got {type(value).__name__}") from None
    if array.shape != shape:
        expected = "(K, 3)" if len(shape) == 2 else "(K,)"
        raise ValueError(f"{name} must have shape {expected} with K = {shape[0]}, got {array.shape}")
    return array


def plan_many(
    problem: Problem | None,
    targets: npt.ArrayLike,
    *,
    start_states: npt.ArrayLike | None = None,
    momenta: npt.ArrayLike | None = None,
    swarm: Swarm | None = None,
    seed: int = 0,
    method: str = "pso",
    polish: bool = True,
    starts: int | None = None,
    subspace: bool | None = None,
    search_steps: int | None = None,
    parallel: bool = True,
    callback: Callable[[int, int], Any] | None = None,
    progress: bool = False,
    first_index: int = 0,
) -> Batch:
    """Plans ``problem`` for every row of ``targets`` (K, 3), optionally with per-row ``start_states`` (K, 3)
    and ``momenta`` (K,), in parallel over the rows in the compiled core (the GIL released; Ctrl-C raises
    ``KeyboardInterrupt``). Row ``k`` is planned on one thread with seed :func:`row_seed` ``(seed,
    first_index + k)``, a seed of its index alone, so it is the single plan of that seed whatever the thread
    count or the batch size, and a chunk of a larger batch (rows ``a:b`` with ``first_index=a``) gives the rows
    the whole batch gives: that is how :func:`hoprs.sweep` spreads one over Dask workers. The keywords are
    those of :func:`hoprs.optimize`; ``callback(rows_done, rows)`` is called from the calling thread about
    every 20 ms, and ``progress=True`` shows a bar of the rows on stderr (tqdm's where installed). A row that
    fails (a target outside the limits, an infeasible request, a ``NaN``) is a failed row of the returned
    :class:`Batch`, never an exception for the whole batch."""
    problem = Problem() if problem is None else problem
    two_joint(problem)
    swarm = (POLISHED_SWARM if polish is True else Swarm()) if swarm is None else swarm
    if not isinstance(swarm, Swarm):
        raise TypeError(f"swarm must be a hoprs.Swarm, got {type(swarm).__name__}")
    goals = target_rows(targets)
    k = goals.shape[0]
    starts_given = _rows("start_states", start_states, (k, 3))
    momenta_given = _rows("momenta", momenta, (k,))
    seed, n_starts, subspace, search_steps = search_options(
        problem, seed, method, polish, starts, subspace, search_steps
    )
    if not isinstance(parallel, bool):
        raise TypeError(f"parallel must be a bool, got {type(parallel).__name__}")
    if callback is not None and not callable(callback):
        raise TypeError(f"callback must be callable, got {type(callback).__name__}")
    first_index = checked_int("first_index", first_index, 0, 2**63 - 1)
    if not isinstance(progress, bool):
        raise TypeError(f"progress must be a bool, got {type(progress).__name__}")
    bar = Progress(k, enabled=True, description="rows") if progress else None
    if bar is not None:
        user = callback

        def callback(done: int, rows: int) -> None:
            bar(done)
            if user is not None:
                user(done, rows)

    started = time.perf_counter()
    try:
        raw = _hoprs.plan_many(
            problem,
            swarm,
            goals,
            start_states=starts_given,
            momenta=momenta_given,
            seed=seed,
            method=method,
            polish=polish,
            starts=n_starts,
            subspace=subspace,
            search_steps=search_steps,
            parallel=parallel,
            callback=callback,
            first_index=first_index,
        )
        if bar is not None:
            bar(k)
    finally:
        if bar is not None:
            bar.close()
    return Batch(
        problem=problem,
        swarm=swarm,
        seed=seed,
        targets=_frozen(goals),
        start_states=_frozen(np.tile(problem.start, (k, 1)) if starts_given is None else starts_given),
        momenta=_frozen(np.full(k, problem.two_joint_robot.momentum) if momenta_given is None else momenta_given),
        params=_frozen(raw["params"]),
        energy=_frozen(raw["energy"]),
        cost=_frozen(raw["cost"]),
        final_state=_frozen(raw["final_state"]),
        polish_converged=_frozen(raw["polish_converged"], bool),
        polish_iterations=_frozen(raw["polish_iterations"], np.int64),
        kkt_residual=_frozen(raw["kkt_residual"]),
        swarms=_frozen(raw["swarms"], np.int64),
        limit_names=tuple(raw["limit_names"]),
        limit_margin=_frozen(raw["limit_margin"]),
        error=tuple(raw["error"]),
        first_index=first_index,
        wall_time=time.perf_counter() - started,
    )
