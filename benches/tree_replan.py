"""The trees' closed loop in MuJoCo on issue 25's flights, every link of every tree of ``examples/`` 10% heavy
in the planner's model in turn: an untold takeoff rate of 0.3 rad/s, servos lagging 10 ms believed 8 ms,
noise 1e-4, a 500 Hz loop with a budget of one tick. Per flight: the open loop's theta miss, the closed loop's
theta and worst joint error, the largest range breach, the late ticks, the heavy link's fitted scale on its mass
(the truth is 1/1.1, or 1.1 on every other link where the base is heavy; only ratios show, and the fit of the
masses and the inertias together is good in the motion it makes more than in each scale), and the ticks' time (median,
p99, of the core's step: the fit of the masses and the replan). ``--compare`` flies each case with the masses
fitted and without (``fit_masses=False``), interleaved.

Run from the repository root: ``python benches/tree_replan.py [--durations 0.3,0.4,0.5,0.6] [--seeds 1,2,3]
[--compare]`` (needs the ``mujoco`` extra)."""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))

from tree_cases import EXAMPLES, problem_of, tree_of

import hoprs
from hoprs.mujoco_tree import fly_tree

#: The tailed hopper's case asks for theta_f = 0.05, out of reach with its base or tail 10% heavy: those fly to
#: 0.04 and 0.03.
THETA = {("tailed_hopper", 0): 0.04, ("tailed_hopper", 3): 0.03}


def flown(name: str, body: int, duration: float, seed: int, fit_masses: bool) -> dict[str, float]:
    """One flight's figures."""
    tree = tree_of(name)
    masses, inertias = list(tree.masses), list(tree.inertias)
    masses[body] *= 1.1
    inertias[body] *= 1.1
    problem = problem_of(name)
    target = list(problem.values[1])
    target[-1] = THETA.get((name, body), target[-1])
    problem = dataclasses.replace(
        problem,
        tree=dataclasses.replace(tree, masses=tuple(masses), inertias=tuple(inertias)),
        duration=duration,
        target=tuple(target),
    )
    plan = hoprs.optimize(problem, seed=0)
    rp = hoprs.TreeReplanner(problem, 500, plan=plan, servo_lag=0.008, fit_masses=fit_masses)
    flight = fly_tree(os.path.join(EXAMPLES, f"{name}.xml"), rp, body_rate=0.3, servo_lag=0.010, noise=1e-4, seed=seed)
    times = np.array([tick.replan_time for tick in flight.log if tick.replan_time > 0])
    scales = rp.link_scales[0]  # on the masses
    return {
        "open": math.degrees(flight.open_loop_theta_error),
        "theta": math.degrees(flight.theta_error),
        "joint": float(np.abs(flight.landing_error[:-1]).max()),
        "breach": float(flight.breach.max()),
        "late": sum("over the budget" in tick.status for tick in flight.log),
        "ticks": len(flight.log),
        "scale": float(scales[body] / scales[0]) if body else float(scales[1] / scales[0]),
        "median": float(np.median(times)) * 1e3,
        "p99": float(np.percentile(times, 99)) * 1e3,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--durations", default="0.3,0.4,0.5,0.6")
    parser.add_argument("--seeds", default="1,2,3")
    parser.add_argument("--robots", default="knee_leg,tailed_hopper,quadruped,diver")
    parser.add_argument("--compare", action="store_true", help="also fly each case without fitting the masses")
    args = parser.parse_args()
    durations = [float(d) for d in args.durations.split(",")]
    seeds = [int(s) for s in args.seeds.split(",")]
    modes = [True, False] if args.compare else [True]
    print(f"load average {os.getloadavg()[0]:.2f}")
    print(
        "| robot | heavy link | T (s) | seed | fit | open loop (deg) | theta (deg) | worst joint | breach | late | "
        "scale | tick median / p99 (ms) | lands |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    landed = {mode: [0, 0] for mode in modes}
    for name in args.robots.split(","):
        links = ["base", *tree_of(name).joints]
        for body in range(len(links)):
            for duration in durations:
                for seed in seeds:
                    for mode in modes:
                        f = flown(name, body, duration, seed, mode)
                        ok = abs(f["theta"]) < 0.1 and f["joint"] < 2e-3 and f["breach"] == 0 and abs(f["open"]) > 3
                        landed[mode][0] += ok
                        landed[mode][1] += 1
                        print(
                            f"| {name} | {links[body]} | {duration:.1f} | {seed} | {'on' if mode else 'off'} | "
                            f"{f['open']:+.2f} | {f['theta']:+.4f} | {f['joint']:.1e} | {f['breach']:.0e} | "
                            f"{f['late']}/{f['ticks']} | {f['scale']:.4f} | {f['median']:.3f} / {f['p99']:.3f} | "
                            f"{'yes' if ok else 'no'} |",
                            flush=True,
                        )
    for mode, (ok, n) in landed.items():
        print(f"fit_masses={mode}: {ok} of {n} flights land (theta within 0.1 deg, every joint within 2e-3)")
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
