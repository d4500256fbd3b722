"""Independent SciPy reference solutions shared by the tests."""

import itertools

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

import hoprs


def reference(problem: hoprs.Problem, params: np.ndarray, t_eval: np.ndarray) -> np.ndarray:
    """q(t) by DOP853 at rtol 1e-12 on Eq. 3, integrated knot interval by knot interval."""
    robot = problem.robot
    knots = np.linspace(0.0, problem.duration, problem.intervals + 1)
    n = problem.intervals - 1
    u1, u2 = (
        CubicSpline(knots, np.concatenate([[0.0], params[c * n : (c + 1) * n], [0.0]]), bc_type="natural")
        for c in range(2)
    )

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
