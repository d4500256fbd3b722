"""The constrained default plan next to the unconstrained one on the same random targets, side by side.

For each target (psi in [-1, 1], l in [0, 0.45], theta in [-0.5, 0.5]) the default plan runs with the default
robot (the leg within its 0.5 m stroke) and with ``Limits.none()``, interleaved, ``--repeats`` times each; a
target's time is its fastest repeat (this machine's noise only ever adds time). The script prints the medians
over the targets, their ratio, how often the stroke shapes the optimum and whether every limited plan converged
within the limits. Run: ``python benches/limits.py [--targets 200] [--repeats 3]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

import hoprs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    free_robot = hoprs.Robot(limits=hoprs.Limits.none())
    limited_ms, free_ms, active, good, infeasible = [], [], 0, 0, 0
    for _ in range(args.targets):
        target = (rng.uniform(-1, 1), rng.uniform(0, 0.45), rng.uniform(-0.5, 0.5))
        limited, free = hoprs.Problem(target=target), hoprs.Problem(target=target, robot=free_robot)
        try:
            hoprs.optimize(limited)
        except hoprs.InfeasibleError:
            infeasible += 1
            continue
        times: dict[str, list[float]] = {"limited": [], "free": []}
        results: dict[str, hoprs.Result] = {}
        for _ in range(args.repeats):
            for name, problem in (("limited", limited), ("free", free)):
                started = time.perf_counter()
                results[name] = hoprs.optimize(problem)
                times[name].append(1e3 * (time.perf_counter() - started))
        res = results["limited"]
        limited_ms.append(min(times["limited"]))
        free_ms.append(min(times["free"]))
        active += any(r.multiplier > 0 for r in res.limits)
        good += res.polish_converged and res.within_limits and res.final_error < 1e-9
    print(f"hoprs {hoprs.__version__}, {platform.machine()}, {os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}")
    print(f"{args.targets} random targets, default plan (4 swarms of 15 x 100, polished), best of {args.repeats}")
    lim, free = float(np.median(limited_ms)), float(np.median(free_ms))
    print(f"median ms  limited {lim:.2f}  free {free:.2f}  ratio {lim / free:.2f}")
    print(f"stroke active at the optimum: {active}/{len(limited_ms)}; infeasible: {infeasible}")
    print(f"converged within the limits, target met to 1e-9: {good}/{len(limited_ms)}")


if __name__ == "__main__":
    main()
