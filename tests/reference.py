"""Independent SciPy reference solutions shared by the tests."""

import itertools
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

import hoprs


def controls(problem: hoprs.Problem, params: np.ndarray) -> list[Callable[[Any], Any]]:
    """The two controls written from their definitions with NumPy and SciPy alone."""
    if problem.basis == "fourier":
        size = 2 * problem.harmonics + 1
        omega = 2 * np.pi / problem.duration

        def series(c: np.ndarray) -> Callable[[Any], Any]:
            def u(t: Any) -> Any:
                k = np.arange(1, problem.harmonics + 1)
                phase = np.multiply.outer(np.asarray(t, dtype=float), k * omega)
                return c[0] + np.cos(phase) @ c[1::2] + np.sin(phase) @ c[2::2]

            return u

        return [series(params[i * size : (i + 1) * size]) for i in range(2)]
    knots = np.linspace(0.0, problem.duration, problem.intervals + 1)
    n = problem.intervals - 1
    return [
        CubicSpline(knots, np.concatenate([[0.0], params[c * n : (c + 1) * n], [0.0]]), bc_type="natural")
        for c in range(2)
    ]


def reference(problem: hoprs.Problem, params: np.ndarray, t_eval: np.ndarray) -> np.ndarray:
    """q(t) by DOP853 at rtol 1e-12 on Eq. 3, integrated knot interval by knot interval."""
    robot = problem.robot
    knots = np.linspace(0.0, problem.duration, problem.intervals + 1)
    u1, u2 = controls(problem, params)

    def rhs(t: float, q: np.ndarray) -> np.ndarray:
        j = robot.leg_mass * (q[1] + robot.upper_leg) ** 2
        a, b = float(u1(t)), float(u2(t))
        return np.array([a, b, (robot.momentum - j * a) / (robot.body_inertia + j)])

    q = np.asarray(problem.start, dtype=float)
    out = np.empty((len(t_eval), 3))
    for a, b in itertools.pairwise(knots):
        inside = (t_eval >= a) & (t_eval < b)
        times = np.append(t_eval[inside], b)
        sol = solve_ivp(rhs, (a, b), q, method="DOP853", rtol=1e-12, atol=1e-14, t_eval=times)
        out[inside] = sol.y.T[:-1]
        q = sol.y[:, -1]
    out[t_eval >= knots[-1]] = q
    return out


def assert_jacobian_matches_differences(problem: hoprs.Problem, lam: np.ndarray, atol: float = 1e-8) -> None:
    """hoprs.jacobian against central differences of hoprs.simulate's final state."""
    jac = hoprs.jacobian(problem, lam)
    assert jac.shape == (3, problem.dimension)
    h = 1e-6
    for k in range(problem.dimension):
        e = np.zeros_like(lam)
        e[k] = h
        fd = (hoprs.simulate(problem, lam + e).final_state - hoprs.simulate(problem, lam - e).final_state) / (2 * h)
        np.testing.assert_allclose(jac[:, k], fd, atol=atol)
