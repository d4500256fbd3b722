"""The study behind the defaults the paper leaves open: the penalty ``mu``, the search box and velocity clamp.

For each setting, the Sec. 5 problem is planned with the paper's pure PSO over many seeds; the table gives the
final error and energy distributions and how often the leg stays within its stroke. Run:

    python benches/defaults_study.py [--seeds 30]
"""

from __future__ import annotations

import argparse
import inspect

import numpy as np

import hoprs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=30)
    args = parser.parse_args()
    pure = {"polish": False} if "polish" in inspect.signature(hoprs.optimize).parameters else {}
    print(f"Sec. 5 problem, pure PSO (15 x 500), 200-step RK4, {args.seeds} seeds per row")
    print(
        f"{'mu':>7} {'box':>5} {'v_max':>5} | {'error med':>9} {'error max':>9} | "
        f"{'E min':>7} {'E med':>7} {'E max':>7} | {'in stroke':>9}"
    )
    for penalty in (1e3, 1e4, 1e5, 1e6):
        for box in (0.5, 1.0, 2.0):
            problem = hoprs.Problem(penalty=penalty)
            swarm = hoprs.Swarm(bounds=(-box, box), max_velocity=0.2 * box)
            runs = [hoprs.optimize(problem, swarm, seed=s, **pure) for s in range(args.seeds)]
            errors = np.array([r.final_error for r in runs])
            energies = np.array([r.energy for r in runs])
            inside = np.mean([r.within_limits for r in runs])
            print(
                f"{penalty:7.0e} {box:5.1f} {0.2 * box:5.2f} | {np.median(errors):9.2e} {errors.max():9.2e} | "
                f"{energies.min():7.4f} {np.median(energies):7.4f} {energies.max():7.4f} | {inside:9.0%}"
            )


if __name__ == "__main__":
    main()
