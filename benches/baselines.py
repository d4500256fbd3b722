"""Reference implementations of hoprs's pure-PSO planner for ``benches/compare.py`` (not part of the package).

All of them solve the paper's Sec. 5 problem the way the Rust core does (see ``/work/shared/SPEC.md``):

* controls: natural cubic splines on ``N`` equal intervals of ``[0, T]``, zero at both ends, written in the
  cardinal basis ``u(t) = sum_j lambda_j phi_j(t)``; the energy is the exact form ``l1^T G l1 + l2^T G l2``;
* ``q(T)``: classical RK4 on ``q' = (u1, u2, -k(l) u1)``, ``steps / N`` steps per knot interval (no step
  crosses a knot), controls evaluated from the current interval's cubic piece by Horner;
* global-best PSO: velocity clamp, absorbing position walls (clamped position, zeroed velocity), inertia
  falling linearly, personal and global bests updated after the whole swarm has moved, NaN ranks as ``+inf``.

``pso_numba`` and ``pso_numpy`` draw the same random numbers from a ``numpy.random.Generator`` in the same
order (per iteration one ``(2, particles, D)`` block), so with the same seed they follow the same swarm.
``scipy_objective`` is the "textbook" version: ``CubicSpline(bc_type="natural")`` and ``solve_ivp`` with the
energy as a fourth state, to be driven by pyswarms.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]
jit: Any = numba.njit  # numba's decorator types hide the signatures from mypy


@dataclass(frozen=True)
class Setup:
    """The problem and swarm settings, with the paper's Sec. 5 values as defaults."""

    inertia_body: float = 16.66
    leg_mass: float = 10.0
    upper_leg: float = 0.5
    duration: float = 5.0
    intervals: int = 5
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    target: tuple[float, float, float] = (-np.pi / 4, 0.25, np.pi / 12)
    penalty: float = 1e4
    rk4_steps: int = 200
    particles: int = 15
    iterations: int = 500
    c1: float = 1.494
    c2: float = 1.494
    inertia: tuple[float, float] = (0.9, 0.4)
    bounds: tuple[float, float] = (-1.0, 1.0)
    max_velocity: float = 0.2
    # Derived: cardinal pieces (N-1, N, 4), Gram matrix (N-1, N-1), knots (N+1,).
    cardinal: Array = field(init=False, repr=False)
    gram: Array = field(init=False, repr=False)
    knots: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.rk4_steps % self.intervals:
            raise ValueError("rk4_steps must be a multiple of intervals for these baselines")
        knots = self.duration * np.arange(self.intervals + 1) / self.intervals
        cardinal = cardinal_pieces(knots)
        object.__setattr__(self, "knots", knots)
        object.__setattr__(self, "cardinal", cardinal)
        object.__setattr__(self, "gram", gram_matrix(cardinal, np.diff(knots)))

    @property
    def dimension(self) -> int:
        return 2 * (self.intervals - 1)

    @property
    def evaluations(self) -> int:
        return self.particles * (self.iterations + 1)

    def robot(self) -> tuple[float, float, float]:
        return self.inertia_body, self.leg_mass, self.upper_leg


# --------------------------------------------------------------------------------------------- spline basis


def natural_pieces(knots: Array, values: Array) -> Array:
    """The natural cubic spline through ``(knots, values)`` as pieces ``(a, b, c, d)`` of
    ``a + b s + c s^2 + d s^3``, ``s = t - knots[i]``; shape ``(N, 4)``."""
    n = len(knots) - 1
    h = np.diff(knots)
    slope = np.diff(values) / h
    m = np.zeros(n + 1)
    if n >= 2:
        a = np.zeros((n - 1, n - 1))
        for i in range(1, n):
            a[i - 1, i - 1] = 2.0 * (h[i - 1] + h[i])
            if i > 1:
                a[i - 1, i - 2] = h[i - 1]
            if i < n - 1:
                a[i - 1, i] = h[i]
        m[1:n] = np.linalg.solve(a, 6.0 * np.diff(slope))
    return np.column_stack(
        [values[:-1], slope - h * (2.0 * m[:-1] + m[1:]) / 6.0, m[:-1] / 2.0, np.diff(m) / (6.0 * h)]
    )


def cardinal_pieces(knots: Array) -> Array:
    """The cardinal splines ``phi_j`` (``phi_j(t_i) = delta_ij``, zero at both ends), pieces ``(N-1, N, 4)``."""
    n = len(knots) - 1
    out = np.empty((n - 1, n, 4))
    for j in range(1, n):
        values = np.zeros(n + 1)
        values[j] = 1.0
        out[j - 1] = natural_pieces(knots, values)
    return out


def gram_matrix(cardinal: Array, widths: Array) -> Array:
    """``G_jk = integral phi_j phi_k``, exact (per interval the product is a degree-6 polynomial)."""
    nb, n, _ = cardinal.shape
    g = np.zeros((nb, nb))
    for i in range(n):
        powers = widths[i] ** np.arange(1, 8) / np.arange(1, 8)  # integral_0^h s^k ds, k = 0..6
        for j in range(nb):
            for k in range(nb):
                g[j, k] += np.convolve(cardinal[j, i], cardinal[k, i]) @ powers
    return g


# ---------------------------------------------------------------------------------------------------- numba


def theta_stages(
    ell: Any, ua1: Any, um1: Any, ub1: Any, ua2: Any, um2: Any, h: float, d: float, mass: float, big_i: float
) -> Any:
    """RK4's k1 + 2 k2 + 2 k3 + k4 for theta' = -m (l+d)^2 u1 / (I + m (l+d)^2), from the step's leg extension
    and the controls at its start, middle and end; scalars (numba) or arrays over particles (numpy) alike."""
    half = 0.5 * h
    r = ell + d
    jl = mass * r * r
    k1 = -(jl * ua1) / (big_i + jl)
    r = (ell + half * ua2) + d
    jl = mass * r * r
    k2 = -(jl * um1) / (big_i + jl)
    r = (ell + half * um2) + d
    jl = mass * r * r
    k3 = -(jl * um1) / (big_i + jl)
    r = (ell + h * um2) + d
    jl = mass * r * r
    k4 = -(jl * ub1) / (big_i + jl)
    return k1 + (k2 + k3) * 2.0 + k4


_theta_stages = jit(theta_stages)


@jit
def _evaluate(
    lam: Array,
    cardinal: Array,
    gram: Array,
    knots: Array,
    per_interval: int,
    robot: tuple[float, float, float],
    start: Array,
    target: Array,
    penalty: float,
    out_q: Array,
) -> float:
    """Eq. 6 for one ``lam``; writes ``q(T)`` into ``out_q``. NaN costs ``+inf``."""
    big_i, mass, d = robot
    nb = cardinal.shape[0]
    n = cardinal.shape[1]
    energy = 0.0
    for c in range(2):
        for j in range(nb):
            row = 0.0
            for k in range(nb):
                row += gram[j, k] * lam[c * nb + k]
            energy += lam[c * nb + j] * row
    psi, ell, th = start[0], start[1], start[2]
    p1 = np.empty(4)
    p2 = np.empty(4)
    for i in range(n):
        for a in range(4):
            s1 = 0.0
            s2 = 0.0
            for j in range(nb):
                s1 += lam[j] * cardinal[j, i, a]
                s2 += lam[nb + j] * cardinal[j, i, a]
            p1[a] = s1
            p2[a] = s2
        t0 = knots[i]
        h = (knots[i + 1] - t0) / per_interval
        half = 0.5 * h
        for step in range(per_interval):
            t = t0 + step * h
            sa = t - t0
            sm = (t + half) - t0
            sb = (t + h) - t0
            ua1 = ((p1[3] * sa + p1[2]) * sa + p1[1]) * sa + p1[0]
            ua2 = ((p2[3] * sa + p2[2]) * sa + p2[1]) * sa + p2[0]
            um1 = ((p1[3] * sm + p1[2]) * sm + p1[1]) * sm + p1[0]
            um2 = ((p2[3] * sm + p2[2]) * sm + p2[1]) * sm + p2[0]
            ub1 = ((p1[3] * sb + p1[2]) * sb + p1[1]) * sb + p1[0]
            ub2 = ((p2[3] * sb + p2[2]) * sb + p2[1]) * sb + p2[0]
            # f(q, u) = (u1, u2, -m (l+d)^2 u1 / (I + m (l+d)^2)); psi and theta do not enter f.
            stages = _theta_stages(ell, ua1, um1, ub1, ua2, um2, h, d, mass, big_i)
            w = h / 6.0
            psi += (ua1 + (um1 + um1) * 2.0 + ub1) * w
            ell += (ua2 + (um2 + um2) * 2.0 + ub2) * w
            th += stages * w
    out_q[0] = psi
    out_q[1] = ell
    out_q[2] = th
    e0 = psi - target[0]
    e1 = ell - target[1]
    e2 = th - target[2]
    cost = energy + penalty * (e0 * e0 + e1 * e1 + e2 * e2)
    return np.inf if np.isnan(cost) else cost


@jit
def _pso_numba(
    rng: Any,
    particles: int,
    iterations: int,
    c1: float,
    c2: float,
    w_start: float,
    w_end: float,
    lower: float,
    upper: float,
    vmax: float,
    cardinal: Array,
    gram: Array,
    knots: Array,
    per_interval: int,
    robot: tuple[float, float, float],
    start: Array,
    target: Array,
    penalty: float,
) -> tuple[Array, float]:
    dim = 2 * cardinal.shape[0]
    q = np.empty(3)
    x = lower + (upper - lower) * rng.random((particles, dim))
    v = -vmax + 2.0 * vmax * rng.random((particles, dim))
    pbest = x.copy()
    pcost = np.empty(particles)
    for i in range(particles):
        pcost[i] = _evaluate(x[i], cardinal, gram, knots, per_interval, robot, start, target, penalty, q)
    g = np.argmin(pcost)
    best = pbest[g].copy()
    best_cost = pcost[g]
    for it in range(iterations):
        w = w_start + (w_end - w_start) * (it / (iterations - 1)) if iterations > 1 else w_start
        r = rng.random((2, particles, dim))
        for i in range(particles):
            for dd in range(dim):
                xi = x[i, dd]
                pull = c1 * r[0, i, dd] * (pbest[i, dd] - xi) + c2 * r[1, i, dd] * (best[dd] - xi)
                vi = w * v[i, dd] + pull
                vi = min(max(vi, -vmax), vmax)
                moved = xi + vi
                if moved < lower or moved > upper:
                    x[i, dd] = min(max(moved, lower), upper)
                    v[i, dd] = 0.0
                else:
                    x[i, dd] = moved
                    v[i, dd] = vi
        for i in range(particles):
            cost = _evaluate(x[i], cardinal, gram, knots, per_interval, robot, start, target, penalty, q)
            if cost < pcost[i]:
                pcost[i] = cost
                pbest[i] = x[i]
        g = np.argmin(pcost)
        if pcost[g] < best_cost:
            best_cost = pcost[g]
            best[:] = pbest[g]
    return best, best_cost


def _numba_args(s: Setup) -> tuple[Any, ...]:
    return (
        s.cardinal,
        s.gram,
        s.knots,
        s.rk4_steps // s.intervals,
        s.robot(),
        np.asarray(s.start, dtype=np.float64),
        np.asarray(s.target, dtype=np.float64),
        s.penalty,
    )


def cost_numba(s: Setup, lam: Array) -> tuple[float, Array]:
    """Cost and ``q(T)`` of one ``lam`` with the numba objective."""
    q = np.empty(3)
    cost = _evaluate(np.ascontiguousarray(lam, dtype=np.float64), *_numba_args(s), q)
    return float(cost), q


def pso_numba(s: Setup, seed: int) -> tuple[Array, float]:
    """The whole swarm run, compiled by numba (one thread)."""
    rng = np.random.default_rng(seed)
    lo, hi = s.bounds
    best, cost = _pso_numba(
        rng, s.particles, s.iterations, s.c1, s.c2, *s.inertia, lo, hi, s.max_velocity, *_numba_args(s)
    )
    return best, float(cost)


# ---------------------------------------------------------------------------------------------------- numpy


def cost_numpy(s: Setup, lam: Array) -> tuple[Array, Array]:
    """Eq. 6 for a batch ``lam`` of shape ``(P, D)``, all rows at once; returns costs ``(P,)`` and ``q(T)``
    ``(P, 3)``. NaN costs ``+inf``."""
    lam = np.atleast_2d(lam)
    nb = s.intervals - 1
    l1, l2 = lam[:, :nb], lam[:, nb:]
    energy = np.einsum("pj,jk,pk->p", l1, s.gram, l1) + np.einsum("pj,jk,pk->p", l2, s.gram, l2)
    p1 = np.einsum("pj,jia->iap", l1, s.cardinal)  # (N, 4, P): piece coefficients per interval
    p2 = np.einsum("pj,jia->iap", l2, s.cardinal)
    big_i, mass, d = s.robot()
    per = s.rk4_steps // s.intervals
    psi = np.full(len(lam), s.start[0])
    ell = np.full(len(lam), s.start[1])
    th = np.full(len(lam), s.start[2])
    for i in range(s.intervals):
        t0 = s.knots[i]
        h = (s.knots[i + 1] - t0) / per
        half, w = 0.5 * h, h / 6.0
        t = t0 + np.arange(per) * h
        # Local times of the three RK4 nodes of every step, then both controls there by Horner: (3, per, P).
        loc = np.stack([t - t0, (t + half) - t0, (t + h) - t0])[..., None]
        a, b, c, e = p1[i][:, None, None, :]
        u1 = ((e * loc + c) * loc + b) * loc + a
        a, b, c, e = p2[i][:, None, None, :]
        u2 = ((e * loc + c) * loc + b) * loc + a
        for k in range(per):
            ua1, um1, ub1 = u1[0, k], u1[1, k], u1[2, k]
            ua2, um2, ub2 = u2[0, k], u2[1, k], u2[2, k]
            stages = theta_stages(ell, ua1, um1, ub1, ua2, um2, h, d, mass, big_i)
            psi = psi + (ua1 + (um1 + um1) * 2.0 + ub1) * w
            ell = ell + (ua2 + (um2 + um2) * 2.0 + ub2) * w
            th = th + stages * w
    q = np.stack([psi, ell, th], axis=1)
    cost = energy + s.penalty * ((q - np.asarray(s.target)) ** 2).sum(axis=1)
    return np.where(np.isnan(cost), np.inf, cost), q


def pso_numpy(s: Setup, seed: int) -> tuple[Array, float]:
    """The whole swarm run with the swarm's moves and evaluations vectorised over particles."""
    rng = np.random.default_rng(seed)
    lo, hi = s.bounds
    vmax = s.max_velocity
    shape = (s.particles, s.dimension)
    x = lo + (hi - lo) * rng.random(shape)
    v = -vmax + 2.0 * vmax * rng.random(shape)
    pbest, pcost = x.copy(), cost_numpy(s, x)[0]
    g = int(np.argmin(pcost))
    best, best_cost = pbest[g].copy(), float(pcost[g])
    w0, w1 = s.inertia
    for it in range(s.iterations):
        w = w0 + (w1 - w0) * (it / (s.iterations - 1)) if s.iterations > 1 else w0
        r = rng.random((2, *shape))
        v = np.clip(w * v + s.c1 * r[0] * (pbest - x) + s.c2 * r[1] * (best - x), -vmax, vmax)
        moved = x + v
        out = (moved < lo) | (moved > hi)
        x = np.clip(moved, lo, hi)
        v = np.where(out, 0.0, v)
        cost = cost_numpy(s, x)[0]
        better = cost < pcost
        pcost = np.where(better, cost, pcost)
        pbest = np.where(better[:, None], x, pbest)
        g = int(np.argmin(pcost))
        if pcost[g] < best_cost:
            best_cost = float(pcost[g])
            best = pbest[g].copy()
    return best, best_cost


# ---------------------------------------------------------------------------------------------------- scipy


def scipy_objective(s: Setup, lam: Array, rtol: float = 1e-10, atol: float = 1e-12) -> tuple[float, Array]:
    """Eq. 6 the textbook way: ``CubicSpline(bc_type="natural")`` through ``(0, lambda_c, 0)`` for both
    controls, ``solve_ivp(DOP853)`` on ``(psi, l, theta, E)`` with ``E' = u1^2 + u2^2``."""
    from scipy.integrate import solve_ivp
    from scipy.interpolate import CubicSpline

    nb = s.intervals - 1
    values = np.zeros((s.intervals + 1, 2))
    values[1:-1, 0], values[1:-1, 1] = lam[:nb], lam[nb:]
    spline = CubicSpline(s.knots, values, bc_type="natural")
    big_i, mass, d = s.robot()

    def rhs(t: float, y: Array) -> list[float]:
        u1, u2 = spline(t)
        jl = mass * (y[1] + d) ** 2
        return [u1, u2, -jl * u1 / (big_i + jl), u1 * u1 + u2 * u2]

    sol = solve_ivp(rhs, (0.0, s.duration), [*s.start, 0.0], method="DOP853", rtol=rtol, atol=atol)
    q = sol.y[:3, -1]
    cost = float(sol.y[3, -1] + s.penalty * np.sum((q - np.asarray(s.target)) ** 2))
    return (np.inf if np.isnan(cost) else cost), q
