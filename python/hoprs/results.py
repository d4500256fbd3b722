"""What a run returns: the planned motion, the numbers that judge it, and the settings that made it."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from . import storage
from .config import Problem, Swarm
from .summary import html_table

__all__ = ["LimitReport", "Result", "Status", "Trajectory"]

Array = npt.NDArray[np.float64]
_T = TypeVar("_T", bound="Trajectory")


def _frozen(a: Any) -> Array:
    out = np.array(a, dtype=np.float64)
    out.setflags(write=False)
    return out


# A limit counts as active, and as held, to this margin: the polish reaches a bound to rounding.
ACTIVE = 1e-9

#: A polished plan meets its target to this (the polish's own tolerance is 1e-12 per component).
POLISHED_TOLERANCE = 1e-9

#: An unpolished plan (the paper's pure PSO, or BFGS/GA raw) meets its target to this: the penalty's floor.
UNPOLISHED_TOLERANCE = 1e-3


class Status(str, enum.Enum):
    """How a plan ended: ``converged`` (a good plan: the target met, every limit held, and for a polished run
    the KKT conditions), ``not converged``, ``stopped early`` (a callback stopped the swarms and the
    plan is not good), ``infeasible`` (a batch row no motion within the limits can meet), or ``undecided`` (a
    batch row no motion found meets, which the search for ``theta(T)``'s reach cannot refuse)."""

    CONVERGED = "converged"
    NOT_CONVERGED = "not converged"
    STOPPED = "stopped early"
    INFEASIBLE = "infeasible"
    UNDECIDED = "undecided"


@dataclass(frozen=True)
class LimitReport:
    """One limit over a motion: its bounds ``low <= f(t) <= high``, the ``lowest`` and ``highest`` value of ``f``
    over ``[0, T]`` and when (exact extremes, for spline and Fourier controls alike; ``exact=False`` where they
    come from the samples), and the multipliers the polish found for its lower and its upper bound (each the
    sum over the instants where the motion is at that bound; 0 where it is not, or the run did not polish):
    relaxing the bound by ``delta`` saves about ``multiplier * delta`` of energy."""

    name: str
    low: float
    high: float
    lowest: float
    lowest_time: float
    highest: float
    highest_time: float
    multiplier_low: float = 0.0
    multiplier_high: float = 0.0
    exact: bool = True

    @property
    def multiplier(self) -> float:
        """Both bounds' multipliers together."""
        return self.multiplier_low + self.multiplier_high

    @property
    def margin(self) -> float:
        """The worst margin ``min(lowest - low, high - highest)``: negative where the limit is broken."""
        return min(self.lowest - self.low, self.high - self.highest)

    @property
    def held(self) -> bool:
        """True when the limit holds over the whole motion (to ``1e-9``)."""
        return self.margin >= -ACTIVE

    @property
    def active(self) -> bool:
        """True when the motion is at one of the bounds."""
        return self.margin <= ACTIVE

    @property
    def broken(self) -> str | None:
        """Which bound the motion breaks, ``"low"`` or ``"high"``, and ``None`` where it holds."""
        if self.held:
            return None
        return "low" if self.lowest - self.low < self.high - self.highest else "high"

    @property
    def unit(self) -> str:
        """The unit of the limited quantity."""
        control = 0 if self.name in ("hip", "speed[0]", "acceleration[0]", "command[0]") else 1
        base = ("rad", "m")[control]
        kind = self.name.split("[")[0]
        return base + {"hip": "", "leg": "", "speed": "/s", "acceleration": "/s^2", "command": ""}[kind]

    def describe(self) -> str:
        """One line: the bounds, the extremes and when, and the state: broken (which bound, by how much),
        active (with its multiplier), or inactive (with its margin)."""
        unit = self.unit
        if self.broken == "low":
            state = f"BROKEN: below the low bound by {self.low - self.lowest:.3g} {unit}"
        elif self.broken == "high":
            state = f"BROKEN: above the high bound by {self.highest - self.high:.3g} {unit}"
        elif self.active:
            at = [
                f"at the {name} bound, multiplier {value:.4g}"
                for name, value, margin in (
                    ("low", self.multiplier_low, self.lowest - self.low),
                    ("high", self.multiplier_high, self.high - self.highest),
                )
                if margin <= ACTIVE
            ]
            state = "; ".join(at)
        else:
            state = f"inactive, margin {self.margin:.4g} {unit}"
        sampled = " (from samples)" if not self.exact else ""
        return (
            f"{self.name} in [{self.low:g}, {self.high:g}] {unit}: min {_shown(self.lowest)} at t = "
            f"{self.lowest_time:.3f}, max {_shown(self.highest)} at t = {self.highest_time:.3f}{sampled}; {state}"
        )


def _shown(value: float) -> str:
    """``value`` to four decimals, a rounding residue at a bound of zero shown as ``+0.0000``, not ``-0.0000``."""
    return f"{value + 0.0 if abs(value) >= 5e-5 else 0.0:+.4f}"


def _limit_names(problem: Problem) -> list[tuple[str, float, float, int, int]]:
    """``(name, low, high, control, order)`` of each limit that is set; order 0 position, 1 speed, 2 slope, 3 a
    servo's command ``r + tau u`` (``Limits.command_lead``, its ``tau`` in :func:`_sampled_extents`)."""
    limits = problem.two_joint_robot.limits
    out: list[tuple[str, float, float, int, int]] = []
    if limits.hip is not None:
        out.append(("hip", *limits.hip, 0, 0))
    if limits.leg is not None:
        out.append(("leg", *limits.leg, 1, 0))
    speed, acceleration = limits.pair("speed"), limits.pair("acceleration")
    if speed is not None:
        out += [(f"speed[{k}]", -s, s, k, 1) for k, s in enumerate(speed)]
    if acceleration is not None:
        out += [(f"acceleration[{k}]", -a, a, k, 2) for k, a in enumerate(acceleration)]
    leads = limits.command_lead or (0.0, 0.0)
    for k, span in enumerate((limits.hip, limits.leg)):
        if span is not None and leads[k] > 0:
            out.append((f"command[{k}]", *span, k, 3))
    return out


def _sampled_extents(problem: Problem, t: Array, q: Array, u: Array) -> tuple[tuple[Any, ...], ...]:
    """The limits' extremes from the samples of a motion (a Fourier basis, whose extremes are not exact)."""
    out = []
    leads = problem.two_joint_robot.limits.command_lead or (0.0, 0.0)
    for name, low, high, control, order in _limit_names(problem):
        if order == 3:
            f = q[:, control] + leads[control] * u[:, control]
        else:
            f = [q[:, control], u[:, control], np.gradient(u[:, control], t)][order]
        i, j = int(np.argmin(f)), int(np.argmax(f))
        out.append((name, low, high, float(f[i]), float(t[i]), float(f[j]), float(t[j]), 0.0, 0.0, False))
    return tuple(out)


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
    limit_extents: tuple[tuple[Any, ...], ...] = ()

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
    def limits(self) -> tuple[LimitReport, ...]:
        """Each limit of the robot that is set, over the whole motion."""
        return tuple(LimitReport(*e) for e in self.limit_extents)

    @property
    def within_limits(self) -> bool:
        """True when every limit of the robot holds over the whole motion (to ``1e-9``)."""
        return all(r.held for r in self.limits)

    @classmethod
    def _from_raw(cls, problem: Problem, raw: dict[str, Any]) -> dict[str, Any]:
        t, q, u = raw["t"], raw["q"], raw["u"]
        if "limits" in raw:
            multipliers: dict[tuple[str, bool], float] = {}
            for name, upper, _time, value in raw.get("active_limits", []):
                multipliers[name, bool(upper)] = multipliers.get((name, bool(upper)), 0.0) + float(value)
            extents = tuple(
                (
                    str(e[0]),
                    *(float(v) for v in e[1:]),
                    multipliers.get((str(e[0]), False), 0.0),
                    multipliers.get((str(e[0]), True), 0.0),
                    True,
                )
                for e in raw["limits"]
            )
        else:
            extents = _sampled_extents(problem, np.asarray(t), np.asarray(q), np.asarray(u))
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
            "limit_extents": extents,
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
    ``polish_converged``, its SQP ``polish_iterations``, the ``kkt_residual`` ``max |grad E + A^T nu + G^T mu|``
    (with the multipliers ``mu >= 0`` of the active limits, reported per limit in ``limits``), the ``violation``
    of the limits (0 where all hold) and the ``multipliers`` ``nu`` of ``q(T) = q_f`` (per component
    ``psi, l, theta``); see also ``terminal_residual``. ``swarms`` counts the swarms searched: ``starts``, or
    twice as many where a limit shapes the optimum and a second round ran. ``method``, ``starts``,
    ``subspace`` and ``search_steps`` (RK4 steps per knot interval of the swarms' evaluations, ``None`` for the
    problem's own integrator) record how the swarms searched; ``warm_start`` says how a run given ``initial``
    went (``"polished"``, or ``"fell back to the search"``; ``None`` without one)."""

    swarm: Swarm = field(default_factory=Swarm)
    seed: int = 0
    history: Array = field(default_factory=lambda: _frozen([]))
    evaluations: int = 0
    stopped: bool = False
    wall_time: float = 0.0
    method: str = "pso"
    starts: int = 1
    swarms: int = 1
    subspace: bool = False
    search_steps: int | None = None
    warm_start: str | None = None
    polished: bool = False
    polish_converged: bool = False
    polish_iterations: int = 0
    kkt_residual: float = float("nan")
    violation: float = float("nan")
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
            swarms=int(raw.get("swarms", run["starts"])),
            subspace=bool(run["subspace"]),
            search_steps=run["search_steps"],
            warm_start=raw.get("warm_start"),
            polished=polished,
            polish_converged=bool(raw.get("polish_converged", False)),
            polish_iterations=int(raw.get("polish_iterations", 0)),
            kkt_residual=float(raw.get("kkt_residual", np.nan)),
            violation=float(raw.get("violation", np.nan)),
            multipliers=_frozen(raw.get("multipliers", [np.nan] * 3)),
        )

    @property
    def problems(self) -> list[str]:
        """What keeps this plan from being good, in words (empty for a good plan): the target missed, a
        limit broken (which bound, by how much), the polish not converged."""
        out = []
        tolerance = POLISHED_TOLERANCE if self.polished else UNPOLISHED_TOLERANCE
        if not self.final_error <= tolerance:
            out.append(f"the target is missed by {self.final_error:.3g} (tolerance {tolerance:g})")
        for r in self.limits:
            if r.broken == "low":
                out.append(f"{r.name} is below its low bound by {r.low - r.lowest:.3g} {r.unit}")
            elif r.broken == "high":
                out.append(f"{r.name} is above its high bound by {r.highest - r.high:.3g} {r.unit}")
        if self.polished and not self.polish_converged:
            out.append(f"the polish did not converge (KKT residual {self.kkt_residual:.2g})")
        return out

    @property
    def status(self) -> Status:
        """How the plan ended (see :class:`Status`)."""
        if not self.problems:
            return Status.CONVERGED
        return Status.STOPPED if self.stopped else Status.NOT_CONVERGED

    @property
    def ok(self) -> bool:
        """True for a good plan: the target met, every limit held, and a polished run converged."""
        return self.status is Status.CONVERGED

    @property
    def status_line(self) -> str:
        """The status and its reason in one line."""
        if self.ok:
            how = "polished to the exact optimum" if self.polished else "the target met to the penalty's floor"
            return f"{self.status.value}: {how}, every limit held"
        head = "stopped early by a callback" if self.status is Status.STOPPED else self.status.value
        return f"{head}: " + "; ".join(self.problems)

    def summary(self) -> str:
        """A compact table of what the run achieved, led by its status."""
        target = np.asarray(self.problem.target)
        lines = [
            f"status        {self.status_line}",
            f"robot         {self.problem.two_joint_robot.describe()}",
            f"cost          {self.cost:.10g}",
            f"energy        {self.energy:.10g}",
            "final state   " + "  ".join(f"{v:+.10f}" for v in self.final_state) + "   (psi, l, theta)",
            "target        " + "  ".join(f"{v:+.10f}" for v in target),
            f"final error   {self.final_error:.3e}",
            f"u(0)          ({self.u[0, 0]:+.1e}, {self.u[0, 1]:+.1e})",
            f"u(T)          ({self.u[-1, 0]:+.1e}, {self.u[-1, 1]:+.1e})",
            *(f"limit {r.describe()}" for r in self.limits),
            f"evaluations   {self.evaluations}"
            + ("  (stopped early)" if self.stopped else "")
            + f"  ({self.swarms} swarm{'s' if self.swarms > 1 else ''} of {self.swarm.particles} x "
            + ("up to " if self.polished and self.method == "pso" else "")
            + f"{self.swarm.iterations}{', over the exact subspace' if self.subspace else ''})",
            (
                f"polish        {'converged' if self.polish_converged else 'NOT converged'} in "
                f"{self.polish_iterations} SQP iteration{'' if self.polish_iterations == 1 else 's'}, "
                f"KKT residual {self.kkt_residual:.1e}"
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
