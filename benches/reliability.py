"""How reliably each mode finds the best motion: the paper's pure PSO against hoprs's default (multi-start
swarms over the exact subspace, polished by SQP), over many seeds of the Sec. 5 problem.

For each mode: min / median / max energy, the share of seeds within 1e-6 (relative) of the best energy found
by any run, the final-error distribution and the median wall time per run. ``--targets K`` adds a sweep over
K random targets, comparing 1, 2 and 4 polished swarms; ``--durations K`` one over K random targets planned at
T = 5, 0.5 and 0.2 s with 4 seeds each, counting the runs that reach the best ``E * T`` found for their target at
any duration (without momentum or motor limits ``E * T`` does not depend on ``T``). ``--limited K`` counts, per
kind of problem where limits shape the answer (K random targets with the stroke active, K/2 with all four limits
tight, K/3 for the robot as built in ``examples/heavy_thigh.xml`` on a hop of ``Problem.from_hop(1.5)``) and
``--limited-seeds`` seeds each, the runs that end at the best energy any seed found for their target (1e-6,
relative) and the targets that get one verdict (planned or refused) on every seed. Run:

    python benches/reliability.py [--seeds 30] [--targets 0] [--durations 0] [--limited 0 --limited-seeds 16]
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


TIGHT = hoprs.Limits(leg=(0, 0.5), hip=(-1, 1), speed=(1.0, 0.4), acceleration=(2.0, 1.0))


def limited_kinds(targets: int) -> dict[str, list[hoprs.Problem]]:
    """The problems of the limited table: random targets drawn from one stream, kept where the kind's limits
    shape the answer (the stroke: its upper bound has a positive multiplier in seed 0's plan)."""
    rng = np.random.default_rng(1)
    stroke: list[hoprs.Problem] = []
    while len(stroke) < targets:
        problem = hoprs.Problem(target=(rng.uniform(-1, 1), rng.uniform(0, 0.45), rng.uniform(-0.5, 0.5)))
        if any(r.name == "leg" and r.multiplier_high > 0 for r in hoprs.optimize(problem).limits):
            stroke.append(problem)
    tight = hoprs.Robot(limits=TIGHT)
    four = [
        hoprs.Problem(robot=tight, target=(rng.uniform(-1, 0.5), rng.uniform(0, 0.45), rng.uniform(-0.4, 0.4)))
        for _ in range(max(1, targets // 2))
    ]
    built = hoprs.Robot.from_mjcf(os.path.join(os.path.dirname(__file__), "..", "examples", "heavy_thigh.xml"))
    hop = [
        hoprs.Problem.from_hop(
            1.5, robot=built, target=(rng.uniform(-0.9, 0.9), rng.uniform(0, 0.45), rng.uniform(-0.4, 0.4))
        )
        for _ in range(max(1, targets // 3))
    ]
    return {"stroke active, T = 5 s": stroke, "four limits tight, T = 5 s": four, "as built, a hop": hop}


def verdict(problem: hoprs.Problem, seed: int) -> float | None:
    """The energy of seed ``seed``'s plan, or ``None`` where it refuses the request."""
    try:
        return hoprs.optimize(problem, seed=seed).energy
    except hoprs.InfeasibleError:
        return None


def limited_table(targets: int, seeds: int) -> None:
    print(f"\nlimits shape the answer: {seeds} seeds per target; a run counts where it ends at the best energy")
    print("found for its target by any seed (1e-6, relative), or refuses where every seed refuses")
    print(
        f"{'kind':<28} {'targets':>7} {'refused':>7} {'runs at the best':>17} {'one verdict':>11} "
        f"{'worst':>7} {'ms/run':>7}"
    )
    for kind, problems in limited_kinds(targets).items():
        at_best = one_verdict = refused = 0
        worst = 0.0
        started = time.perf_counter()
        for problem in problems:
            energies = [verdict(problem, s) for s in range(seeds)]
            planned = [e for e in energies if e is not None]
            if not planned:
                refused += 1
                at_best += seeds
                one_verdict += 1
                continue
            best = min(planned)
            at_best += sum(e is not None and abs(e - best) <= 1e-6 * best for e in energies)
            one_verdict += len(planned) == seeds
            worst = max(worst, max(e / best - 1 for e in planned))
        ms = 1e3 * (time.perf_counter() - started) / (len(problems) * seeds)
        print(
            f"{kind:<28} {len(problems):>7} {refused:>7} {f'{at_best}/{len(problems) * seeds}':>17} "
            f"{f'{one_verdict}/{len(problems)}':>11} {worst:>7.1%} {ms:>7.1f}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=30)
    parser.add_argument("--targets", type=int, default=0)
    parser.add_argument("--durations", type=int, default=0)
    parser.add_argument("--limited", type=int, default=0)
    parser.add_argument("--limited-seeds", type=int, default=16)
    args = parser.parse_args()
    print(f"hoprs {hoprs.__version__}, {platform.machine()}, {os.cpu_count()} cores, {datetime.date.today()}")
    if args.seeds:
        seeds_table(args.seeds)
    if args.targets:
        targets_table(args.targets, 8)
    if args.durations:
        durations_table(args.durations, 4)
    if args.limited:
        limited_table(args.limited, args.limited_seeds)


if __name__ == "__main__":
    main()
