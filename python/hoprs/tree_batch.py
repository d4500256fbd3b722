"""Many trees' plans at once: a list of :class:`hoprs.TreeProblem` planned on a pool of threads (the compiled
tree planner releases the GIL while it runs), each exactly as :func:`hoprs.optimize` plans it alone."""

from __future__ import annotations

import importlib
import os
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ._hoprs import InfeasibleError, UndecidedError
from .batch import row_seed
from .config import checked_int
from .tree_planning import TreeProblem, TreeResult, plan_tree

__all__ = ["TreeBatch", "plan_trees"]


@dataclass(frozen=True)
class TreeBatch:
    """The plans of :func:`plan_trees`, one row per problem: ``results[k]`` the :class:`hoprs.TreeResult` of
    ``problems[k]``, or ``None`` where its plan raised :class:`hoprs.InfeasibleError` or
    :class:`hoprs.UndecidedError`, whose message is then ``errors[k]``; row ``k`` was planned with seed
    :func:`hoprs.row_seed` ``(seed, first_index + k)``; ``wall_time`` the seconds the batch took."""

    problems: tuple[TreeProblem, ...]
    results: tuple[TreeResult | None, ...]
    errors: tuple[str | None, ...]
    seed: int
    wall_time: float
    first_index: int = 0

    def __len__(self) -> int:
        return len(self.results)

    def __iter__(self) -> Iterator[TreeResult | None]:
        return iter(self.results)

    def __getitem__(self, index: int) -> TreeResult | None:
        return self.results[index]

    @property
    def ok(self) -> npt.NDArray[np.bool_]:
        """Per row, whether it was planned."""
        return np.array([result is not None for result in self.results], dtype=bool)

    @property
    def energy(self) -> npt.NDArray[np.float64]:
        """Per row, the plan's energy (``NaN`` where it was not planned)."""
        return np.array([np.nan if r is None else r.energy for r in self.results], dtype=np.float64)

    def to_pandas(self) -> Any:
        """The batch as a pandas DataFrame, one row per problem: its target by joint name (``target_<joint>``,
        ``target_theta``), ``energy``, ``ok``, ``error``, the largest ``breach`` of a range and the knot values
        ``lambda_0...`` (``NaN`` where it was not planned). Needs pandas (``pip install 'hoprs[pandas]'``)."""
        try:
            pd = importlib.import_module("pandas")
        except ModuleNotFoundError:
            raise ImportError("TreeBatch.to_pandas needs pandas: pip install 'hoprs[pandas]'") from None
        if not self.problems:
            return pd.DataFrame()
        names = (*self.problems[0].tree.joints, "theta")
        targets = np.array([p.values[1] for p in self.problems], dtype=np.float64).reshape(len(self), len(names))
        width = max(p.dimension for p in self.problems)
        params = np.full((len(self), width), np.nan)
        for k, r in enumerate(self.results):
            if r is not None:
                params[k, : r.params.size] = r.params
        columns: dict[str, Any] = {f"target_{name}": targets[:, j] for j, name in enumerate(names)}
        columns |= {"energy": self.energy, "ok": self.ok, "error": list(self.errors)}
        columns["breach"] = np.array([np.nan if r is None else r.breach for r in self.results], dtype=np.float64)
        columns |= {f"lambda_{j}": params[:, j] for j in range(width)}
        return pd.DataFrame(columns)


def plan_trees(
    problems: Sequence[TreeProblem],
    *,
    seed: int = 0,
    starts: int = 4,
    samples: int = 201,
    threads: int | None = None,
    first_index: int = 0,
) -> TreeBatch:
    """Plans every one of ``problems`` (trees of any joints, each its own), on ``threads`` threads (default:
    the machine's cores), row ``k`` as ``hoprs.optimize(problems[k], seed=hoprs.row_seed(seed, first_index +
    k), starts=starts, samples=samples, parallel=False)`` plans it alone: bit for bit, at any thread count
    (``first_index`` numbers the rows of a part of a larger study, as :func:`hoprs.sweep` cuts one). A row
    whose plan raises :class:`hoprs.InfeasibleError` or :class:`hoprs.UndecidedError` is kept as its message;
    bad input (a problem that is not a :class:`hoprs.TreeProblem`, a count out of range) raises before any
    work, naming it."""
    rows = tuple(problems)
    for k, problem in enumerate(rows):
        if not isinstance(problem, TreeProblem):
            raise TypeError(f"problems[{k}] must be a hoprs.TreeProblem, got {type(problem).__name__}")
    seed = checked_int("seed", seed, 0, 2**64 - 1)
    starts = checked_int("starts", starts, 1, 256)
    samples = checked_int("samples", samples, 2, 1_000_001)
    workers = checked_int("threads", (os.cpu_count() or 1) if threads is None else threads, 1, 1024)
    first = checked_int("first_index", first_index, 0, 2**63 - 1)
    began = time.perf_counter()

    def plan(k: int) -> TreeResult | str:
        try:
            return plan_tree(rows[k], seed=row_seed(seed, first + k), starts=starts, samples=samples, parallel=False)
        except (InfeasibleError, UndecidedError) as e:
            return f"{type(e).__name__}: {e}"

    with ThreadPoolExecutor(max_workers=min(workers, max(1, len(rows)))) as pool:
        planned = list(pool.map(plan, range(len(rows))))
    return TreeBatch(
        problems=rows,
        results=tuple(None if isinstance(p, str) else p for p in planned),
        errors=tuple(p if isinstance(p, str) else None for p in planned),
        seed=seed,
        wall_time=time.perf_counter() - began,
        first_index=first,
    )
