"""Real hops behind lagging servos, flown in MuJoCo: each robot of ``examples/`` planned 10% heavy in the body
and the thigh, a takeoff body rate of 0.3 rad/s it was not told of, sensor noise of 1e-4, the servos' true
first-order lag ``tau`` and the replanner told 0.8 ``tau``. First one hop (``heavy_thigh.xml``, 0.4 s, 500 Hz,
10 ms) with the servos sent the reference itself, led by the believed lag, led and fitted, and led by the true
lag; then flights of 0.25-0.6 s, lags of 5-20 ms and loops of 200-1000 Hz, led and fitted, each with its worst
landing error over ``--seeds`` seeds. Replans are never late here (``budget=None``), so the landings do not
depend on the machine's load. Every robot is flown at MuJoCo's step of 2e-4 s (``hopper.xml``'s own 2.5e-4 s is
its stance's), and the hopper lands its leg mid-stroke. Run: ``python benches/hop_servos.py [--seeds 2]``."""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import platform
import time
from pathlib import Path

import numpy as np

import hoprs
from hoprs.mujoco import fly

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
TARGET = (-0.4, 0.15, 0.1)
# Each robot and its target: the hopper's leg strokes 0 to 0.15 m, and a target on a range's end is one a lagging
# servo whose command keeps within the range reaches only as t -> infinity.
ROBOTS = {
    "paper_20kg.xml": TARGET,
    "paper_20kg_planar.xml": TARGET,
    "heavy_thigh.xml": TARGET,
    "hopper.xml": (-0.4, 0.1, 0.1),
}


def mistaken(name: str, duration: float) -> hoprs.Problem:
    truth = hoprs.Robot.from_mjcf(EXAMPLES / name)
    assert truth.body_mass is not None
    model = dataclasses.replace(truth, body_mass=1.1 * truth.body_mass, thigh_mass=1.1 * truth.thigh_mass)
    return hoprs.Problem(robot=model, duration=duration, target=ROBOTS[name])


def landing(name: str, plan: hoprs.Result, rate: float, lag: float, believed: float, fit: bool, seed: int) -> Row:
    rp = hoprs.Replanner(plan.problem, rate=rate, plan=plan, budget=None, servo_lag=believed, fit_lag=fit)
    flight = fly(EXAMPLES / name, rp, body_rate=0.3, servo_lag=lag, noise=1e-4, seed=seed, timestep=2e-4)
    return flight.open_loop_error, flight.landing_error


Row = tuple[np.ndarray, np.ndarray]


def worst(rows: list[Row]) -> tuple[float, float, float]:
    """The largest open-loop theta error [deg], closed-loop theta error [deg] and joint error over ``rows``."""
    return (
        max(abs(math.degrees(o[2])) for o, _ in rows),
        max(abs(math.degrees(e[2])) for _, e in rows),
        max(float(np.abs(e[:2]).max()) for _, e in rows),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=2)
    args = parser.parse_args()
    print(f"hoprs {hoprs.__version__}, {platform.machine()}, {os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}")
    seeds = range(args.seeds)
    plan = hoprs.optimize(mistaken("heavy_thigh.xml", 0.4))
    print("heavy_thigh.xml, a 0.4 s hop, 500 Hz, true lag 10 ms: the worst landing over the seeds")
    print(f"{'the servos are sent':42} {'theta [deg]':>12} {'psi, l':>10}")
    for label, believed, fit in (
        ("the reference (no lag told)", 0.0, False),
        ("the reference led by 8 ms", 0.008, False),
        ("the reference led by 8 ms, then fitted", 0.008, True),
        ("the reference led by the true 10 ms", 0.010, False),
    ):
        rows = [landing("heavy_thigh.xml", plan, 500.0, 0.01, believed, fit, s) for s in seeds]
        _, theta, joints = worst(rows)
        print(f"{label:42} {theta:12.4f} {joints:10.1e}")
    print()
    print("led by 0.8 x the true lag, fitted: the worst landing over the seeds")
    print(
        f"{'robot':22} {'T [s]':>6} {'lag [ms]':>9} {'rate [Hz]':>10} {'open theta':>11} {'theta [deg]':>12} "
        f"{'psi, l':>9}"
    )
    for name in ROBOTS:
        for duration in (0.25, 0.4, 0.6):
            plan = hoprs.optimize(mistaken(name, duration))
            for lag in (0.005, 0.01, 0.02):
                for rate in (200.0, 500.0, 1000.0):
                    rows = [landing(name, plan, rate, lag, 0.8 * lag, True, s) for s in seeds]
                    opened, theta, joints = worst(rows)
                    print(
                        f"{name:22} {duration:6.2f} {1e3 * lag:9.0f} {rate:10.0f} {opened:11.2f} {theta:12.4f} "
                        f"{joints:9.1e}"
                    )


if __name__ == "__main__":
    main()
