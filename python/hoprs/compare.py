"""The comparison that motivates the paper: spline against Fourier controls, and the swarm against the
earlier optimisers of its ref. [8] (BFGS and a genetic algorithm), on the same problem, integrator and budget.

Both bases get the same number of parameters: the spline with ``N`` knot intervals has ``N - 1`` free values
per control and the Fourier series with ``K`` harmonics ``2 K + 1``, so ``N = 2 K + 2`` matches them (the
default ``K = 2``, ``N = 6``: ``D = 10``). Each method runs as the paper and ref. [8] do, without the polish,
unless ``polish=True``.

Both bases plan for the same robot, with its limits (by default the leg's stroke), and every row says how many
of its answers hold them. Where the core cannot hold a basis's limits it refuses the run rather than dropping
them: so far it searches a Fourier basis without its limits (reporting them from samples, as broken or held)
and refuses a Fourier basis with limits and the polish, so ``polish=True`` raises ``ValueError`` up front
until the core holds limits on a Fourier basis.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .config import Problem, Swarm
from .planning import optimize
from .results import Result

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["BASES", "METHODS", "Row", "compare", "controls_figure", "format_table", "matched_problems"]

METHODS = ("pso", "bfgs", "ga")
BASES = ("spline", "fourier")


@dataclass(frozen=True)
class Row:
    """One basis and method over the seeds: the distributions a reader compares."""

    basis: str
    method: str
    energy: np.ndarray
    final_error: np.ndarray
    start_input: np.ndarray
    end_input: np.ndarray
    evaluations: np.ndarray
    wall_time: np.ndarray
    within_limits: np.ndarray
    best: Result

    @property
    def limits_held(self) -> str:
        """How many of the row's answers hold every limit of the robot, as ``held/runs``."""
        return f"{int(self.within_limits.sum())}/{self.within_limits.size}"


def matched_problems(harmonics: int = 2, problem: Problem | None = None) -> dict[str, Problem]:
    """The spline and Fourier versions of ``problem`` (default: the paper's) with equal parameter counts."""
    base = Problem() if problem is None else problem
    intervals = 2 * harmonics + 2
    return {
        "spline": replace(base, basis="spline", intervals=intervals),
        "fourier": replace(base, basis="fourier", harmonics=harmonics, intervals=intervals),
    }


def compare(seeds: int = 30, harmonics: int = 2, polish: bool = False, problem: Problem | None = None) -> list[Row]:
    """Runs every basis x method over ``seeds`` seeds, for the same robot and limits on both bases."""
    problems = matched_problems(harmonics, problem)
    if polish:
        # The core refuses a basis whose limits it cannot hold under the polish: say so before any long run.
        for p in problems.values():
            optimize(p, Swarm(particles=2, iterations=1), seed=0, method="pso", polish=True)
    rows = []
    for basis, p in problems.items():
        for method in METHODS:
            runs = []
            for seed in range(seeds):
                started = time.perf_counter()
                result = optimize(p, seed=seed, method=method, polish=polish)
                runs.append((result, time.perf_counter() - started))
            results = [r for r, _ in runs]
            rows.append(
                Row(
                    basis=basis,
                    method=method,
                    energy=np.array([r.energy for r in results]),
                    final_error=np.array([r.final_error for r in results]),
                    start_input=np.array([np.abs(r.u[0]).max() for r in results]),
                    end_input=np.array([np.abs(r.u[-1]).max() for r in results]),
                    evaluations=np.array([r.evaluations for r in results]),
                    wall_time=np.array([t for _, t in runs]),
                    within_limits=np.array([r.within_limits for r in results], dtype=bool),
                    best=min(results, key=lambda r: r.cost),
                )
            )
    return rows


def format_table(rows: list[Row]) -> str:
    """The comparison as a text table: medians with min and max of the energy, and how many answers hold the
    robot's limits."""
    header = (
        f"{'basis':<8} {'method':<6} {'E median':>9} {'E min':>8} {'E max':>8} {'error med':>9} "
        f"{'|u(0)| med':>10} {'|u(T)| med':>10} {'in limits':>9} {'evals med':>9} {'ms med':>7}"
    )
    lines = [header, "-" * len(header)]
    for r in rows:
        lines.append(
            f"{r.basis:<8} {r.method:<6} {np.median(r.energy):9.5f} {r.energy.min():8.5f} {r.energy.max():8.5f} "
            f"{np.median(r.final_error):9.1e} {np.median(r.start_input):10.1e} {np.median(r.end_input):10.1e} "
            f"{r.limits_held:>9} {np.median(r.evaluations):9.0f} {1e3 * np.median(r.wall_time):7.1f}"
        )
    return "\n".join(lines)


def controls_figure(rows: list[Row]) -> Figure:
    """The best spline and the best Fourier control law, overlaid: the spline starts and ends at rest."""
    from .plotting import new_figure

    figure = new_figure(7.0, 4.6)
    axes = figure.subplots(2, 1, sharex=True)
    styles = {"spline": {"color": "C0", "linewidth": 1.8}, "fourier": {"color": "C1", "linewidth": 1.4}}
    for basis in BASES:
        best = min((r.best for r in rows if r.basis == basis), key=lambda res: res.cost)
        for c, ax in enumerate(axes):
            label = f"{basis} (E = {best.energy:.4f})"
            ax.plot(best.t, best.u[:, c], label=label, **styles[basis])
            ax.plot(best.t[[0, -1]], best.u[[0, -1], c], "o", color=styles[basis]["color"], markersize=4)
    for ax, name in zip(axes, (r"$u_1 = \dot\psi$ [rad/s]", r"$u_2 = \dot l$ [m/s]"), strict=True):
        ax.axhline(0.0, color="0.3", linewidth=0.8)
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[1].set_xlabel("t [s]")
    figure.suptitle("Best control laws: spline (zero at both ends) and Fourier", fontsize=10)
    return figure


def write_figure(rows: list[Row], out: Path) -> Path:
    """Writes :func:`controls_figure` as ``compare_controls.png`` into the folder ``out``."""
    from .plotting import save

    out.mkdir(parents=True, exist_ok=True)
    return save(controls_figure(rows), out / "compare_controls.png")
