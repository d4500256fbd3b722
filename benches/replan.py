"""Closed loop in flight, measured: each MuJoCo robot of ``examples/`` flown by ``hoprs.Replanner`` with the
planner's model 10% off in the body and thigh masses, a takeoff body rate it was not told of, servo lag and
sensor noise; the landing errors open and closed loop, and the time of every tick on one core, split into the
core's replan (``Tick.replan_time``: the shrunk problem, the warm-started polish and the plan put in force,
timed in Rust) and the Python around it (the measurement's checks, the call, the log's row).

Two parts. The flight of the replanning tutorial (5 s, 200 Hz, 0.02 rad/s, a 10 ms lag the replanner is not
told of, ``budget=None``), three seeds per robot; it writes ``docs/figures/replan_times.png`` (the replan times)
and ``docs/figures/replan_flight.png`` (the last robot's flight with seed 0). Then real hops (``--hops``): flights
of 0.25-0.6 s, a takeoff rate of 0.3 rad/s, true lags of 5-20 ms believed 20% short, loops of 200-1000 Hz with a
budget of one tick: the landing, the ticks that came late (by the wall clock, and by the tick's own CPU time),
those that kept the plan in force and the tick's time (median, p99).
The replans' RK4 error against their steps (``--rk4``), what ``hoprs.Replanner``'s default ``rk4_steps`` rests
on. Run: ``python benches/replan.py [--core 0] [--seeds 3] [--hops | --rk4] [--robots heavy_thigh.xml]
[--out docs/figures]``."""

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
from hoprs.plotting import flight_figure, new_figure, save

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
ROBOTS = ("paper_20kg.xml", "paper_20kg_planar.xml", "heavy_thigh.xml")
# A hop's target: the hopper's leg strokes 0 to 0.15 m, and a target on a range's end is one a lagging servo
# whose command keeps within the range reaches only as t -> infinity (as in benches/hop_servos.py).
TARGET = (-0.4, 0.15, 0.1)
TARGETS = {"hopper.xml": (-0.4, 0.1, 0.1)}
# The hops fly every robot of examples/; the hopper at MuJoCo's step of 1e-4 s, where the stiff servo that plays
# the lag's output follows a fast-stopping joint (as tests/test_servo.py flies it).
HOPPERS = (*ROBOTS, "hopper.xml")
TIMESTEPS = {"hopper.xml": 1e-4}


def mistaken(name: str, **problem: object) -> hoprs.Problem:
    truth = hoprs.Robot.from_mjcf(EXAMPLES / name)
    assert truth.body_mass is not None
    model = dataclasses.replace(truth, body_mass=1.1 * truth.body_mass, thigh_mass=1.1 * truth.thigh_mass)
    return hoprs.Problem(robot=model, **problem)  # type: ignore[arg-type]


def timed(replanner: hoprs.Replanner, cpu: list[float] | None = None) -> list[float]:
    """Wraps ``replanner.step`` to record each tick's wall time [s] on the calling thread (and into ``cpu`` its
    CPU time on that thread, which the core's replan runs on too: what other processes' slices cannot
    inflate)."""
    ticks: list[float] = []
    step = replanner.step

    def stepped(*args: object, **kwargs: float) -> hoprs.Tick:
        began, used = time.perf_counter(), time.thread_time()
        out = step(*args, **kwargs)  # type: ignore[arg-type]
        ticks.append(time.perf_counter() - began)
        if cpu is not None:
            cpu.append(time.thread_time() - used)
        return out

    replanner.step = stepped  # type: ignore[method-assign]
    return ticks


def flight(name: str, seed: int) -> tuple[hoprs.mujoco.Flight, list[float]]:
    replanner = hoprs.Replanner(mistaken(name), rate=200.0, budget=None)
    ticks = timed(replanner)
    return fly(EXAMPLES / name, replanner, body_rate=0.02, servo_lag=0.01, noise=1e-4, seed=seed), ticks


def tutorial(seeds: int, out: Path) -> None:
    print("the tutorial's flight: 5 s, 200 Hz, body rate 0.02 rad/s, 10 ms servo lag, budget None")
    print(
        f"{'robot':24} {'seed':>4} {'open loop theta':>16} {'closed loop theta':>18} {'psi, l landed':>20} "
        f"{'replans':>8} {'median':>9} {'p90':>9} {'max':>9}"
    )
    times: dict[str, list[float]] = {}
    python: list[float] = []
    shown = None
    for name in ROBOTS:
        for seed in range(seeds):
            last, ticks = flight(name, seed)
            if seed == 0:
                shown = last
            spent = [t.replan_time for t in last.log if t.replanned]
            python.extend(w - t.replan_time for w, t in zip(ticks, last.log, strict=True) if t.replanned)
            times.setdefault(name, []).extend(w for w, t in zip(ticks, last.log, strict=True) if t.replanned)
            e, o = last.landing_error, last.open_loop_error
            print(
                f"{name:24} {seed:4d} {math.degrees(o[2]):+12.4f} deg {math.degrees(e[2]):+14.4f} deg "
                f"{e[0]:+9.1e} {e[1]:+9.1e} {len(spent):8d} {1e3 * np.median(spent):6.3f} ms "
                f"{1e3 * np.percentile(spent, 90):6.3f} ms {1e3 * max(spent):6.3f} ms"
            )
    every = 1e3 * np.concatenate([np.asarray(v) for v in times.values()])
    print(
        f"all replanning ticks: {every.size}, median {np.median(every):.3f} ms, 90% within "
        f"{np.percentile(every, 90):.3f} ms, 99% within {np.percentile(every, 99):.3f} ms (the tick is 5 ms); "
        f"the Python around the core: median {1e3 * np.median(python):.3f} ms"
    )
    out.mkdir(parents=True, exist_ok=True)
    figure = new_figure(6.4, 3.4)
    axes = figure.subplots()
    bins = np.linspace(0.0, 1.0, 51)
    for name, v in times.items():
        axes.hist(
            1e3 * np.asarray(v),
            bins=bins,
            histtype="step",
            linewidth=1.4,
            label=f"{name} (median {1e3 * np.median(v):.3f} ms)",
        )
    axes.axvline(0.25, color="C3", linestyle="--", linewidth=1.0, label="0.25 ms")
    axes.set_xlabel("tick time [ms], one core (the Python step with the core's replan)")
    axes.set_ylabel("replans")
    axes.legend(fontsize=8)
    axes.grid(alpha=0.3)
    print(f"wrote {save(figure, out / 'replan_times.png')}")
    assert shown is not None
    print(f"wrote {save(flight_figure(shown), out / 'replan_flight.png')}")


def hops(seeds: int, robots: tuple[str, ...]) -> None:
    print()
    print("real hops: body rate 0.3 rad/s, true lag believed 0.8x, noise 1e-4, budget one tick; the worst over seeds")
    print(
        "late: ticks over their budget (wall); CPU late: those whose own CPU time was; kept: ticks that kept the "
        "plan in force (late, stopped at the deadline or stalled)"
    )
    print(
        f"{'robot':22} {'T [s]':>6} {'lag':>5} {'rate':>6} {'theta [deg]':>12} {'psi, l':>8} {'late':>5} "
        f"{'CPU late':>8} {'kept':>5} {'tick median':>12} {'p99':>9} {'core median':>12}"
    )
    for name in robots:
        for duration in (0.25, 0.4, 0.6):
            problem = mistaken(name, duration=duration, target=TARGETS.get(name, TARGET))
            plan = hoprs.optimize(problem)
            for lag in (0.005, 0.01, 0.02):
                for rate in (200.0, 500.0, 1000.0):
                    theta = joints = 0.0
                    late = cpu_late = kept = 0
                    ticks: list[float] = []
                    core: list[float] = []
                    for seed in range(seeds):
                        rp = hoprs.Replanner(problem, rate=rate, plan=plan, servo_lag=0.8 * lag)
                        cpu: list[float] = []
                        walls = timed(rp, cpu)
                        f = fly(
                            EXAMPLES / name,
                            rp,
                            body_rate=0.3,
                            servo_lag=lag,
                            noise=1e-4,
                            seed=seed,
                            timestep=TIMESTEPS.get(name),
                        )
                        theta = max(theta, abs(math.degrees(f.theta_error)))
                        joints = max(joints, float(np.abs(f.landing_error[:2]).max()))
                        late += sum(1 for t in f.log if "over the budget" in t.status)
                        cpu_late += sum(1 for c in cpu if c > 1.0 / rate)
                        kept += sum(1 for t in f.log if t.status.startswith("kept"))
                        ran = [k for k, t in enumerate(f.log) if t.replan_time > 0]
                        ticks.extend(walls[k] for k in ran)
                        core.extend(f.log[k].replan_time for k in ran)
                    tick = 1e3 * np.asarray(ticks)
                    print(
                        f"{name:22} {duration:6.2f} {1e3 * lag:3.0f}ms {rate:6.0f} {theta:12.4f} {joints:8.1e} "
                        f"{late:5d} {cpu_late:8d} {kept:5d} {np.median(tick):9.3f} ms "
                        f"{np.percentile(tick, 99):6.3f} ms {1e3 * np.median(core):9.3f} ms",
                        flush=True,
                    )


def rk4(robots: tuple[str, ...]) -> None:
    """The error of a replan's ``theta(T)`` against its fixed RK4 steps: each flight's first plan flown with that
    many steps against 2,000. The knots are uniform over the flight, so the error depends on the steps per
    knot interval, not on the flight's length."""
    print()
    print("theta(T) of a flight's first plan, fixed RK4 steps against 2,000 (rad); 5 knot intervals")
    counts = (10, 15, 20, 30, 50)
    print(f"{'robot':22} {'T [s]':>6} " + " ".join(f"{n:>8}" for n in counts))
    for name in robots:
        # Real hops, then the Sec. 5 task (5 s, the paper's target where the leg's stroke has it), whose
        # swings are wider.
        for duration in (0.25, 0.4, 0.6, 5.0):
            target = TARGETS.get(name, TARGET if duration < 1.0 else hoprs.Problem().target)
            problem = mistaken(name, duration=duration, target=target)
            plan = hoprs.optimize(problem)

            def theta(steps: int, problem: hoprs.Problem = problem, plan: hoprs.Result = plan) -> float:
                flown = dataclasses.replace(problem, rk4_steps=steps, rk4_tolerance=None)
                return float(hoprs.simulate(flown, plan.params).final_state[2])

            exact = theta(2000)
            errors = " ".join(f"{abs(theta(n) - exact):8.1e}" for n in counts)
            print(f"{name:22} {duration:6.2f} {errors}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--core", type=int, default=0, help="the one core to run on (-1: any)")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--hops", action="store_true", help="real hops only, not the tutorial's flight")
    parser.add_argument("--rk4", action="store_true", help="the replans' RK4 error against their steps only")
    parser.add_argument("--robots", nargs="+", help="the robots of examples/ to fly (default: all)")
    parser.add_argument("--out", default=str(Path(__file__).resolve().parent.parent / "docs" / "figures"))
    args = parser.parse_args()
    if args.core >= 0 and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.core})
    print(f"hoprs {hoprs.__version__}, {platform.machine()}, {os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}")
    if args.rk4:
        rk4(tuple(args.robots or HOPPERS))
    elif args.hops:
        hops(args.seeds, tuple(args.robots or HOPPERS))
    else:
        tutorial(args.seeds, Path(args.out))


if __name__ == "__main__":
    main()
