"""A planar tree's closed loop: trees planned from mid-flight (``TreeProblem.start_controls``) against SciPy's
splines, quadrature and DOP853, a replan from the plan's own state that reproduces the plan, and the closed loop
flown in MuJoCo (``hoprs.mujoco_tree.fly_tree``) on a planner's model 10% heavy in one body, an untold takeoff
rate, a servo lag believed 20% short and noisy measurements: the open loop misses by degrees, the closed loop
(which fits the model's masses to the momentum the ticks conserve) lands, whichever link is heavy."""

from __future__ import annotations

import dataclasses
import itertools
import math
import os

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.interpolate import CubicSpline
from tree_cases import EXAMPLES, problem_of, tree_of

import hoprs

pytest.importorskip("mujoco")


def splines(problem: hoprs.TreeProblem, params: np.ndarray) -> list[CubicSpline]:
    """Each joint's rate as SciPy's natural cubic spline through its first knot value, its knot values and 0."""
    knots = np.linspace(0.0, problem.duration, problem.intervals + 1)
    per = problem.intervals - 1
    return [
        CubicSpline(knots, np.r_[s, params[j * per : (j + 1) * per], 0.0], bc_type="natural")
        for j, s in enumerate(problem.rates)
    ]


@pytest.fixture(scope="module")
def moving() -> tuple[hoprs.TreeProblem, hoprs.TreeResult]:
    """The knee leg's case from mid-flight: the hip and the knee already moving."""
    problem = problem_of("knee_leg", start_controls={"hip": 2.0, "knee": -1.5})
    return problem, hoprs.optimize(problem, seed=0)


def test_a_plan_from_mid_flight_starts_at_the_given_rates_and_meets_every_target(
    moving: tuple[hoprs.TreeProblem, hoprs.TreeResult],
) -> None:
    problem, result = moving
    start, target, ranges = problem.values
    rates = splines(problem, result.params)
    np.testing.assert_allclose(result.u[0], problem.rates, atol=1e-12)
    np.testing.assert_allclose(result.u[-1], 0.0, atol=1e-12)
    fine = np.linspace(0.0, problem.duration, 20001)
    for j, rate in enumerate(rates):
        position = start[j] + rate.antiderivative()(fine)
        assert abs(position[-1] - target[j]) <= 1e-12
        if ranges[j] is not None:
            assert ranges[j][0] - 1e-9 <= position.min() and position.max() <= ranges[j][1] + 1e-9
    # The energy, its linear and constant terms included, is SciPy's integral of the rates' squares.
    energy = sum(quad(lambda t, s=rate: s(t) ** 2, 0.0, problem.duration, limit=200)[0] for rate in rates)
    assert abs(result.energy - energy) <= 1e-9 * energy
    # theta(T) by DOP853 on SciPy's splines and the tree's body rate.
    k = len(problem.tree.joints)

    def flow(t: float, q: np.ndarray) -> np.ndarray:
        u = np.array([rate(t) for rate in rates])
        return np.r_[u, problem.tree.rate(q[:k], u, problem.momentum)]

    knots = np.linspace(0.0, problem.duration, problem.intervals + 1)
    q = np.array(start)
    for a, b in itertools.pairwise(knots):
        q = solve_ivp(flow, (a, b), q, method="DOP853", rtol=1e-12, atol=1e-13).y[:, -1]
    assert abs(q[k] - target[k]) <= 1e-7, q[k] - target[k]


def test_zero_start_controls_plan_exactly_as_without_them() -> None:
    problem = problem_of("tailed_hopper")
    resting = dataclasses.replace(problem, start_controls=(0.0, 0.0, 0.0))
    a, b = hoprs.optimize(problem, seed=0), hoprs.optimize(resting, seed=0)
    assert np.array_equal(a.params, b.params) and a.energy == b.energy


@pytest.mark.parametrize(
    ("value", "error", "match"),
    [
        ({"hip": math.nan}, ValueError, r"start_controls\['hip'\] must be finite"),
        ({"ankle": 1.0}, ValueError, r"start_controls names joints the tree does not have: \['ankle'\]"),
        ((1.0,), ValueError, "start_controls must have 2 values"),
        ("fast", TypeError, "start_controls must be a mapping or a sequence"),
    ],
)
def test_bad_start_controls_are_refused_naming_the_field(value: object, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        problem_of("knee_leg", start_controls=value)


def test_a_replan_from_the_plans_own_state_reproduces_the_plan() -> None:
    problem = problem_of("knee_leg")
    plan = hoprs.optimize(problem, seed=0)
    k = len(problem.tree.joints)
    # At takeoff the replan is the plan's own problem: the same plan.
    rp = hoprs.TreeReplanner(problem, 500, plan=plan, budget=None, rk4_steps=problem.rk4_steps)
    tick = rp.step(0.0, joints=plan.q[0, :k], theta=plan.q[0, k], joint_rates=plan.u[0], theta_rate=0.0)
    assert tick.replanned
    np.testing.assert_allclose(rp.plan_params, plan.params, atol=1e-7 * np.abs(plan.params).max())
    assert abs(tick.energy_left - plan.energy) <= 1e-9 * plan.energy
    # Mid-flight, from where the plan has the robot: the servos' reference goes on continuously, no dearer than
    # the plan's own rest, and lands on the target at rest.
    i = 40
    t, r, u = plan.t[i], plan.q[i, :k], plan.u[i]
    inertia, coupling = problem.tree.momentum_map(r)
    rp = hoprs.TreeReplanner(problem, 500, plan=plan, budget=None)
    tick = rp.step(t, joints=r, theta=plan.q[i, k], joint_rates=u, theta_rate=-(coupling @ u) / inertia)
    assert tick.replanned and abs(tick.momentum) <= 1e-12
    reference = rp.reference(t)
    np.testing.assert_allclose(reference[0], r, atol=1e-12)
    np.testing.assert_allclose(reference[1], u, atol=1e-12)
    rest = float(np.trapezoid(np.sum(plan.u[i:] ** 2, axis=1), plan.t[i:]))
    assert tick.energy_left <= rest * (1 + 1e-3)
    end_r, end_u = rp.reference(problem.duration)
    _, target, _ = problem.values
    np.testing.assert_allclose(end_r, target[:k], atol=1e-9)
    np.testing.assert_allclose(end_u, 0.0, atol=1e-12)
    replanned = rp.plan_problem.tree.simulate(
        rp.plan_params,
        rp.plan_problem.duration,
        start=np.array(rp.plan_problem.values[0]),
        start_controls=np.array(rp.plan_problem.rates),
        steps=rp.rk4_steps,
    )
    assert abs(replanned.final_state[k] - target[k]) <= 1e-9


def test_bad_measurements_are_refused_naming_the_joint() -> None:
    problem = problem_of("knee_leg")
    rp = hoprs.TreeReplanner(problem, 500, plan=hoprs.optimize(problem, seed=0), budget=None)
    tick = rp.step(0.1, joints={"hip": 0.0, "knee": -0.8}, theta=math.nan, joint_rates=(0.0, 0.0), theta_rate=0.0)
    assert tick.status == "refused: theta = nan is not finite"
    tick = rp.step(0.2, joints=(0.0, 0.5), theta=0.0, joint_rates=(0.0, 0.0), theta_rate=0.0)
    assert tick.status == "refused: knee = 0.5 is outside its range (-2.2, 0.0)"
    with pytest.raises(ValueError, match="joints must have 2 values"):
        rp.step(0.3, joints=(0.0,), theta=0.0, joint_rates=(0.0, 0.0), theta_rate=0.0)
    with pytest.raises(ValueError, match="t must increase"):
        rp.step(0.2, joints=(0.0, -0.8), theta=0.0, joint_rates=(0.0, 0.0), theta_rate=0.0)
    with pytest.raises(TypeError, match=r"problem must be a hoprs\.TreeProblem"):
        hoprs.TreeReplanner(hoprs.Problem())  # type: ignore[arg-type]


def heavy(name: str, body: int) -> hoprs.PlanarTree:
    """The example's tree with body ``body`` 10% heavier (its mass and inertia) than the MJCF robot's."""
    tree = tree_of(name)
    masses, inertias = list(tree.masses), list(tree.inertias)
    masses[body] *= 1.1
    inertias[body] *= 1.1
    return dataclasses.replace(tree, masses=tuple(masses), inertias=tuple(inertias))


@pytest.mark.parametrize(("name", "body"), [("knee_leg", 1), ("tailed_hopper", 1)])
def test_the_closed_loop_lands_where_the_open_loop_misses_by_degrees(name: str, body: int) -> None:
    from hoprs.mujoco_tree import fly_tree

    problem = dataclasses.replace(problem_of(name), tree=heavy(name, body))
    plan = hoprs.optimize(problem, seed=0)
    # The servos lag 10 ms, believed 8 ms; the body turns at 0.3 rad/s at takeoff, untold; noise 1e-4 at 500 Hz.
    rp = hoprs.TreeReplanner(problem, 500, plan=plan, budget=None, servo_lag=0.008)
    flight = fly_tree(os.path.join(EXAMPLES, f"{name}.xml"), rp, body_rate=0.3, servo_lag=0.010, noise=1e-4, seed=1)
    print(flight.describe())
    assert abs(math.degrees(flight.open_loop_theta_error)) > 2.0
    assert abs(math.degrees(flight.theta_error)) < 0.1
    assert np.abs(flight.landing_error[:-1]).max() < 2e-3
    assert np.all(flight.breach == 0.0)
    assert sum(tick.replanned for tick in flight.log) > len(flight.log) // 2


def flown(name: str, body: int, duration: float, seed: int, **settings: object) -> object:
    """The issue-25 flight of an example: the planner's tree 10% heavy in ``body``, the servos lagging 10 ms
    believed 8 ms, an untold takeoff rate of 0.3 rad/s, noise 1e-4 at 500 Hz; ``settings`` the replanner's."""
    return flown_with(name, body, duration, seed, **settings)[0]


def flown_with(name: str, body: int, duration: float, seed: int, **settings: object) -> tuple[object, object]:
    """:func:`flown`'s flight and its replanner."""
    from hoprs.mujoco_tree import fly_tree

    problem = dataclasses.replace(problem_of(name), tree=heavy(name, body), duration=duration)
    plan = hoprs.optimize(problem, seed=0)
    rp = hoprs.TreeReplanner(problem, 500, plan=plan, servo_lag=0.008, **settings)  # type: ignore[arg-type]
    flight = fly_tree(os.path.join(EXAMPLES, f"{name}.xml"), rp, body_rate=0.3, servo_lag=0.010, noise=1e-4, seed=seed)
    return flight, rp


@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize(
    ("name", "body", "duration"),
    [("quadruped", 1, 0.4), ("diver", 0, 0.5)],  # the front thigh heavy; the torso heavy
)
def test_the_quadruped_and_the_diver_land_behind_real_servos_within_a_tick(
    name: str, body: int, duration: float, seed: int
) -> None:
    # The budget is one tick (2 ms): a late replan is kept out of force and is the next tick's warm start.
    flight = flown(name, body, duration, seed)
    print(flight.describe())
    assert abs(math.degrees(flight.open_loop_theta_error)) > 3.0
    assert abs(math.degrees(flight.theta_error)) < 0.1
    assert np.abs(flight.landing_error[:-1]).max() < 2e-3
    assert np.all(flight.breach == 0.0)


# The flights where the model's own momentum estimate swung with the joints (a limb or the knee leg's body 10%
# heavy: 0.15-1.9 deg off before the masses were fitted), at the ends of issue 25's range of flights.
HEAVY_LIMBS = [
    ("diver", 1, 0.6),  # the arms
    ("diver", 2, 0.4),  # the legs
    ("knee_leg", 0, 0.3),  # the body
    ("knee_leg", 2, 0.5),  # the shank
]
SLOW_HEAVY_LIMBS = [
    ("diver", 1, 0.3),
    ("diver", 2, 0.6),
    ("knee_leg", 0, 0.6),
    ("knee_leg", 2, 0.3),
    ("quadruped", 2, 0.3),  # the front shank
    ("quadruped", 4, 0.6),  # the rear shank
    ("tailed_hopper", 1, 0.4),  # the hip's link
]


def lands_with_the_masses_found(name: str, body: int, duration: float, seed: int) -> None:
    flight, rp = flown_with(name, body, duration, seed)
    print(flight.describe())  # type: ignore[attr-defined]
    assert abs(math.degrees(flight.open_loop_theta_error)) > 3.0  # type: ignore[attr-defined]
    assert abs(math.degrees(flight.theta_error)) < 0.1  # type: ignore[attr-defined]
    assert np.abs(flight.landing_error[:-1]).max() < 2e-3  # type: ignore[attr-defined]
    assert np.all(flight.breach == 0.0)  # type: ignore[attr-defined]
    # The plan in force is its problem's, on the tree it was planned with (the masses and inertias as fitted
    # then), which turns the body as the robot (the MJCF's tree) does, with its momentum from takeoff (the
    # joints at rest, the body at 0.3 rad/s), at any joint positions and rates, where the model 10% heavy does not.
    last = rp.plan_problem  # type: ignore[attr-defined]
    truth, model = tree_of(name), heavy(name, body)
    start = np.array(problem_of(name).values[0][:-1])
    momentum = truth.momentum_map(start)[0] * 0.3
    rng = np.random.default_rng(0)
    rates, fitted, modelled = [], [], []
    for _ in range(50):
        r = np.array([rng.uniform(*span) for span in truth.ranges])
        u = rng.uniform(-5.0, 5.0, r.size)
        rates.append(truth.rate(r, u, momentum))
        fitted.append(last.tree.rate(r, u, last.momentum))
        modelled.append(model.rate(r, u, momentum))
    scale = np.abs(rates).max()
    fitted_error = np.abs(np.subtract(fitted, rates)).max() / scale
    model_error = np.abs(np.subtract(modelled, rates)).max() / scale
    print(f"body rate off by {fitted_error:.1e} (fitted), {model_error:.1e} (model) of its largest")
    assert fitted_error < 5e-3 < model_error
    assert rp.link_scales.shape == (2, len(truth.masses))  # type: ignore[attr-defined]
    motion = last.tree.simulate(
        rp.plan_params,  # type: ignore[attr-defined]
        last.duration,
        start=np.array(last.start),
        momentum=last.momentum,
        steps=last.rk4_steps,
        start_controls=np.array(last.rates),
    )
    assert abs(motion.final_state[-1] - last.values[1][-1]) < 1e-6


@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize(("name", "body", "duration"), HEAVY_LIMBS)
def test_a_heavy_limb_or_body_is_found_by_the_fit_and_the_flight_lands(
    name: str, body: int, duration: float, seed: int
) -> None:
    lands_with_the_masses_found(name, body, duration, seed)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize(("name", "body", "duration"), SLOW_HEAVY_LIMBS)
def test_every_tree_lands_with_any_link_heavy_at_both_ends_of_the_flights(
    name: str, body: int, duration: float, seed: int
) -> None:
    lands_with_the_masses_found(name, body, duration, seed)


def test_without_the_fit_the_heavy_arms_swing_the_momentum_and_the_diver_misses() -> None:
    # The cause the fit removes: the model's per-tick estimate swings with the arms' rate (the true momentum
    # is constant), and the last replans chase it.
    flight, rp = flown_with("diver", 1, 0.6, 1, fit_masses=False, budget=None)
    momenta = np.array([tick.momentum for tick in flight.log if tick.status == "replanned"])  # type: ignore[attr-defined]
    assert momenta.max() - momenta.min() > 0.5 * abs(np.median(momenta))
    assert abs(math.degrees(flight.theta_error)) > 0.5  # type: ignore[attr-defined]
    np.testing.assert_array_equal(rp.link_scales, 1.0)  # type: ignore[attr-defined]
    # With the fit, the momentum and the tree agree with the takeoff: the joints at rest, the body at 0.3 rad/s.
    fitted, rp = flown_with("diver", 1, 0.6, 1, budget=None)
    assert abs(math.degrees(fitted.theta_error)) < 0.1  # type: ignore[attr-defined]
    last = rp.plan_problem  # type: ignore[attr-defined]
    start = np.array(problem_of("diver").values[0][:-1])
    assert abs(last.tree.rate(start, np.zeros(2), last.momentum) - 0.3) < 3e-3


def test_a_real_time_iteration_bounds_each_tree_tick_and_still_lands() -> None:
    # At most three SQP iterations per tick: a replan that runs out is carried to the next tick, or put in force
    # where it already meets the target within 1e-6 and every range; the flight lands as the unbounded loop does.
    flight = flown("quadruped", 1, 0.5, 1, iterations=3)
    print(flight.describe())
    ran = [tick for tick in flight.log if tick.replan_time > 0]
    assert ran and max(tick.iterations for tick in ran) <= 3
    assert sum(tick.replanned for tick in ran) > len(ran) // 2
    assert any(tick.status == "kept: the replan did not converge" for tick in ran)
    assert abs(math.degrees(flight.theta_error)) < 0.1
    assert np.abs(flight.landing_error[:-1]).max() < 2e-3
    assert np.all(flight.breach == 0.0)


@pytest.mark.parametrize(
    ("value", "error", "match"),
    [
        (0, ValueError, r"iterations must be an int in \[1, 150\], got 0"),
        (151, ValueError, r"iterations must be an int in \[1, 150\], got 151"),
        (2.5, TypeError, "iterations must be an int, got float"),
        (True, TypeError, "iterations must be an int, got bool"),
    ],
)
def test_bad_iterations_are_refused_by_name(value: object, error: type, match: str) -> None:
    problem = problem_of("knee_leg")
    plan = hoprs.optimize(problem, seed=0)
    with pytest.raises(error, match=match):
        hoprs.TreeReplanner(problem, 500, plan=plan, iterations=value)  # type: ignore[arg-type]


def test_a_fit_masses_that_is_not_a_bool_is_refused_by_name() -> None:
    problem = problem_of("knee_leg")
    plan = hoprs.optimize(problem, seed=0)
    with pytest.raises(TypeError, match="fit_masses must be a bool, got str"):
        hoprs.TreeReplanner(problem, 500, plan=plan, fit_masses="no")  # type: ignore[arg-type]


def test_a_bounded_trees_closed_loop_holds_its_speed_bound_and_lands() -> None:
    """The knee leg's knee speed bounded at 0.9 of the unbounded plan's peak: every replan is the bounded
    problem (its plans hold the bound), and the issue-25 flight lands as the unbounded one does."""
    from hoprs.mujoco_tree import fly_tree

    base = dataclasses.replace(problem_of("knee_leg"), tree=heavy("knee_leg", 1), target=(0.3, -0.6, 0.0))
    bound = 0.9 * float(np.abs(hoprs.optimize(base, seed=0).u[:, 1]).max())
    problem = dataclasses.replace(base, speed={"knee": bound})
    plan = hoprs.optimize(problem, seed=0)
    assert abs(np.abs(plan.u[:, 1]).max() - bound) < 1e-3 * bound  # the bound shapes the first plan
    # The budget is one tick (2 ms), as a robot's loop would have it.
    rp = hoprs.TreeReplanner(problem, 500, plan=plan, servo_lag=0.008)
    flight = fly_tree(os.path.join(EXAMPLES, "knee_leg.xml"), rp, body_rate=0.3, servo_lag=0.010, noise=1e-4, seed=1)
    assert abs(math.degrees(flight.open_loop_theta_error)) > 3.0
    assert abs(math.degrees(flight.theta_error)) < 0.1 and np.abs(flight.landing_error[:-1]).max() < 2e-3
    assert sum(tick.replanned for tick in flight.log) > len(flight.log) // 2
    last = rp.plan_problem
    assert last.bounds == problem.bounds
    motion = last.tree.simulate(
        rp.plan_params,
        last.duration,
        start=np.array(last.start),
        momentum=last.momentum,
        steps=last.rk4_steps,
        samples=5001,
        start_controls=np.array(last.rates),
    )
    assert np.abs(motion.u[:, 1]).max() <= bound + 1e-9
