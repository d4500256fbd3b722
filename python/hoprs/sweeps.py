"""Design studies beyond one machine: robot variants x targets planned as Dask tasks, gathered into one table.

Each task is a chunk of rows through :func:`hoprs.plan_many` (a planar tree's: :func:`hoprs.plan_trees`;
numbered as rows of the whole study, so every row is the plan the local batch gives, bit for bit), on a
``dask.distributed`` cluster: a ``LocalCluster`` of
threads, one per core of this machine, by default, or the scheduler at an address. Needs the ``dask`` extra:
``pip install 'hoprs[dask]'`` (dask.distributed, pandas, pyarrow).
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .batch import plan_many, target_rows
from .config import Problem, Robot, Swarm, checked_int
from .tree import PlanarTree
from .tree_batch import plan_trees
from .tree_planning import TreeProblem

__all__ = ["sweep"]

#: The robot's parameters that a study's table records per row: the scalar fields, with ``body_mass``
#: ``inf`` for the paper's infinitely heavy body, and the two points ``hip`` and ``thigh_com`` as two columns
#: each (``hip_along``, ``hip_across``, ...).
ROBOT_COLUMNS = (
    "body_inertia",
    "leg_mass",
    "upper_leg",
    "momentum",
    "body_mass",
    "hip_along",
    "hip_across",
    "thigh_mass",
    "thigh_inertia",
    "thigh_com_along",
    "thigh_com_across",
    "foot_inertia",
)


def _robot_column(robot: Robot, name: str) -> float:
    if name == "body_mass":
        return math.inf if robot.body_mass is None else robot.body_mass
    for point in ("hip", "thigh_com"):
        if name.startswith(point + "_"):
            return float(getattr(robot, point)[0 if name.endswith("_along") else 1])
    return float(getattr(robot, name))


def _tree_columns(tree: PlanarTree) -> dict[str, float]:
    """A tree variant's parameters per row: each link's mass and inertia (the base's ``inf`` mass kept), by the
    joint that carries it (``base`` for the base), and the momentum."""
    links = ("base", *tree.joints)
    columns = {f"mass_{link}": float(m) for link, m in zip(links, tree.masses, strict=True)}
    columns |= {f"inertia_{link}": float(i) for link, i in zip(links, tree.inertias, strict=True)}
    return columns | {"momentum": float(tree.momentum)}


def _needs(module: str) -> Any:
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError:
        raise ImportError(f"hoprs.sweep needs {module.split('.')[0]}: pip install 'hoprs[dask]'") from None


def _task(
    problem: Problem, swarm: Swarm | None, targets: Any, first: int, variant: int, options: dict[str, Any]
) -> Any:
    """One chunk of one robot variant: the table of its rows."""
    if isinstance(problem.robot, PlanarTree):
        base = TreeProblem.of(problem)
        rows = [dataclasses.replace(base, target=tuple(float(v) for v in row)) for row in targets]
        table = plan_trees(rows, first_index=first, **options).to_pandas()
        columns = _tree_columns(problem.robot)
    else:
        table = plan_many(problem, targets, swarm=swarm, first_index=first, **options).to_pandas()
        columns = {name: _robot_column(problem.two_joint_robot, name) for name in ROBOT_COLUMNS}
    table.insert(0, "row", np.arange(first, first + len(targets)))
    table.insert(0, "variant", variant)
    for name, value in reversed(columns.items()):
        table.insert(2, name, value)
    return table


def sweep(
    problem: Problem[Robot] | Problem[PlanarTree] | None,
    targets: npt.ArrayLike,
    *,
    robots: Sequence[Robot] | Sequence[PlanarTree] | None = None,
    swarm: Swarm | None = None,
    chunk: int = 250,
    scheduler: Any = None,
    out: str | Path | None = None,
    **options: Any,
) -> Any:
    """Plans ``problem`` for every robot of ``robots`` (default: the problem's own) and every row of
    ``targets`` (K, 3) as Dask tasks of ``chunk`` rows each, and returns one pandas DataFrame: the columns of
    :meth:`Batch.to_pandas` with the robot ``variant`` (its index in ``robots``), its parameters and the
    ``row``. Rows are numbered per robot, so variant ``v`` row ``k`` is row ``k`` of
    ``plan_many(problem with robots[v], targets)`` bit for bit. ``scheduler``: ``None`` starts a
    ``LocalCluster`` in this process with a thread per core (closed afterwards; a script needs no
    ``__main__`` guard), a string is a scheduler's address, a ``distributed.Client`` is used as it is. ``out``
    writes the table as Parquet. ``options`` are the keywords of :func:`hoprs.plan_many` (``seed``, ``starts``, ...).
    A bad ``chunk`` raises ``ValueError``; a row that cannot be planned is a failed row of the table, as in
    :func:`hoprs.plan_many`. Without the ``dask`` extra it raises ``ImportError`` saying what to install.

    A :class:`hoprs.PlanarTree`'s problem sweeps trees (``robots``: trees with the problem's joints, e.g. one
    link heavier) over ``targets`` ``(K, k + 1)`` (every joint, then ``theta``) through :func:`hoprs.plan_trees`
    (``options``: ``seed``, ``starts``, ``samples``; no ``swarm``); the table's robot columns are each link's
    ``mass_<joint>`` and ``inertia_<joint>`` (``base`` for the base) and the ``momentum``."""
    distributed = _needs("dask.distributed")
    pandas = _needs("pandas")
    problem = Problem() if problem is None else problem
    if not isinstance(problem, Problem):
        raise TypeError(f"problem must be a hoprs.Problem, got {type(problem).__name__}")
    kind = PlanarTree if isinstance(problem.robot, PlanarTree) else Robot
    variants: list[Any] = [problem.robot] if robots is None else list(robots)
    if not variants or not all(isinstance(r, kind) for r in variants):
        raise TypeError(f"robots must be a non-empty sequence of hoprs.{kind.__name__}, as the problem's robot is")
    if kind is PlanarTree:
        if swarm is not None:
            raise TypeError("swarm: a tree's plan takes no swarm (hoprs.optimize plans a tree with its own)")
        if any(tree.joints != problem.joints for tree in variants):
            raise ValueError(f"robots must have the problem's joints {problem.joints}")
    goals = target_rows(targets, "K", len(problem.joints) + 1)
    chunk = checked_int("chunk", chunk, 1, 10**9)
    if out is not None:
        _needs("pyarrow")
    for forbidden in ("first_index", "callback", "start_states", "momenta"):
        if forbidden in options:
            raise TypeError(f"sweep does not take {forbidden}: it numbers and runs the rows itself")
    owned = None
    if scheduler is None:
        # Threads of this process, not worker processes: the core releases the GIL, so they plan in parallel
        # as well (benches/sweep.py: faster, with no workers to start), and a script needs no __main__ guard.
        owned = distributed.LocalCluster(
            processes=False, n_workers=1, threads_per_worker=os.cpu_count() or 1, dashboard_address=None
        )
        client = distributed.Client(owned)
    elif isinstance(scheduler, str):
        client = distributed.Client(scheduler)
    else:
        client = scheduler
    try:
        futures = [
            client.submit(
                _task,
                dataclasses.replace(problem, robot=robot),
                swarm,
                goals[a : a + chunk],
                a,
                v,
                options,
                pure=False,
            )
            for v, robot in enumerate(variants)
            for a in range(0, goals.shape[0], chunk)
        ]
        table = pandas.concat(client.gather(futures), ignore_index=True)
    finally:
        if scheduler is None or isinstance(scheduler, str):
            client.close()
        if owned is not None:
            owned.close()
    if out is not None:
        table.to_parquet(Path(out))
    return table
