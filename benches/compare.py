"""Wall time of one full pure-PSO plan (paper Sec. 5): hoprs against numba, numpy and SciPy + pyswarms.

What is measured: one complete swarm run on the Sec. 5 problem with fixed-step RK4 (200 steps, 40 per knot
interval), 15 particles x 500 iterations = 7515 objective evaluations, by

* ``hoprs``: ``hoprs.optimize(hoprs.Problem(rk4_steps=200), hoprs.Swarm(), seed=s)`` (default threads; a
  ``parallel=False`` row shows one thread, like the baselines; ``polish=False`` is passed when it exists);
* ``numba``: the same algorithm written for this benchmark and compiled with ``@numba.njit`` (one thread);
* ``numpy``: the same algorithm with all 15 particles moved and evaluated together as arrays;
* ``scipy+pyswarms``: ``CubicSpline(bc_type="natural")`` + ``solve_ivp(DOP853, rtol=1e-10)`` objective driven
  by pyswarms ``GlobalBestPSO`` for a few iterations, its time per evaluation extrapolated to 7515 evaluations
  (marked "extrapolated"; skipped when pyswarms is missing or with ``--skip-slow``).

The baselines (``benches/baselines.py``) first show that their cost equals ``hoprs.simulate(...).cost`` on
random knot values. Runs are interleaved (run r of every implementation, then run r+1), each with seed r,
after one untimed warm-up run of each (numba compiles there); the table gives medians. Random streams differ
between hoprs and the baselines, so their best costs are of the same size but not bit for bit equal.

Run from the repository root, with the ``bench`` extra installed (numba, scipy, pyswarms)::

    python benches/compare.py [--runs 7] [--skip-slow]
"""

from __future__ import annotations

import argparse
import atexit
import datetime
import inspect
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

sys.dont_write_bytecode = True  # keep benches/ free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402
from baselines import Setup, cost_numba, cost_numpy, pso_numba, pso_numpy, scipy_objective  # noqa: E402

import hoprs  # noqa: E402

PYSWARMS_ITERATIONS = 3


@dataclass
class Run:
    """One timed run: wall seconds for a full plan (extrapolated where marked), best cost, final error."""

    seconds: float
    cost: float
    error: float


@dataclass
class Row:
    name: str
    run: Callable[[int], Run]
    extrapolated: bool = False


def setup_from_hoprs(problem: hoprs.Problem, swarm: hoprs.Swarm) -> Setup:
    """The baselines' settings read from hoprs's own objects, so that both solve the same problem."""
    r = problem.robot
    assert r.momentum == 0.0 and problem.rk4_steps is not None
    return Setup(
        inertia_body=r.body_inertia,
        leg_mass=r.leg_mass,
        upper_leg=r.upper_leg,
        duration=problem.duration,
        intervals=problem.intervals,
        start=problem.start,
        target=problem.target,
        penalty=problem.penalty,
        rk4_steps=problem.rk4_steps,
        particles=swarm.particles,
        iterations=swarm.iterations,
        c1=swarm.c1,
        c2=swarm.c2,
        inertia=swarm.inertia,
        bounds=swarm.bounds,
        max_velocity=swarm.max_velocity,
    )


def final_error(s: Setup, q: Any) -> float:
    return float(np.linalg.norm(np.asarray(q) - np.asarray(s.target)))


def check_baselines(s: Setup, problem: hoprs.Problem) -> None:
    """Asserts that the numba and numpy costs equal hoprs.simulate's on random knot values; prints SciPy's."""
    rng = np.random.default_rng(2024)
    lo, hi = s.bounds
    lams = np.vstack([np.zeros(s.dimension), lo + (hi - lo) * rng.random((7, s.dimension))])
    ref = np.array([hoprs.simulate(problem, lam).cost for lam in lams])
    by_numba = np.array([cost_numba(s, lam)[0] for lam in lams])
    by_numpy = cost_numpy(s, lams)[0]
    by_scipy = np.array([scipy_objective(s, lam)[0] for lam in lams])

    def rel(a: Any, b: Any) -> float:
        return float(np.max(np.abs(a - b) / np.abs(b)))

    numba_numpy, numba_hoprs, numpy_hoprs = rel(by_numba, by_numpy), rel(by_numba, ref), rel(by_numpy, ref)
    print(f"consistency on {len(lams)} knot vectors (max relative cost difference):")
    print(f"  numba vs numpy            {numba_numpy:.1e}")
    print(f"  numba vs hoprs.simulate   {numba_hoprs:.1e}")
    print(f"  numpy vs hoprs.simulate   {numpy_hoprs:.1e}")
    print(f"  scipy vs hoprs.simulate   {rel(by_scipy, ref):.1e}  (adaptive DOP853 rtol=1e-10, not RK4-200)")
    assert max(numba_numpy, numba_hoprs, numpy_hoprs) < 1e-12, "baseline objective disagrees with hoprs"
    assert rel(by_scipy, ref) < 1e-6, "SciPy objective disagrees with hoprs"


def hoprs_row(problem: hoprs.Problem, swarm: hoprs.Swarm, **options: Any) -> Callable[[int], Run]:
    if "polish" in inspect.signature(hoprs.optimize).parameters:
        options["polish"] = False

    def run(seed: int) -> Run:
        started = time.perf_counter()
        res = hoprs.optimize(problem, swarm, seed=seed, **options)
        seconds = time.perf_counter() - started
        assert res.evaluations == swarm.particles * (swarm.iterations + 1)
        return Run(seconds, res.cost, res.final_error)

    return run


def numba_row(s: Setup) -> Callable[[int], Run]:
    def run(seed: int) -> Run:
        started = time.perf_counter()
        best, cost = pso_numba(s, seed)
        seconds = time.perf_counter() - started
        return Run(seconds, cost, final_error(s, cost_numba(s, best)[1]))

    return run


def numpy_row(s: Setup) -> Callable[[int], Run]:
    def run(seed: int) -> Run:
        started = time.perf_counter()
        best, cost = pso_numpy(s, seed)
        seconds = time.perf_counter() - started
        return Run(seconds, cost, final_error(s, cost_numpy(s, best)[1][0]))

    return run


def quiet_pyswarms() -> None:
    """pyswarms configures the root logger at INFO and writes ``report.log`` into the working directory on
    import; point it at a logging config without handlers instead."""
    folder = tempfile.mkdtemp(prefix="hoprs-bench-")
    path = os.path.join(folder, "logging.yaml")
    with open(path, "w") as f:
        f.write("version: 1\ndisable_existing_loggers: false\nroot: {level: WARNING, handlers: []}\n")
    os.environ["LOG_CFG"] = path

    def cleanup() -> None:
        os.remove(path)
        os.rmdir(folder)

    atexit.register(cleanup)


def pyswarms_row(s: Setup) -> Callable[[int], Run]:
    from pyswarms.single import GlobalBestPSO

    lo, hi = s.bounds

    def run(seed: int) -> Run:
        evaluations = 0

        def objective(x: Any) -> Any:
            nonlocal evaluations
            evaluations += len(x)
            return np.array([scipy_objective(s, lam)[0] for lam in x])

        rng = np.random.default_rng(seed)
        # pyswarms draws its initial velocities and r1, r2 from the legacy global stream.
        np.random.seed(seed)  # noqa: NPY002
        started = time.perf_counter()
        opt = GlobalBestPSO(
            s.particles,
            s.dimension,
            options={"c1": s.c1, "c2": s.c2, "w": s.inertia[0]},
            bounds=(np.full(s.dimension, lo), np.full(s.dimension, hi)),
            velocity_clamp=(-s.max_velocity, s.max_velocity),
            bh_strategy="nearest",
            init_pos=lo + (hi - lo) * rng.random((s.particles, s.dimension)),
        )
        cost, best = opt.optimize(objective, iters=PYSWARMS_ITERATIONS, verbose=False)
        seconds = (time.perf_counter() - started) / evaluations * s.evaluations
        return Run(seconds, float(cost), final_error(s, scipy_objective(s, best)[1]))

    return run


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7, help="timed runs per implementation (default 7)")
    parser.add_argument("--skip-slow", action="store_true", help="skip the SciPy + pyswarms row")
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error("--runs must be >= 1")

    problem, swarm = hoprs.Problem(rk4_steps=200), hoprs.Swarm()
    s = setup_from_hoprs(problem, swarm)
    print(f"hoprs {hoprs.__version__}, numpy {np.__version__}, Python {platform.python_version()}")
    print(
        f"machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
        f"os.cpu_count() = {os.cpu_count()}"
    )
    print(f"date: {datetime.datetime.now().astimezone().isoformat(timespec='seconds')}")
    print(
        f"problem: Sec. 5, RK4 {s.rk4_steps} steps; swarm {s.particles} x {s.iterations} iterations = "
        f"{s.evaluations} evaluations per run"
    )
    print(f"runs: {args.runs} per implementation, interleaved, seeds 0..{args.runs - 1}, 1 warm-up; medians")
    check_baselines(s, problem)

    rows = [
        Row("hoprs", hoprs_row(problem, swarm)),
        Row("hoprs parallel=False", hoprs_row(problem, swarm, parallel=False)),
        Row("numba @njit", numba_row(s)),
        Row("numpy (vectorised)", numpy_row(s)),
    ]
    if args.skip_slow:
        print("note: --skip-slow: SciPy + pyswarms row skipped")
    else:
        try:
            quiet_pyswarms()
            rows.append(Row("scipy+pyswarms", pyswarms_row(s), extrapolated=True))
        except ImportError:
            print("note: pyswarms is not installed (pip install 'hoprs[bench]'): SciPy + pyswarms skipped")

    for row in rows:  # warm-up, untimed: numba compiles here
        row.run(0)
    results: dict[str, list[Run]] = {row.name: [] for row in rows}
    for r in range(args.runs):
        for row in rows:
            results[row.name].append(row.run(r))

    reference = statistics.median(run.seconds for run in results["hoprs"])
    print()
    header = (
        f"{'implementation':<22} {'median s/run':>13} {'x hoprs':>9} {'ns/eval':>11} "
        f"{'best cost (median)':>19} {'final error (median)':>21}"
    )
    print(header)
    print("-" * len(header))
    for row in rows:
        runs = results[row.name]
        seconds = statistics.median(run.seconds for run in runs)
        cost = statistics.median(run.cost for run in runs)
        error = statistics.median(run.error for run in runs)
        ratio = f"{seconds / reference:.1f}" if row.extrapolated else f"{seconds / reference:.2f}"
        note = f"  extrapolated from {PYSWARMS_ITERATIONS} iterations" if row.extrapolated else ""
        print(
            f"{row.name:<22} {seconds:>13.4g} {ratio:>9} {seconds / s.evaluations * 1e9:>11.0f} "
            f"{cost:>19.6g} {error:>21.3e}{note}"
        )
    print()
    print(
        f"s/run: wall time of one full plan ({s.evaluations} evaluations, PSO bookkeeping included); "
        f"ns/eval = s/run / {s.evaluations}."
    )
    if any(row.extrapolated for row in rows):
        print(
            f"scipy+pyswarms: time per evaluation over {PYSWARMS_ITERATIONS} pyswarms iterations, times "
            f"{s.evaluations}; its best cost and error are after {PYSWARMS_ITERATIONS} iterations only."
        )


if __name__ == "__main__":
    main()
