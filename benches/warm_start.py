"""A warm-started replan next to a cold plan: the Sec. 5 target moved by 5%, planned from the Sec. 5 optimum's
knot values and from scratch, interleaved; medians of ``--runs``. Run: ``python benches/warm_start.py``."""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

import hoprs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=50)
    args = parser.parse_args()
    base = hoprs.optimize()
    moved = hoprs.Problem(target=tuple(1.05 * np.asarray(base.problem.target)))
    times: dict[str, list[float]] = {"warm, same target": [], "warm, target moved 5%": [], "cold": []}
    for _ in range(args.runs):
        for name, run in (
            ("warm, same target", lambda: hoprs.optimize(initial=base.params)),
            ("warm, target moved 5%", lambda: hoprs.optimize(moved, initial=base.params)),
            ("cold", lambda: hoprs.optimize(moved)),
        ):
            started = time.perf_counter()
            res = run()
            times[name].append(1e3 * (time.perf_counter() - started))
            assert res.polish_converged
    print(f"hoprs {hoprs.__version__}, {platform.machine()}, {os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}")
    print(f"the Sec. 5 problem, medians of {args.runs} interleaved runs (wall time of hoprs.optimize)")
    for name, values in times.items():
        print(f"{name:<24} {np.median(values):8.3f} ms")


if __name__ == "__main__":
    main()
