"""A cold plan for the robot as built next to one for the paper's robot, on the same targets, interleaved on
one core; medians of ``--runs``. The robots: the paper's (Eq. 3), a 20 kg body (Eq. 3 with the reduced mass,
the same fast path), a 20 kg body with a 2.5 kg thigh and the hip at its centre of mass (the momentum map,
no trigonometry), and the same with the hip 8 cm off (the whole map). Run: ``python benches/multibody.py``."""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

import hoprs

THIGH = {"body_mass": 20.0, "thigh_mass": 2.5, "thigh_inertia": 0.04, "thigh_com": (0.2, 0.0), "foot_inertia": 0.02}
ROBOTS = {
    "paper (Eq. 3)": hoprs.Robot(),
    "20 kg body (reduced mass)": hoprs.Robot(body_mass=20.0),
    "thigh, hip at the centre": hoprs.Robot(**THIGH),  # type: ignore[arg-type]
    "thigh, hip 8 cm off": hoprs.Robot(**THIGH, hip=(0.08, -0.03)),  # type: ignore[arg-type]
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=15)
    parser.add_argument("--targets", type=int, default=4, help="random targets beside the paper's")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    targets = [hoprs.Problem().target] + [
        tuple(rng.uniform([-0.6, 0.05, -0.2], [0.6, 0.4, 0.2])) for _ in range(args.targets)
    ]
    times: dict[str, list[float]] = {name: [] for name in ROBOTS}
    for _ in range(args.runs):
        for name, robot in ROBOTS.items():
            elapsed = 0.0
            for target in targets:
                problem = hoprs.Problem(robot=robot, target=target)
                started = time.perf_counter()
                res = hoprs.optimize(problem, parallel=False)
                elapsed += time.perf_counter() - started
                assert res.ok, (name, target, res.problems)
            times[name].append(1e3 * elapsed / len(targets))
    print(f"hoprs {hoprs.__version__}, {platform.machine()}, {os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}")
    print(f"cold plan on one core, mean over {len(targets)} targets, median of {args.runs} interleaved runs")
    paper = np.median(times["paper (Eq. 3)"])
    for name, values in times.items():
        print(f"{name:<28} {np.median(values):8.2f} ms   {np.median(values) / paper:5.2f}x the paper's")


if __name__ == "__main__":
    main()
