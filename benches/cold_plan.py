"""Where a cold plan's time goes: the default plan (``hoprs.optimize(parallel=False)``, one core) split into
its parts (the core's set-up, the first round of swarms, their polishes, the second round where a limit shapes
the optimum, the fallback, the rest of the core's call, and Python around it), at T = 5 s and at T = 0.2 s, on
the paper's problem, on random targets where the stroke shapes the optimum, and with all four limits active;
then the refusal of requests that no motion within the limits meets, against a cold plan of the same robot and
flight. Medians over interleaved runs. ``--baseline PYTHON`` times the paper's problem at T = 5 and 0.2 s and the
stroke-active targets at 5 s in this build and in the one ``PYTHON`` imports, side by side (a worker process
each, runs interleaved), on one core and with the default ``parallel=True``, and prints the ratios. Run:

    python benches/cold_plan.py [--runs 30] [--targets 20] [--refusals 40] [--baseline PYTHON]
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import os
import platform
import subprocess
import sys
import time
from typing import Any

import numpy as np

import hoprs
from hoprs import planning

PARTS = ("setup", "swarms", "polish", "second round", "fallback")


class _TimedCore:
    """The compiled module, with the wall time of its last ``optimize`` call and that call's phases."""

    def __init__(self, core: Any) -> None:
        self.core = core
        self.seconds = 0.0
        self.phases: tuple[float, ...] = (0.0,) * len(PARTS)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.core, name)

    def optimize(self, *args: Any, **kwargs: Any) -> Any:
        started = time.perf_counter()
        raw = self.core.optimize(*args, **kwargs)
        self.seconds = time.perf_counter() - started
        self.phases = tuple(raw.get("phases", self.phases))
        return raw


CORE = _TimedCore(planning._hoprs)
planning._hoprs = CORE  # type: ignore[assignment]

WORKER = """
import sys, time, hoprs
for line in sys.stdin:
    duration, seed, parallel, *target = line.split()
    problem = hoprs.Problem(duration=float(duration))
    if target:
        problem = hoprs.Problem(duration=float(duration), target=tuple(float(v) for v in target))
    started = time.perf_counter()
    hoprs.optimize(problem, seed=int(seed), parallel=parallel == "1")
    print(time.perf_counter() - started, flush=True)
"""


def sample(problem: hoprs.Problem, seed: int) -> dict[str, float]:
    """One cold plan on one core, in ms per part."""
    started = time.perf_counter()
    hoprs.optimize(problem, seed=seed, parallel=False)
    total = time.perf_counter() - started
    parts = dict(zip(PARTS, CORE.phases, strict=True))
    parts["rest of the core"] = CORE.seconds - sum(CORE.phases)
    parts["Python around"] = total - CORE.seconds
    parts["total"] = total
    return {k: 1e3 * v for k, v in parts.items()}


def at(problem: hoprs.Problem, duration: float) -> hoprs.Problem:
    """``problem`` over a flight of ``duration``: the same motion sped up, its motors' limits with it."""
    k = problem.duration / duration
    limits = problem.robot.limits
    limits = dataclasses.replace(
        limits,
        speed=None if limits.speed is None else (limits.speed[0] * k, limits.speed[1] * k),
        acceleration=None
        if limits.acceleration is None
        else (limits.acceleration[0] * k * k, limits.acceleration[1] * k * k),
    )
    robot = dataclasses.replace(problem.robot, limits=limits, momentum=problem.robot.momentum * k)
    return dataclasses.replace(problem, robot=robot, duration=duration)


def cases(targets: int) -> dict[str, list[hoprs.Problem]]:
    rng = np.random.default_rng(0)
    stroke = []
    while len(stroke) < targets:
        target = (rng.uniform(-1, 1), rng.uniform(0, 0.45), rng.uniform(-0.5, 0.5))
        problem = hoprs.Problem(target=target)
        if any(r.name == "leg" and r.multiplier_high > 0 for r in hoprs.optimize(problem).limits):
            stroke.append(problem)
    four = hoprs.Limits(leg=(0.0, 0.45), hip=(-0.7, 0.2), speed=(0.3, 0.25), acceleration=(0.3, 0.3))
    return {
        "paper's problem": [hoprs.Problem()],
        f"{targets} random targets, stroke active": stroke,
        "all four limits active": [hoprs.Problem(robot=hoprs.Robot(limits=four), target=(-0.6, 0.2, 0.2))],
    }


def split_table(runs: int, targets: int) -> None:
    columns = (*PARTS, "rest of the core", "Python around", "total")
    print(f"cold plan, one core (parallel=False), medians in ms over {runs} interleaved runs per problem")
    print(f"{'problem':<34} {'T':>5} " + " ".join(f"{c:>12}" for c in columns))
    for name, problems in cases(targets).items():
        for duration in (5.0, 0.2):
            scaled = [at(p, duration) for p in problems]
            samples = [sample(p, seed) for seed in range(max(1, runs // len(scaled))) for p in scaled]
            medians = {c: np.median([s[c] for s in samples]) for c in columns}
            print(f"{name:<34} {duration:>5} " + " ".join(f"{medians[c]:12.3f}" for c in columns))


def refusal_table(count: int) -> None:
    limits = hoprs.Limits(leg=(0, 0.3), hip=(-1, 1), speed=(15, 3), acceleration=(300, 60))
    robot = hoprs.Robot(body_inertia=0.5, leg_mass=1.5, upper_leg=0.3, limits=limits)
    rng = np.random.default_rng(0)
    refused, planned = [], []
    for _ in range(count):
        target = (rng.uniform(-1, 1), rng.uniform(0, 0.3), rng.uniform(-0.5, 0.5))
        problem = hoprs.Problem.from_hop(1.5, 9.81, robot=robot, target=target)
        started = time.perf_counter()
        try:
            hoprs.optimize(problem, parallel=False)
            planned.append(time.perf_counter() - started)
        except hoprs.InfeasibleError:
            refused.append(time.perf_counter() - started)
    cold, refusal = 1e3 * np.median(planned), 1e3 * np.median(refused)
    print(
        f"\nrefusals: {count} random targets of a light robot on Problem.from_hop(1.5, 9.81) (T = "
        f"{hoprs.flight_time(1.5):.3f} s, four limits), one core: {len(refused)} refused, median {refusal:.2f} ms; "
        f"{len(planned)} planned, median {cold:.2f} ms; ratio {refusal / cold:.1f}"
    )


def side_by_side(baseline: str, runs: int, targets: int) -> None:
    """The paper's problem at 5 and 0.2 s and ``targets`` random stroke-active targets at 5 s, in this build and
    in ``baseline``'s, one core (``parallel=False``) and by default (``parallel=True``), one worker process
    per build, runs interleaved."""
    workers = {
        name: subprocess.Popen([python, "-c", WORKER], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        for name, python in (("this build", sys.executable), ("baseline", baseline))
    }
    stroke = [" ".join(f"{v!r}" for v in p.target) for p in cases(targets)[f"{targets} random targets, stroke active"]]
    jobs = {
        "paper's problem, T = 5 s": [("5.0", "")],
        "paper's problem, T = 0.2 s": [("0.2", "")],
        f"{targets} stroke-active targets, T = 5 s": [("5.0", t) for t in stroke],
    }
    times: dict[tuple[str, str, str], list[float]] = {}
    for seed in range(runs):
        for job, problems in jobs.items():
            duration, target = problems[seed % len(problems)]
            for parallel in ("0", "1"):
                for name, worker in workers.items():
                    assert worker.stdin is not None and worker.stdout is not None
                    worker.stdin.write(f"{duration} {seed} {parallel} {target}\n")
                    worker.stdin.flush()
                    times.setdefault((name, job, parallel), []).append(float(worker.stdout.readline()))
    for worker in workers.values():
        assert worker.stdin is not None
        worker.stdin.close()
        worker.wait()
    print(f"\nmedians of {runs} interleaved runs (ms): this build against {baseline}")
    print(f"{'problem':<34} {'one core':>9} {'before':>9} {'ratio':>6} {'default':>9} {'before':>9} {'ratio':>6}")
    for job in jobs:
        cells = []
        for parallel in ("0", "1"):
            new, old = (1e3 * np.median(times[(n, job, parallel)]) for n in workers)
            cells.append(f"{new:9.3f} {old:9.3f} {new / old:6.2f}")
        print(f"{job:<34} " + " ".join(cells))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--targets", type=int, default=20)
    parser.add_argument("--refusals", type=int, default=40)
    parser.add_argument("--baseline", default=None)
    args = parser.parse_args()
    print(f"hoprs {hoprs.__version__}, {platform.machine()}, {os.cpu_count()} cores, {datetime.date.today()}")
    if args.runs:
        split_table(args.runs, args.targets)
    if args.refusals:
        refusal_table(args.refusals)
    if args.baseline:
        side_by_side(args.baseline, args.runs, args.targets)


if __name__ == "__main__":
    main()
