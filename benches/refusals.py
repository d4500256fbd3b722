"""Wall time of requests whose theta target is out of reach, and of plans that take the same fallback.

A refusal runs the whole fallback: the search, the plan without limits and the continuation in the limits from
it, then the extreme of ``theta(T)`` toward the target within the limits (and the continuation in ``theta_f``
only where that extreme reaches the target or is not a KKT point) and the extreme the other way. Each case runs
``--repeats`` times; the script prints the median and the fastest (this machine's noise only ever adds time).
Run: ``python benches/refusals.py [--repeats 5]``; to compare two builds, run it in each, interleaved.
"""

from __future__ import annotations

import argparse
import statistics
import time

import hoprs

HOP = hoprs.Robot(
    body_inertia=0.5,
    leg_mass=1.5,
    upper_leg=0.3,
    limits=hoprs.Limits(leg=(0, 0.3), hip=(-1, 1), speed=(15, 3), acceleration=(300, 60)),
)
ALL = hoprs.Robot(limits=hoprs.Limits(leg=(0.0, 0.45), hip=(-0.7, 0.9), speed=(0.4, 0.3), acceleration=(0.4, 0.4)))
ACCELERATION = hoprs.Robot(limits=hoprs.Limits(leg=None, acceleration=(0.3, 0.3)))
SPEED = hoprs.Robot(limits=hoprs.Limits(leg=None, speed=(0.22, 0.25)))
CASES = {
    "hop 0.0123": hoprs.Problem.from_hop(1.5, 9.81, robot=HOP, target=(0.49, 0.2, 0.0123)),
    "hop 0.1": hoprs.Problem.from_hop(1.5, 9.81, robot=HOP, target=(0.49, 0.2, 0.1)),
    "hop -0.49": hoprs.Problem.from_hop(1.5, 9.81, robot=HOP, target=(0.49, 0.2, -0.49)),
    "hop 0.0051 (plans)": hoprs.Problem.from_hop(1.5, 9.81, robot=HOP, target=(0.49, 0.2, 0.0051)),
    "speed, Sec. 5 target": hoprs.Problem(robot=SPEED),
    "all four limits": hoprs.Problem(robot=ALL, target=(-0.0558, 0.0969, -0.1163)),
    "acceleration": hoprs.Problem(robot=ACCELERATION, target=(-0.3704, 0.0785, 0.4263)),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    for name, problem in CASES.items():
        times = []
        outcome = "plans"
        for _ in range(args.repeats):
            started = time.perf_counter()
            try:
                hoprs.optimize(problem)
            except hoprs.InfeasibleError:
                outcome = "refused"
            times.append(time.perf_counter() - started)
        print(f"{name:22s} {outcome:8s} median {statistics.median(times):.3f} s  fastest {min(times):.3f} s")


if __name__ == "__main__":
    main()
