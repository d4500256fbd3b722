"""A SciPy-only reference for the trees' plans, shared by ``tests/test_tree_planning.py`` and
``tests/test_tree_limits.py``: each joint's rate as SciPy's natural spline, the exact extremes of a rate and of
its slope on each piece (NumPy's roots), and SLSQP on a SciPy-only flight with the same ranges, speed and
acceleration bounds."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline, PPoly
from scipy.optimize import minimize

import hoprs


def splines(problem: hoprs.TreeProblem, params: np.ndarray) -> list[CubicSpline]:
    """Each joint's rate as SciPy's natural cubic spline through its start rate, its knot values and zero."""
    knots = np.linspace(0.0, problem.duration, problem.intervals + 1)
    per = problem.intervals - 1
    return [
        CubicSpline(knots, np.r_[rate, params[j * per : (j + 1) * per], 0.0], bc_type="natural")
        for j, rate in enumerate(problem.rates)
    ]


def piece_extremes(curve: PPoly) -> tuple[np.ndarray, np.ndarray]:
    """The lowest and highest value of each piece of ``curve``: at the piece's ends and where its derivative
    (NumPy's roots of the piece's polynomial) changes sign inside it."""
    lowest, highest = [], []
    for i, h in enumerate(np.diff(curve.x)):
        c = curve.c[:, i]
        turns = np.roots(np.polyder(c)) if len(c) > 1 and np.any(c[:-1]) else np.array([])
        inside = [t.real for t in turns if abs(t.imag) < 1e-12 and 0.0 < t.real < h]
        values = np.polyval(c, np.r_[0.0, h, inside])
        lowest.append(values.min())
        highest.append(values.max())
    return np.array(lowest), np.array(highest)


def slsqp_energy(problem: hoprs.TreeProblem, start: np.ndarray) -> float | None:
    """SciPy's SLSQP on a SciPy-only flight: SciPy's natural splines, ``theta(T)`` by 8-point Gauss-Legendre on 40
    pieces of the body rate (the map from the tree's vectors), the energy exactly (4 points per knot interval
    integrate the sextic ``u^2`` exactly), the ranges at 401 instants and at the positions' exact extremes, the
    speed and acceleration bounds at each piece's exact extremes (:func:`piece_extremes`); ``None`` where SLSQP
    does not converge."""
    tree = problem.tree
    begin, target, ranges = problem.values
    speeds, accelerations = problem.bounds
    k = len(tree.joints)
    samples = np.linspace(0.0, problem.duration, 401)
    nodes, weights = np.polynomial.legendre.leggauss(8)
    edges = np.linspace(0.0, problem.duration, 41)
    half = np.diff(edges) / 2
    times = ((edges[:-1] + edges[1:]) / 2)[:, None] + half[:, None] * nodes
    quadrature = (half[:, None] * weights).ravel()
    e_nodes, e_weights = np.polynomial.legendre.leggauss(4)
    knots = np.linspace(0.0, problem.duration, problem.intervals + 1)
    e_half = np.diff(knots) / 2
    e_times = (((knots[:-1] + knots[1:]) / 2)[:, None] + e_half[:, None] * e_nodes).ravel()
    e_quadrature = (e_half[:, None] * e_weights).ravel()

    def positions(x: np.ndarray, t: np.ndarray) -> np.ndarray:
        return np.array([begin[j] + s.antiderivative()(t) for j, s in enumerate(splines(problem, x))])

    def theta(x: np.ndarray) -> float:
        rates = splines(problem, x)
        at = times.ravel()
        r, u = positions(x, at), np.array([s(at) for s in rates])
        body = [tree.rate(r[:, i], u[:, i], problem.momentum) for i in range(at.size)]
        return begin[k] + float(np.dot(quadrature, body))

    def energy(x: np.ndarray) -> float:
        return float(sum(np.dot(e_quadrature, s(e_times) ** 2) for s in splines(problem, x)))

    constraints = [
        {"type": "eq", "fun": lambda x: positions(x, np.array([problem.duration]))[:, 0] - np.array(target[:k])},
        {"type": "eq", "fun": lambda x: theta(x) - target[k]},
    ]

    def held(x: np.ndarray, j: int, span: tuple[float, float]) -> np.ndarray:
        # The samples, and the exact extremes of the position (SciPy's roots of the rate): SLSQP held at samples
        # alone would pass a range between them and find a motion of lower energy that breaks it.
        rate = splines(problem, x)[j]
        extremes = np.r_[samples, rate.roots(extrapolate=False)]
        at = begin[j] + rate.antiderivative()(extremes)
        return np.r_[at[: samples.size] - span[0], span[1] - at[: samples.size], at.min() - span[0], span[1] - at.max()]

    def bounded(x: np.ndarray, j: int, order: int, bound: float) -> np.ndarray:
        lowest, highest = piece_extremes(splines(problem, x)[j].derivative(order) if order else splines(problem, x)[j])
        return np.r_[bound + lowest, bound - highest]

    for j, span in enumerate(ranges):
        if span is not None:
            constraints.append({"type": "ineq", "fun": lambda x, j=j, span=span: held(x, j, span)})
    for order, bounds in enumerate((speeds, accelerations)):
        for j, bound in enumerate(bounds):
            if bound is not None:
                constraints.append({"type": "ineq", "fun": lambda x, j=j, o=order, b=bound: bounded(x, j, o, b)})
    found = minimize(energy, start, method="SLSQP", constraints=constraints, options={"maxiter": 200, "ftol": 1e-12})
    return float(found.fun) if found.success else None
