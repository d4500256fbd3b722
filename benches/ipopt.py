"""hoprs's cold plan beside one CasADi/IPOPT start on the same problem: the Sec. 5 problem (or one of another
duration) with the same 200-step RK4 of Eq. 3 over the same natural-spline controls, exact derivatives by
CasADi's automatic differentiation (SX), the energy as the exact quadratic form, ``q(T) = q_f`` as equality
constraints and the leg's stroke at 20 samples per knot interval. IPOPT starts from zero knot values (one
local start); hoprs plans cold. Interleaved, medians of ``--runs``. Needs ``pip install casadi`` (not a
dependency of hoprs). Run: ``python benches/ipopt.py [--duration 0.2]``."""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
from scipy.interpolate import CubicSpline

import hoprs


def cardinal_pieces(knots: np.ndarray) -> np.ndarray:
    """pieces[j, i] = the cubic coefficients (c0, c1, c2, c3) in local time of the natural spline through the
    unit value at interior knot j + 1 and zero elsewhere, on interval i."""
    n = len(knots) - 1
    out = np.zeros((n - 1, n, 4))
    for j in range(n - 1):
        values = np.zeros(n + 1)
        values[j + 1] = 1.0
        c = CubicSpline(knots, values, bc_type="natural").c  # (4, n), highest power first
        out[j] = c[::-1].T
    return out


def ipopt_solver(problem: hoprs.Problem, steps: int):  # type: ignore[no-untyped-def]
    import casadi as ca

    robot = problem.robot
    n = problem.intervals
    knots = np.linspace(0.0, problem.duration, n + 1)
    pieces = cardinal_pieces(knots)
    lam = ca.SX.sym("lam", 2 * (n - 1))
    v1, v2 = lam[: n - 1], lam[n - 1 :]

    def piece(values, i):  # type: ignore[no-untyped-def]
        return [ca.dot(ca.DM(pieces[:, i, k]), values) for k in range(4)]

    q = ca.DM(problem.start)
    legs = []
    per = steps // n
    for i in range(n):
        p1, p2 = piece(v1, i), piece(v2, i)
        h = (knots[i + 1] - knots[i]) / per

        def u(p, s):  # type: ignore[no-untyped-def]
            return ((p[3] * s + p[2]) * s + p[1]) * s + p[0]

        def rate(x, s, p1=p1, p2=p2):  # type: ignore[no-untyped-def]
            a, b = u(p1, s), u(p2, s)
            j = robot.leg_mass * (x[1] + robot.upper_leg) ** 2
            return ca.vertcat(a, b, (robot.momentum - j * a) / (robot.body_inertia + j))

        for k in range(per):
            s = k * h
            k1 = rate(q, s)
            k2 = rate(q + 0.5 * h * k1, s + 0.5 * h)
            k3 = rate(q + 0.5 * h * k2, s + 0.5 * h)
            k4 = rate(q + h * k3, s + h)
            q = q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            if (k + 1) % max(per // 20, 1) == 0:
                legs.append(q[1])
    # The energy as the exact quadratic form: the Gram matrix of the cardinal splines, from SciPy's exact
    # integral of each product (a polynomial of degree 6 per piece).
    gram = np.zeros((n - 1, n - 1))
    for j in range(n - 1):
        for k in range(n - 1):
            for i in range(n):
                product = np.polynomial.polynomial.polymul(pieces[j, i], pieces[k, i])
                antiderivative = np.polynomial.polynomial.polyint(product)
                gram[j, k] += np.polynomial.polynomial.polyval(knots[i + 1] - knots[i], antiderivative)
    energy = ca.dot(v1, ca.mtimes(ca.DM(gram), v1)) + ca.dot(v2, ca.mtimes(ca.DM(gram), v2))
    lower, upper = robot.limits.leg or (-np.inf, np.inf)
    constraints = ca.vertcat(q - ca.DM(problem.target), *legs)
    nlp = {"x": lam, "f": energy, "g": constraints}
    solver = ca.nlpsol("s", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": 0, "ipopt.tol": 1e-10})
    bounds = {
        "lbg": np.r_[np.zeros(3), np.full(len(legs), lower)],
        "ubg": np.r_[np.zeros(3), np.full(len(legs), upper)],
    }
    return solver, bounds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--duration", type=float, default=5.0)
    args = parser.parse_args()
    problem = hoprs.Problem(duration=args.duration)
    solver, bounds = ipopt_solver(problem, 200)
    start = np.zeros(problem.dimension)
    times: dict[str, list[float]] = {"hoprs cold plan": [], "IPOPT, one start": []}
    energies: dict[str, float] = {}
    for _ in range(args.runs):
        began = time.perf_counter()
        res = hoprs.optimize(problem, parallel=False)
        times["hoprs cold plan"].append(time.perf_counter() - began)
        energies["hoprs cold plan"] = res.energy
        began = time.perf_counter()
        sol = solver(x0=start, **bounds)
        times["IPOPT, one start"].append(time.perf_counter() - began)
        energies["IPOPT, one start"] = float(sol["f"])
    print(f"hoprs {hoprs.__version__}, {platform.machine()}, {os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}")
    print(f"T = {args.duration:g} s, 200-step RK4, medians of {args.runs} interleaved runs, one core")
    hoprs_ms = 1e3 * np.median(times["hoprs cold plan"])
    for name, values in times.items():
        ms = 1e3 * np.median(values)
        print(f"{name:<18} {ms:8.3f} ms  {ms / hoprs_ms:5.2f}x  energy {energies[name]:.10f}")


if __name__ == "__main__":
    main()
