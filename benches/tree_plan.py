"""A cold plan of every example tree against the paper's robot, one core (``parallel=False``): the paper's
Sec. 5 problem (``hoprs.optimize()``) and each tree's 0.5 s flight of ``tests/test_tree_planning.py``, with
its ranges pressing, runs interleaved (one of each in turn, so that the machine's noise falls on all alike),
medians and each robot's ratio to the paper's. ``--cpu`` times the calling thread's CPU time
(``time.thread_time``) instead of the wall clock: on a machine shared with other work it tells builds apart
where wall times do not. Run:

    python benches/tree_plan.py [--runs 10] [--cpu]
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import time

import numpy as np

import hoprs

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests"))

from tree_cases import CASES, problem_of  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--cpu", action="store_true", help="the thread's CPU time, not the wall clock")
    args = parser.parse_args()
    clock = time.thread_time if args.cpu else time.perf_counter
    problems = {"paper (psi, l)": hoprs.Problem(), **{name: problem_of(name) for name in CASES}}
    times: dict[str, list[float]] = {name: [] for name in problems}
    energies: dict[str, float] = {}
    for run in range(args.runs):
        for name, problem in problems.items():
            began = clock()
            result = hoprs.optimize(problem, seed=run, parallel=False)
            times[name].append(clock() - began)
            energies[name] = result.energy
    paper = float(np.median(times["paper (psi, l)"]))
    kind = "thread CPU time" if args.cpu else "wall time"
    machine = f"{platform.machine()} {os.cpu_count()} cores"
    print(f"# {datetime.date.today()} {machine}, {args.runs} interleaved runs, {kind}")
    print("| robot | joints | ms median | x paper | energy |")
    print("| --- | --- | --- | --- | --- |")
    for name, problem in problems.items():
        joints = 2 if isinstance(problem, hoprs.Problem) else len(problem.tree.joints)
        median = float(np.median(times[name]))
        print(f"| {name} | {joints} | {1e3 * median:.1f} | {median / paper:.1f} | {energies[name]:.8g} |")


if __name__ == "__main__":
    main()
