"""How reliably each mode finds the best motion: the paper's pure PSO against hoprs's default (multi-start
swarms over the exact subspace, polished by SQP), over many seeds of the Sec. 5 problem.

For each mode: min / median / max energy, the share of seeds within 1e-6 (relative) of the best energy found
by any run, the final-error distribution and the median wall time per run. ``--targets K`` adds a sweep over
K random targets, comparing 1, 2 and 4 polished swarms; ``--durations K`` one over K random targets planned at
T = 5, 0.5 and 0.2 s with 4 seeds each, counting the runs that reach the best ``E * T`` found for their target at
any duration (without momentum or motor limits ``E * T`` does not depend on ``T``). Run:

    python benches/reliability.py [--seeds 30] [--targets 0] [--durations 0]
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import time

import numpy as np

import hoprs

MODES = {
    "pure PSO (paper)": {"polish": False},
    "pure PSO, subspace": {"polish": False, "subspace": True},
    "polished, 1 swarm": {"starts": 1},
    "polished, 4 swarms (default)": {},
}


def timed(problem: hoprs.Problem, seed: int, **options: object) -> tuple[hoprs.Result, float]:
    started = time.perf_counter()
    result = hoprs.optimize(problem, seed=seed, **options)  # type: ignore[arg-type]
    return result, time.perf_counter() - started


def seeds_table(seeds: int) -> None:
    problem = hoprs.Problem()
    runs = {name: [timed(problem, s, **options) for s in range(seeds)] for name, options in MODES.items()}
    best = min(r.energy for rs in runs.values() for r, _ in rs)
    print(f"Sec. 5 problem, {seeds} seeds per mode; best energy found {best:.10f}")
    print(
        f"{'mode':<30} {'E min':>9} {'E median':>9} {'E max':>9} {'within 1e-6':>11} "
        f"{'error median':>12} {'error max':>9} {'ms/run':>7}"
    )
    for name, rs in runs.items():
        energy = np.array([r.energy for r, _ in rs])
        error = np.array([r.final_error for r, _ in rs])
        hits = np.mean(np.abs(energy - best) / best <= 1e-6)
        ms = 1e3 * np.median([t for _, t in rs])
        print(
            f"{name:<30} {energy.min():9.5f} {np.median(energy):9.5f} {energy.max():9.5f} {hits:11.0%} "
            f"{np.median(error):12.1e} {error.max():9.1e} {ms:7.1f}"
        )
        if name.startswith("polished"):
            spread = (energy.max() - energy.min()) / energy.min()
            converged = all(r.polish_converged for r, _ in rs)
            print(f"{'':<30} energy spread {spread:.1e} (relative), all converged: {converged}")


def targets_table(targets: int, seeds: int) -> None:
    rng = np.random.default_rng(0)
    hits = {1: 0, 2: 0, 4: 0}
    for _ in range(targets):
        target = (rng.uniform(-1, 1), rng.uniform(0, 0.4), rng.uniform(-0.4, 0.4))
        problem = hoprs.Problem(target=target)
        energies = {k: [hoprs.optimize(problem, seed=s, starts=k).energy for s in range(seeds)] for k in hits}
        best = min(min(e) for e in energies.values())
        for k, e in energies.items():
            hits[k] += sum(abs(v - best) / best <= 1e-6 for v in e)
    total = targets * seeds
    print(f"\n{targets} random targets x {seeds} seeds: runs within 1e-6 of the best energy found for their target")
    for k, h in hits.items():
        print(f"  {k} polished swarm{'s' if k > 1 else ' '}: {h}/{total}")


def durations_table(targets: int, seeds: int, durations: tuple[float, ...] = (5.0, 0.5, 0.2)) -> None:
    rng = np.random.default_rng(0)
    hits = dict.fromkeys(durations, 0)
    worst = dict.fromkeys(durations, 0.0)
    for _ in range(targets):
        target = (rng.uniform(-1, 1), rng.uniform(0, 0.45), rng.uniform(-0.5, 0.5))
        scaled = {
            t: [hoprs.optimize(hoprs.Problem(target=target, duration=t), seed=s).energy * t for s in range(seeds)]
            for t in durations
        }
        best = min(min(e) for e in scaled.values())
        for t, e in scaled.items():
            hits[t] += sum(abs(v - best) / best <= 1e-6 for v in e)
            worst[t] = max(worst[t], max(v / best - 1 for v in e))
    print(f"\n{targets} random targets x {seeds} seeds per duration: runs at the best E*T found for their target")
    for t in durations:
        print(f"  T = {t:<4} s: {hits[t]}/{targets * seeds}, worst {worst[t]:.1%} above the best")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=30)
    parser.add_argument("--targets", type=int, default=0)
    parser.add_argument("--durations", type=int, default=0)
    args = parser.parse_args()
    print(f"hoprs {hoprs.__version__}, {platform.machine()}, {os.cpu_count()} cores, {datetime.date.today()}")
    if args.seeds:
        seeds_table(args.seeds)
    if args.targets:
        targets_table(args.targets, 8)
    if args.durations:
        durations_table(args.durations, 4)


if __name__ == "__main__":
    main()
