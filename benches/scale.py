"""Planning on time and by the thousand, measured side by side on this machine: a cold exact plan of Sec. 5
on one core, a warm-started replan after a 5% change of target, a motion library of 10,000 targets, and
``plan_many`` on 1,000 targets with 1 and 2 threads (each thread count in a process of its own, since the
thread pool is fixed when it starts). Run: ``python benches/scale.py [--cells 10000] [--rows 1000]``."""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time

import numpy as np

import hoprs


def medians(runs: int) -> dict[str, float]:
    base = hoprs.optimize()
    moved = hoprs.Problem(target=tuple(1.05 * np.asarray(base.problem.target)))
    times: dict[str, list[float]] = {"cold plan, one core": [], "warm replan, target moved 5%": []}
    for _ in range(runs):
        for name, run in (
            ("cold plan, one core", lambda: hoprs.optimize(parallel=False)),
            ("warm replan, target moved 5%", lambda: hoprs.optimize(moved, initial=base.params, parallel=False)),
        ):
            started = time.perf_counter()
            run()
            times[name].append(time.perf_counter() - started)
    return {name: float(np.median(v)) for name, v in times.items()}


def batch_seconds(rows: int) -> float:
    """``plan_many`` on ``rows`` random targets, in a process whose thread pool has RAYON_NUM_THREADS."""
    rng = np.random.default_rng(0)
    targets = np.column_stack([rng.uniform(-1, 1, rows), rng.uniform(0, 0.45, rows), rng.uniform(-0.5, 0.5, rows)])
    started = time.perf_counter()
    batch = hoprs.plan_many(None, targets)
    elapsed = time.perf_counter() - started
    assert batch.ok.all()
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, default=10_000)
    parser.add_argument("--rows", type=int, default=1000)
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--batch-only", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.batch_only is not None:
        print(json.dumps(batch_seconds(args.batch_only)))
        return
    print(f"hoprs {hoprs.__version__}, {platform.machine()}, {os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}")
    for name, seconds in medians(args.runs).items():
        print(f"{name:<34} {1e3 * seconds:8.3f} ms  (median of {args.runs})")
    side = round(np.sqrt(args.cells))
    psi, theta = np.meshgrid(np.linspace(-1.0, -0.5, side), np.linspace(0.0, 0.4, side))
    grid = np.column_stack([psi.ravel(), np.full(psi.size, 0.25), theta.ravel()])
    library = hoprs.Library.build(None, grid)
    label = f"library of {len(library)} targets"
    print(f"{label:<34} {library.build_time:8.2f} s   ({int(library.ok.sum())} solved, {int(library.cold.sum())} cold)")
    seconds = {}
    for threads in (1, 2):
        env = {**os.environ, "RAYON_NUM_THREADS": str(threads)}
        done = subprocess.run(
            [sys.executable, __file__, "--batch-only", str(args.rows)],
            env=env,
            capture_output=True,
            text=True,
            check=True,
        )
        seconds[threads] = json.loads(done.stdout)
        label = f"plan_many, {args.rows} targets, {threads} thread{'s' if threads > 1 else ''}"
        print(f"{label:<34} {seconds[threads]:8.2f} s")
    print(f"{'plan_many scaling 1 -> 2 threads':<34} {seconds[1] / seconds[2]:8.2f}x")


if __name__ == "__main__":
    main()
