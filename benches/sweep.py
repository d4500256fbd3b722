"""A design study on Dask: leg masses x random targets through ``hoprs.sweep`` on a LocalCluster of this
machine's cores, timed from the cluster's start to its close, with the median energy per leg mass. The core
releases the GIL, so the cluster's workers may be threads of this process or processes of their own:
``--cluster both`` times the two side by side (interleaved runs, medians). Needs the dask extra. Run:
``python benches/sweep.py [--targets 500] [--cluster threads|processes|both] [--runs 3] [--out sweep.parquet]``."""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
from distributed import Client, LocalCluster

import hoprs

ROBOTS = [hoprs.Robot(leg_mass=m) for m in (8.0, 10.0, 12.0)]


def cluster(kind: str) -> LocalCluster:
    """A LocalCluster of this machine's cores: one worker of a thread per core in this process, or a worker
    process per core."""
    cores = os.cpu_count() or 1
    if kind == "threads":
        return LocalCluster(processes=False, n_workers=1, threads_per_worker=cores, dashboard_address=None)
    return LocalCluster(processes=True, n_workers=cores, threads_per_worker=1, dashboard_address=None)


def timed(kind: str, targets: np.ndarray, out: str | None) -> tuple[float, object]:
    started = time.perf_counter()
    with cluster(kind) as local, Client(local) as client:
        table = hoprs.sweep(None, targets, robots=ROBOTS, chunk=250, scheduler=client, out=out)
    return time.perf_counter() - started, table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=500)
    parser.add_argument("--cluster", choices=("threads", "processes", "both"), default="threads")
    parser.add_argument("--runs", type=int, default=1)
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    n = args.targets
    targets = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(0, 0.45, n), rng.uniform(-0.5, 0.5, n)])
    kinds = ("threads", "processes") if args.cluster == "both" else (args.cluster,)
    times: dict[str, list[float]] = {kind: [] for kind in kinds}
    tables = {}
    for _ in range(args.runs):
        for kind in kinds:
            elapsed, tables[kind] = timed(kind, targets, args.out)
            times[kind].append(elapsed)
    print(f"hoprs {hoprs.__version__}, {os.cpu_count()} cores")
    for kind in kinds:
        table = tables[kind]
        runs = ", ".join(f"{t:.1f}" for t in times[kind])
        print(
            f"{len(ROBOTS)} leg masses x {n} targets = {len(table)} rows, LocalCluster of {kind:<9}: "
            f"median {statistics.median(times[kind]):.1f} s of {args.runs} ({runs}), {int(table['ok'].sum())} ok"
        )
    if len(kinds) == 2:
        same = tables["threads"].equals(tables["processes"])
        print(f"the two tables are equal: {same}")
    print(tables[kinds[0]].groupby("leg_mass")["energy"].median().rename("median energy").to_string())


if __name__ == "__main__":  # a LocalCluster of processes imports this file again in its workers
    main()
