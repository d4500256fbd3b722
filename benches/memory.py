"""Memory over many plans: the resident set size before and after ``--plans`` default plans (random targets),
which must stay flat. Run: ``python benches/memory.py [--plans 10000]``."""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np

import hoprs


def rss_mb() -> float:
    """The current resident set size in MB (Linux's /proc)."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * resource.getpagesize() / 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plans", type=int, default=10_000)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    for _ in range(50):  # warm up: the thread pool, numpy, the first allocations
        hoprs.optimize(hoprs.Problem(target=(-0.5, 0.1, 0.2)))
    start = rss_mb()
    started = time.perf_counter()
    for _ in range(args.plans):
        target = (rng.uniform(-1, 1), rng.uniform(0, 0.45), rng.uniform(-0.5, 0.5))
        hoprs.optimize(hoprs.Problem(target=target))
    end = rss_mb()
    elapsed = time.perf_counter() - started
    print(f"{args.plans} plans in {elapsed:.1f} s: RSS {start:.1f} MB -> {end:.1f} MB ({end - start:+.1f} MB)")


if __name__ == "__main__":
    main()
