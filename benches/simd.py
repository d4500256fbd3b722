"""A cold plan on each SIMD build of the hot loops (``HOPRS_SIMD``: ``avx512``, ``avx2``, ``portable``), one core:
the paper's Sec. 5 problem (``hoprs.optimize(hoprs.Problem(), seed=s, parallel=False)``), the quadruped's case of
``tests/tree_cases.py`` (``examples/quadruped.xml``, its MJCF ranges pressing) and the bounded quadruped (the
same with ``tests/test_tree_limits.py``'s speed and acceleration bounds). One worker process per build (the
build is chosen once per process), the plans interleaved seed by seed and build by build (the builds' order
turned each round), each timed by the worker thread's CPU time (``time.thread_time``); medians, each robot's
ratio to the paper's on the same build, the quartiles of the seeds' ratios, and whether every build's plans are
the same bits. A processor without a build runs its widest (the table says which ran). Run:

    python benches/simd.py [--runs 10] [--builds avx512,avx2,portable]
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import os
import platform
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

#: The bounded quadruped's speed and acceleration bounds, as ``tests/test_tree_limits.py``'s ``LIMITS``.
BOUNDS = {"speed": {"front_hip": 6.0}, "acceleration": {"rear_hip": 110.0}}
CASES = ("paper", "quadruped", "bounded quadruped")


def worker() -> None:
    """Plans ``case seed`` per line of stdin, answering ``seconds energy-bits params-bits`` per line."""
    sys.path.insert(0, os.path.join(HERE, "..", "tests"))
    from tree_cases import problem_of

    import hoprs

    problems = {
        "paper": hoprs.Problem(),
        "quadruped": problem_of("quadruped"),
        "bounded quadruped": problem_of("quadruped", **BOUNDS),
    }
    print(hoprs._hoprs.simd_build(), flush=True)
    for line in sys.stdin:
        case, seed = line.rsplit(" ", 1)
        began = time.thread_time()
        plan = hoprs.optimize(problems[case], seed=int(seed), parallel=False)
        spent = time.thread_time() - began
        print(f"{spent!r} {plan.energy.hex()} {hashlib.sha256(plan.params.tobytes()).hexdigest()}", flush=True)


class Worker:
    """A worker process on one build."""

    def __init__(self, build: str) -> None:
        env = {**os.environ, "HOPRS_SIMD": build}
        self.process = subprocess.Popen(
            [sys.executable, __file__, "--worker"], env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )
        assert self.process.stdout is not None
        self.runs = self.process.stdout.readline().strip()

    def plan(self, case: str, seed: int) -> tuple[float, str]:
        """The plan's thread CPU time [s] and its bits (energy and knot values)."""
        assert self.process.stdin is not None and self.process.stdout is not None
        self.process.stdin.write(f"{case} {seed}\n")
        self.process.stdin.flush()
        spent, *bits = self.process.stdout.readline().split()
        return float(spent), " ".join(bits)

    def close(self) -> None:
        assert self.process.stdin is not None
        self.process.stdin.close()
        self.process.wait()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=10, help="seeds 0 .. runs - 1")
    parser.add_argument("--builds", default="avx512,avx2", help="HOPRS_SIMD values, comma-separated")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker()
        return
    builds = args.builds.split(",")
    workers = {build: Worker(build) for build in builds}
    load = os.getloadavg()[0]
    for w in workers.values():
        for case in CASES:
            w.plan(case, 1000)  # warm: the first plan of a process pays for its set-up
    times = {(b, c): [] for b in builds for c in CASES}
    bits: dict[tuple[str, int], set[str]] = {}
    for seed in range(args.runs):
        turned = builds[seed % len(builds) :] + builds[: seed % len(builds)]
        for case in CASES:
            for build in turned:
                spent, got = workers[build].plan(case, seed)
                times[build, case].append(spent)
                bits.setdefault((case, seed), set()).add(got)
    for w in workers.values():
        w.close()
    machine = f"{platform.machine()} {os.cpu_count()} cores"
    print(f"# {datetime.date.today()} {machine}, seeds 0-{args.runs - 1} interleaved, thread CPU time, one core")
    print(f"# load average {load:.1f} before, {os.getloadavg()[0]:.1f} after")
    first = builds[0]
    print(f"| HOPRS_SIMD | runs | robot | ms median | x paper | seeds' x paper, quartiles | seeds' x {first}, median |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for build in builds:
        paper = np.array(times[build, "paper"])
        for case in CASES:
            spent = np.array(times[build, case])
            ratio = float(np.median(spent) / np.median(paper))
            low, high = np.percentile(spent / paper, [25, 75])
            slower = float(np.median(spent / np.array(times[first, case])))
            print(
                f"| {build} | {workers[build].runs} | {case} | {1e3 * np.median(spent):.3f} | {ratio:.1f} "
                f"| {low:.1f}-{high:.1f} | {slower:.2f} |"
            )
    same = all(len(found) == 1 for found in bits.values())
    print(f"every build's plans the same bits: {same}")


if __name__ == "__main__":
    main()
