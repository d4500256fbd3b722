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
        CubicSpline(
            knots, np.concatenate([[problem.start_controls[c]], params[c * n : (c + 1) * n], [0.0]]), bc_type="natural"
        )
        for c in range(2)
    ]


def _cross(x: np.ndarray, y: np.ndarray) -> float:
    return float(x[0] * y[1] - x[1] * y[0])


def momentum_map(robot: hoprs.Robot, psi: float, leg: float) -> tuple[float, float, float]:
    """J, a, b of L = J theta' + a u1 + b u2 about the system's centre of mass (SPEC "The robot as built"),
    straight from their definitions: the centres of mass in the base's frame and their derivatives in psi
    and l, as vectors."""
    c, s = np.cos(psi), np.sin(psi)
    rot, turn = np.array([[c, -s], [s, c]]), np.array([[-s, -c], [c, -s]])  # R(psi) and dR/dpsi
    hip, thigh, foot = np.asarray(robot.hip), np.asarray(robot.thigh_com), np.array([robot.upper_leg + leg, 0.0])
    positions = [np.zeros(2), hip + rot @ thigh, hip + rot @ foot]
    by_psi = [np.zeros(2), turn @ thigh, turn @ foot]
    by_l = [np.zeros(2), np.zeros(2), rot @ np.array([1.0, 0.0])]
    masses = [robot.body_mass, robot.thigh_mass, robot.leg_mass]
    if robot.body_mass is None:  # the centre of mass stays at the infinitely heavy body's
        centre = [np.zeros(2)] * 3
        masses[0] = 0.0
    else:
        total = sum(masses)
        centre = [sum(m * r for m, r in zip(masses, rs, strict=True)) / total for rs in (positions, by_psi, by_l)]
    rotor = robot.thigh_inertia + robot.foot_inertia
    j, a, b = robot.body_inertia + rotor, rotor, 0.0
    for m, r, rp, rl in zip(masses, positions, by_psi, by_l, strict=True):
        rho = r - centre[0]
        j += m * float(rho @ rho)
        a += m * _cross(rho, rp - centre[1])
        b += m * _cross(rho, rl - centre[2])
    return j, a, b


def reference(problem: hoprs.Problem, params: np.ndarray, t_eval: np.ndarray) -> np.ndarray:
    """q(t) by DOP853 at rtol 1e-12 on the robot's momentum map (Eq. 3 for the paper's robot), integrated knot
    interval by knot interval."""
    robot = problem.robot
    knots = np.linspace(0.0, problem.duration, problem.intervals + 1)
    u1, u2 = controls(problem, params)

    def rhs(t: float, q: np.ndarray) -> np.ndarray:
        j, a, b = momentum_map(robot, q[0], q[1])
        v1, v2 = float(u1(t)), float(u2(t))
        return np.array([v1, v2, (robot.momentum - a * v1 - b * v2) / j])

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


def scipy_limits(problem: hoprs.Problem, samples: int):  # type: ignore[no-untyped-def]
    """Every limit of ``problem`` at ``samples`` times, as SciPy alone computes them: the controls and their
    slopes from ``CubicSpline``, ``psi`` and ``l`` from its exact antiderivative, the servos' commands
    ``r + tau u`` from both (``Limits.command_lead``). Returns ``g(lam) >= 0``."""
    knots = np.linspace(0.0, problem.duration, problem.intervals + 1)
    n = problem.intervals - 1
    t = np.linspace(0.0, problem.duration, samples)
    limits = problem.robot.limits

    def g(lam: np.ndarray) -> np.ndarray:
        out = []
        for c in range(2):
            first = problem.start_controls[c]
            s = CubicSpline(knots, np.concatenate([[first], lam[c * n : (c + 1) * n], [0.0]]), bc_type="natural")
            position = problem.start[c] + s.antiderivative()(t)
            bounds = limits.hip if c == 0 else limits.leg
            if bounds is not None:
                out += [position - bounds[0], bounds[1] - position]
                lead = (limits.command_lead or (0.0, 0.0))[c]
                if lead > 0:
                    command = position + lead * s(t)
                    out += [command - bounds[0], bounds[1] - command]
            if limits.speed is not None:
                out += [limits.speed[c] - np.abs(s(t))]
            if limits.acceleration is not None:
                out += [limits.acceleration[c] - np.abs(s(t, 1))]
        return np.concatenate(out)

    return g
