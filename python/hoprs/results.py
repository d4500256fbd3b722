"""What a run returns: the planned motion, the numbers that judge it, and the settings that made it."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from . import storage
from .config import Problem, Swarm
from .summary import html_table

__all__ = ["Result", "Trajectory"]

Array = npt.NDArray[np.float64]
_T = TypeVar("_T", bound="Trajectory")


def _frozen(a: Any) -> Array:
    out = np.array(a, dtype=np.float64)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A motion for given knot values ``params``: samples ``t`` (n,), ``q`` (n, 3), ``u`` (n, 2), its exact
    ``energy``, ``cost`` (Eq. 6) and ``final_state`` ``q(T)``, and each control's cubic pieces per knot
    interval (``u_pieces[c, i] = (a, b, c, d)`` of ``a + b s + c s^2 + d s^3``, ``s = t - knots[i]``)."""

    problem: Problem
    params: Array
    t: Array
    q: Array
    u: Array
    energy: float
    cost: float
    final_state: Array
    knots: Array
    u_pieces: Array

    @property
    def final_error(self) -> float:
        """``|| q(T) - q_f ||``."""
        return float(np.linalg.norm(self.final_state - np.asarray(self.problem.target)))

    @property
    def terminal_residual(self) -> Array:
        """``q(T) - q_f`` per component."""
        residual: Array = self.final_state - np.asarray(self.problem.target, dtype=np.float64)
        return residual

    @property
    def max_extension(self) -> float:
        """The largest leg extension ``l`` over the samples."""
        return float(self.q[:, 1].max())

    @property
    def within_stroke(self) -> bool:
        """True when the sampled leg extension stays in ``[0, Robot.stroke]``."""
        stroke = self.problem.robot.stroke
        return bool(self.q[:, 1].min() >= -1e-12 and self.q[:, 1].max() <= stroke + 1e-12)

    @classmethod
    def _from_raw(cls, problem: Problem, raw: dict[str, Any]) -> dict[str, Any]:
        return {
            "problem": problem,
            "params": _frozen(raw["params"]),
            "t": _frozen(raw["t"]),
            "q": _frozen(raw["q"]),
            "u": _frozen(raw["u"]),
            "energy": float(raw["energy"]),
            "cost": float(raw["cost"]),
            "final_state": _frozen(raw["final_state"]),
            "knots": _frozen(raw["knots"]),
            "u_pieces": _frozen(np.stack([raw["u1_pieces"], raw["u2_pieces"]])),
        }

    @classmethod
    def from_raw(cls, problem: Problem, raw: dict[str, Any]) -> Trajectory:
        """Wraps the compiled core's output."""
        return cls(**cls._from_raw(problem, raw))

    def save(self, path: str | Path) -> Path:
        """Writes every field to ``path`` (an ``.npz`` archive, see :mod:`hoprs.storage`); :meth:`load` reads
        it back equal, arrays bit for bit."""
        return storage.write(self, path)

    @classmethod
    def load(cls: type[_T], path: str | Path) -> _T:
        """Reads a file written by :meth:`save`."""
        return storage.read(path, cls)

    def _repr_html_(self) -> str:
        return html_table(self)


@dataclass(frozen=True, eq=False)
class Result(Trajectory):
    """The outcome of :func:`hoprs.optimize`: the motion (as :class:`Trajectory`), the best cost over all
    swarms after each iteration ``history``, the swarms' objective ``evaluations``, whether a callback
    ``stopped`` the run early, the ``seed`` and settings, and the ``wall_time`` in seconds.

    When the run ``polished`` the swarms' answer into the constrained optimum: whether the polish
    ``polish_converged``, its SQP ``polish_iterations``, the ``kkt_residual`` ``max |grad E + A^T nu|`` and
    the ``multipliers`` ``nu`` of ``q(T) = q_f`` (per component ``psi, l, theta``); see also
    ``terminal_residual``. ``method``, ``starts``, ``subspace`` and ``search_steps`` (RK4 steps per knot interval of the
    swarms' evaluations, ``None`` for the problem's own integrator) record how the swarms searched."""

    swarm: Swarm = field(default_factory=Swarm)
    seed: int = 0
    history: Array = field(default_factory=lambda: _frozen([]))
    evaluations: int = 0
    stopped: bool = False
    wall_time: float = 0.0
    method: str = "pso"
    starts: int = 1
    subspace: bool = False
    search_steps: int | None = None
    polished: bool = False
    polish_converged: bool = False
    polish_iterations: int = 0
    kkt_residual: float = float("nan")
    multipliers: Array = field(default_factory=lambda: _frozen([np.nan] * 3))

    @classmethod
    def from_run(
        cls, problem: Problem, swarm: Swarm, run: dict[str, Any], raw: dict[str, Any], wall_time: float
    ) -> Result:
        """Wraps the compiled core's output of one run made with the ``optimize`` settings ``run``."""
        polished = "kkt_residual" in raw
        return cls(
            **cls._from_raw(problem, raw),
            swarm=swarm,
            seed=int(run["seed"]),
            history=_frozen(raw["history"]),
            evaluations=int(raw["evaluations"]),
            stopped=bool(raw["stopped"]),
            wall_time=wall_time,
            method=str(run["method"]),
            starts=int(run["starts"]),
            subspace=bool(run["subspace"]),
            search_steps=run["search_steps"],
            polished=polished,
            polish_converged=bool(raw.get("polish_converged", False)),
            polish_iterations=int(raw.get("polish_iterations", 0)),
            kkt_residual=float(raw.get("kkt_residual", np.nan)),
            multipliers=_frozen(raw.get("multipliers", [np.nan] * 3)),
        )

    def summary(self) -> str:
        """A compact table of what the run achieved."""
        target = np.asarray(self.problem.target)
        lines = [
            f"cost          {self.cost:.10g}",
            f"energy        {self.energy:.10g}",
            "final state   " + "  ".join(f"{v:+.10f}" for v in self.final_state) + "   (psi, l, theta)",
            "target        " + "  ".join(f"{v:+.10f}" for v in target),
            f"final error   {self.final_error:.3e}",
            f"u(0)          ({self.u[0, 0]:+.1e}, {self.u[0, 1]:+.1e})",
            f"u(T)          ({self.u[-1, 0]:+.1e}, {self.u[-1, 1]:+.1e})",
            f"leg extension max {self.max_extension:.4f} m of stroke {self.problem.robot.stroke:g} m"
            + ("" if self.within_stroke else "  (OUTSIDE the stroke)"),
            f"evaluations   {self.evaluations}"
            + ("  (stopped early)" if self.stopped else "")
            + f"  ({self.starts} swarm{'s' if self.starts > 1 else ''} of {self.swarm.particles} x "
            + f"{self.swarm.iterations}{', over the exact subspace' if self.subspace else ''})",
            (
                f"polish        {'converged' if self.polish_converged else 'NOT converged'} in "
                f"{self.polish_iterations} SQP iterations, KKT residual {self.kkt_residual:.1e}"
                if self.polished
                else "polish        off (the paper's pure PSO)"
            ),
            f"wall time     {self.wall_time * 1e3:.1f} ms",
        ]
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (
            f"Result(cost={self.cost:.6g}, energy={self.energy:.6g}, final_error={self.final_error:.2e}, "
            f"evaluations={self.evaluations}, seed={self.seed})"
        )
