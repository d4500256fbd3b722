"""The reach hoprs reports when it refuses a theta target, against an independent multi-start search for it.

Random targets of a light robot on a hop (``Problem.from_hop(1.5)``, four limits) are planned with
``hoprs.optimize``; for every refused one, SciPy's SLSQP maximises and minimises ``theta(T)`` subject to
``psi(T) = psi_f``, ``l(T) = l_f`` and every limit at ``--samples`` times (``tests/reference.py``'s
``scipy_limits``: CubicSpline controls and their exact antiderivatives), from ``--starts`` random knot values
each way (knot values within the motors' speeds, at a tenth, three tenths or all of them). ``theta(T)`` in
the SLSQP objective is ``hoprs.simulate``'s; the extreme it ends at is then checked
by the SciPy-only DOP853 model and between the samples on a grid ten times finer (to ``1e-3`` in each limit's
unit: SLSQP holds the limits at its samples only, and the accelerations of 300 rad/s^2 break theirs by about
``1e-4`` between them). The table gives both
ranges and their largest difference; a refusal is right where SLSQP finds nothing further out. Run:

    python benches/reach.py [--targets 40] [--starts 30] [--samples 2001]
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import time

import numpy as np
from scipy.optimize import minimize

import hoprs

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from reference import reference, scipy_limits

LIMITS = hoprs.Limits(leg=(0, 0.3), hip=(-1, 1), speed=(15, 3), acceleration=(300, 60))
ROBOT = hoprs.Robot(body_inertia=0.5, leg_mass=1.5, upper_leg=0.3, limits=LIMITS)


def reported(problem: hoprs.Problem) -> tuple[float, float] | str | None:
    """The range of ``theta(T)`` a refusal reports, ``"undecided"`` where hoprs neither plans nor refuses, or
    ``None`` where the target plans."""
    try:
        hoprs.optimize(problem)
    except hoprs.InfeasibleError as e:
        low, high = str(e).split("spans [")[1].split("]")[0].split(",")
        return float(low), float(high)
    except hoprs.UndecidedError:
        return "undecided"
    return None


def slsqp_reach(
    problem: hoprs.Problem, starts: int, samples: int, rng: np.random.Generator
) -> tuple[float, float, int]:
    """The lowest and highest ``theta(T)`` SLSQP reaches from ``starts`` random starts each way, within the
    limits at the samples and between them, and how many runs ended there."""
    g, fine = scipy_limits(problem, samples), scipy_limits(problem, 10 * samples)
    target = np.asarray(problem.target)
    end = np.array([problem.duration])

    def final(lam: np.ndarray) -> np.ndarray:
        return hoprs.simulate(problem, lam, samples=2).final_state

    found: dict[float, list[float]] = {1.0: [], -1.0: []}
    for _ in range(starts):
        # Knot values within the motors' speeds, at one of three scales of them.
        speed = np.repeat(np.asarray(problem.robot.limits.speed or (1.0, 1.0)), problem.dimension // 2)
        x0 = rng.uniform(-1, 1, problem.dimension) * speed * rng.choice([0.1, 0.3, 1.0])
        for sign in found:
            run = minimize(
                lambda lam, s=sign: -s * final(lam)[2],
                x0,
                constraints=[
                    {"type": "eq", "fun": lambda lam: final(lam)[:2] - target[:2]},
                    {"type": "ineq", "fun": g},
                ],
                method="SLSQP",
                options={"ftol": 1e-12, "maxiter": 300},
            )
            q = final(run.x)
            # SLSQP holds the limits at the samples; between them an acceleration of 300 rad/s^2 breaks its
            # limit by about 1e-4.
            if run.success and np.abs(q[:2] - target[:2]).max() < 1e-8 and fine(run.x).min() >= -1e-3:
                # The extreme as the SciPy-only model integrates it.
                found[sign].append(float(reference(problem, run.x, end)[-1, 2]))
    runs = len(found[1.0]) + len(found[-1.0])
    return min(found[-1.0], default=np.nan), max(found[1.0], default=np.nan), runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=40)
    parser.add_argument("--starts", type=int, default=30)
    parser.add_argument("--samples", type=int, default=2001)
    args = parser.parse_args()
    print(f"hoprs {hoprs.__version__}, {platform.machine()}, {os.cpu_count()} cores, {datetime.date.today()}")
    print(
        f"refused targets of {args.targets} random ones (light robot, a hop of {hoprs.flight_time(1.5):.3f} s, four "
        f"limits); SLSQP from {args.starts} random starts each way, limits at {args.samples} samples"
    )
    print(
        f"{'target':>30} {'hoprs low':>11} {'SLSQP low':>11} {'hoprs high':>11} {'SLSQP high':>11} {'runs':>5} {'s':>5}"
    )
    rng = np.random.default_rng(0)
    worst = 0.0
    refused = undecided = 0
    for _ in range(args.targets):
        target = (rng.uniform(-1, 1), rng.uniform(0, 0.3), rng.uniform(-0.5, 0.5))
        problem = hoprs.Problem.from_hop(1.5, 9.81, robot=ROBOT, target=target)
        reach = reported(problem)
        if reach is None:
            continue
        if isinstance(reach, str):
            undecided += 1
            print(f"{'(' + ', '.join(f'{v:.3f}' for v in target) + ')':>30} undecided")
            continue
        refused += 1
        started = time.perf_counter()
        low, high, runs = slsqp_reach(problem, args.starts, args.samples, rng)
        worst = max(worst, abs(low - reach[0]), abs(high - reach[1]))
        shown = "(" + ", ".join(f"{v:.3f}" for v in target) + ")"
        print(
            f"{shown:>30} {reach[0]:11.7f} {low:11.7f} {reach[1]:11.7f} {high:11.7f} {runs:5d} "
            f"{time.perf_counter() - started:5.0f}"
        )
    print(f"{refused} refused, {undecided} undecided; largest difference between the ranges {worst:.1e} rad")


if __name__ == "__main__":
    main()
