"""The robot's limits: the constrained optimum against an independent SciPy solve, the limits at dense samples,
the KKT conditions with inequality multipliers, the best of several local optima on every seed, and the
infeasible requests that are refused by name."""

from dataclasses import replace

import numpy as np
import pytest
from reference import reference, scipy_limits
from scipy.integrate import simpson
from scipy.interpolate import CubicSpline
from scipy.optimize import minimize

import hoprs

HARD = (0.27, 0.12, -0.46)  # the free optimum sends the leg to 0.92 m and below 0


def limited(target: tuple[float, float, float] | None = None, momentum: float = 0.0, **limits: object) -> hoprs.Problem:
    robot = hoprs.Robot(momentum=momentum, limits=hoprs.Limits(**limits))  # type: ignore[arg-type]
    return hoprs.Problem(robot=robot) if target is None else hoprs.Problem(robot=robot, target=target)


# Each kind of limit active on its own, all together, and the leg with a momentum.
CASES = {
    "leg": (limited(HARD), ["leg"]),
    "hip": (limited(HARD, leg=None, hip=(-0.3, 0.9)), ["hip"]),
    "speed": (limited((-np.pi / 4, 0.25, 0.2), leg=None, speed=(0.22, 0.25)), ["speed[0]"]),
    "acceleration": (limited(leg=None, acceleration=(0.2, 0.3)), ["acceleration[0]", "acceleration[1]"]),
    "all": (
        limited((-0.6, 0.2, 0.2), leg=(0.0, 0.45), hip=(-0.7, 0.2), speed=(0.3, 0.25), acceleration=(0.3, 0.3)),
        ["leg", "acceleration[0]", "acceleration[1]"],
    ),
    "momentum": (limited((-0.4, 0.2, 0.5), momentum=0.3), ["leg"]),
    "command": (limited(HARD, command_lead=(0.5, 0.5)), ["command[1]"]),
    "hip command": (limited(HARD, leg=None, hip=(-0.3, 0.9), command_lead=(0.2, 0.2)), ["command[0]"]),
}
# The same from motors already moving (Problem.start_controls, as a replan from mid-flight starts).
CASES |= {
    "leg, moving": (replace(CASES["leg"][0], start_controls=(0.2, 0.1)), ["leg"]),
    "hip, moving": (replace(CASES["hip"][0], start_controls=(-0.15, 0.2)), ["hip"]),
    "acceleration, moving": (
        replace(CASES["acceleration"][0], start_controls=(-0.15, 0.2)),
        ["acceleration[0]", "acceleration[1]"],
    ),
    "all, moving": (
        replace(CASES["all"][0], start_controls=(0.2, 0.1)),
        ["speed[1]", "acceleration[0]", "acceleration[1]"],
    ),
    "momentum, moving": (replace(CASES["momentum"][0], start_controls=(-0.15, 0.2)), ["leg"]),
    "command, moving": (
        replace(limited(HARD, command_lead=(0.2, 0.2)), start_controls=(0.2, 0.1)),
        ["command[1]"],
    ),
}


def scipy_energy(problem: hoprs.Problem):  # type: ignore[no-untyped-def]
    knots = np.linspace(0.0, problem.duration, problem.intervals + 1)
    n = problem.intervals - 1
    fine = np.linspace(0.0, problem.duration, 4001)

    def energy(lam: np.ndarray) -> float:
        return float(
            sum(
                simpson(
                    CubicSpline(
                        knots, np.r_[problem.start_controls[c], lam[c * n : (c + 1) * n], 0.0], bc_type="natural"
                    )(fine)
                    ** 2,
                    x=fine,
                )
                for c in range(2)
            )
        )

    return energy


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_constrained_optimum_matches_an_independent_slsqp_solve(name: str) -> None:
    problem, active = CASES[name]
    res = hoprs.optimize(problem)
    assert res.polish_converged and res.within_limits
    assert np.max(np.abs(res.terminal_residual)) <= 1e-10
    assert res.kkt_residual <= 1e-8
    reports = {r.name: r for r in res.limits}
    for limit in active:
        assert reports[limit].active and reports[limit].multiplier > 0, reports[limit]
    # The limits hold at 1e5 samples of the motion, computed by SciPy alone.
    assert scipy_limits(problem, 100_001)(res.params).min() >= -1e-9
    # SLSQP on a SciPy-only model (DOP853 for Eq. 3), the limits at 20001 samples, from near the answer. Its
    # iterations from there vary with the start's last digits (its gradients are differences): on "hip, moving"
    # the answer moved by 1e-14 in a rounding of the polish took it from fewer than 200 to 250.
    energy, g = scipy_energy(problem), scipy_limits(problem, 20_001)
    target = np.asarray(problem.target)
    independent = minimize(
        energy,
        res.params + 1e-3 * np.random.default_rng(0).standard_normal(problem.dimension),
        constraints=[
            {"type": "eq", "fun": lambda lam: reference(problem, lam, np.array([problem.duration]))[-1] - target},
            {"type": "ineq", "fun": g},
        ],
        method="SLSQP",
        options={"ftol": 1e-14, "maxiter": 400},
    )
    assert independent.success, independent.message
    assert g(independent.x).min() >= -1e-8
    assert res.energy == pytest.approx(independent.fun, rel=1e-6)


def test_multipliers_of_the_limits_satisfy_stationarity() -> None:
    problem, _ = CASES["hip"]
    res = hoprs.optimize(problem)
    (hip,) = res.limits
    assert hip.multiplier_low > 0 and hip.multiplier_high > 0
    # Relaxing an active bound by delta saves about its multiplier x delta of energy (the envelope theorem).
    delta = 1e-6
    for bounds, multiplier in [((-0.3 - delta, 0.9), hip.multiplier_low), ((-0.3, 0.9 + delta), hip.multiplier_high)]:
        saved = res.energy - hoprs.optimize(limited(HARD, leg=None, hip=bounds)).energy
        assert saved == pytest.approx(multiplier * delta, rel=1e-3)


def test_the_papers_run_is_unchanged_by_its_stroke() -> None:
    res = hoprs.optimize()
    free = hoprs.optimize(hoprs.Problem(robot=hoprs.Robot(limits=hoprs.Limits.none())))
    assert res.energy == pytest.approx(0.3178279722, abs=1e-10)
    assert res.energy == pytest.approx(free.energy, rel=1e-12)
    (leg,) = res.limits
    assert leg.highest == pytest.approx(0.4968, abs=1e-4) and leg.multiplier == 0.0


def test_the_papers_pure_pso_reports_the_stroke_it_breaks() -> None:
    res = hoprs.optimize(polish=False)
    (leg,) = res.limits
    assert not res.within_limits and leg.broken == "high"
    assert leg.highest == pytest.approx(0.6264, abs=1e-4)
    assert "BROKEN: above the high bound by 0.126 m" in res.summary()


def many_start_reference(problem: hoprs.Problem, starts: int) -> float:
    """The lowest energy SLSQP finds from ``starts`` random starts (hoprs.simulate for Eq. 3, the limits at
    2001 samples), among the runs that meet the target and the limits."""
    g = scipy_limits(problem, 2001)
    target = np.asarray(problem.target)
    rng = np.random.default_rng(7)
    best = np.inf
    for _ in range(starts):
        run = minimize(
            lambda lam: hoprs.simulate(problem, lam).energy,
            rng.uniform(-1.5, 1.5, problem.dimension),
            constraints=[
                {"type": "eq", "fun": lambda lam: hoprs.simulate(problem, lam).final_state - target},
                {"type": "ineq", "fun": g},
            ],
            method="SLSQP",
            options={"maxiter": 300},
        )
        met = np.max(np.abs(hoprs.simulate(problem, run.x).final_state - target)) < 1e-6 and g(run.x).min() > -1e-6
        if run.success and met:
            best = min(best, run.fun)
    return best


@pytest.mark.slow
def test_every_seed_finds_the_best_of_several_local_optima() -> None:
    problem = limited(HARD)
    reference_energy = many_start_reference(problem, 24)
    energies = np.array([hoprs.optimize(problem, seed=s).energy for s in range(20)])
    # The sampled limits of the reference are a slight relaxation: it may lie a little below.
    assert np.all(energies <= reference_energy * (1 + 1e-5)), (energies, reference_energy)
    assert np.ptp(energies) <= 1e-8 * energies.min()


def test_a_start_or_target_outside_a_limit_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match=r"Problem\.target\[1\] must be within Robot\.limits\.leg = \[0, 0\.5\] m"):
        hoprs.Problem(target=(0.0, 0.7, 0.0))
    with pytest.raises(ValueError, match=r"Problem\.start\[0\] must be within Robot\.limits\.hip"):
        limited(hip=(-1.0, -0.1))
    for bad, field in [
        ({"leg": (0.5, 0.0)}, "leg"),
        ({"hip": (0.1, 0.1)}, "hip"),
        ({"speed": (-0.1, 0.2)}, r"speed\[0\]"),
        ({"acceleration": (0.2, float("nan"))}, r"acceleration\[1\]"),
    ]:
        with pytest.raises(ValueError, match=rf"Robot\.limits\.{field}"):
            hoprs.Robot(limits=hoprs.Limits(**bad))  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"Robot\.limits\.speed"):
        hoprs.Limits(speed=0.3)  # type: ignore[arg-type]


def test_a_speed_too_low_to_swing_the_leg_is_infeasible() -> None:
    problem = limited(leg=None, speed=(0.1, 0.25))
    with pytest.raises(
        hoprs.InfeasibleError, match=r"moves psi from 0 to -0\.7854 rad .*: speed \|u1\| <= 0\.1 rad/s is in the way"
    ):
        hoprs.optimize(problem)
    assert issubclass(hoprs.InfeasibleError, ValueError)


def test_a_theta_out_of_reach_names_the_range_found() -> None:
    problem = limited(leg=None, speed=(0.22, 0.25))
    with pytest.raises(hoprs.InfeasibleError, match=r"theta target 0\.2618 rad is out of reach") as info:
        hoprs.optimize(problem)
    low, high = (float(v) for v in str(info.value).split("spans [")[1].split("]")[0].split(","))
    # SLSQP maximising theta(T) within the same limits (the bound this problem's reference study found).
    assert 0.2470 <= high < problem.target[2] and low < high


# A hop's flight: the leg, hip, motors' speeds and accelerations all shape how far theta(T) can go.
HOP = hoprs.Robot(
    body_inertia=0.5,
    leg_mass=1.5,
    upper_leg=0.3,
    limits=hoprs.Limits(leg=(0, 0.3), hip=(-1, 1), speed=(15, 3), acceleration=(300, 60)),
)


def hop(theta: float) -> hoprs.Problem:
    return hoprs.Problem.from_hop(1.5, 9.81, robot=HOP, target=(0.49, 0.2, theta))


def reported_range(problem: hoprs.Problem) -> tuple[float, float]:
    with pytest.raises(hoprs.InfeasibleError, match=r"is out of reach") as info:
        hoprs.optimize(problem)
    low, high = (float(v) for v in str(info.value).split("spans [")[1].split("]")[0].split(","))
    return low, high


def slsqp_extreme(problem: hoprs.Problem, start: np.ndarray, sign: float) -> float:
    """SLSQP on the SciPy-only model maximising (sign = 1) or minimising theta(T) with psi(T), l(T) at the
    target and the limits at 5001 samples, from ``start``."""
    g = scipy_limits(problem, 5001)
    end = np.array([problem.duration])
    target = np.asarray(problem.target)
    run = minimize(
        lambda lam: -sign * reference(problem, lam, end)[-1, 2],
        start,
        constraints=[
            {"type": "eq", "fun": lambda lam: reference(problem, lam, end)[-1, :2] - target[:2]},
            {"type": "ineq", "fun": g},
        ],
        method="SLSQP",
        options={"ftol": 1e-12, "maxiter": 200},
    )
    assert run.success, run.message
    assert g(run.x).min() >= -1e-8
    return float(reference(problem, run.x, end)[-1, 2])


@pytest.mark.slow
def test_an_out_of_reach_theta_reports_the_extremes_slsqp_finds() -> None:
    low, high = reported_range(hop(0.0123))
    # SLSQP from motions within the limits near either end: plans of reachable targets, slightly disturbed.
    rng = np.random.default_rng(3)
    for theta, sign, found in [(0.012, 1.0, high), (-0.48, -1.0, low)]:
        start = hoprs.optimize(hop(theta)).params + 1e-4 * rng.standard_normal(hop(theta).dimension)
        assert found == pytest.approx(slsqp_extreme(hop(0.0123), start, sign), abs=1e-6)
    # theta(T) has a second, lower maximum (0.0083) that one SQP from the motion within the limits ends at:
    # the reach is the higher one, and targets between them plan.
    start = hoprs.optimize(hop(0.008)).params + 1e-4 * rng.standard_normal(hop(0.008).dimension)
    assert slsqp_extreme(hop(0.0123), start, 1.0) < high - 3e-3
    assert hoprs.optimize(hop(0.01)).ok
    # The range is where plans exist: just inside each end plans, just outside is refused with the same range.
    for inside, outside in [(high - 1e-5, high + 1e-5), (low + 1e-5, low - 1e-5)]:
        res = hoprs.optimize(hop(inside))
        assert res.polish_converged and res.within_limits and res.final_error < 1e-9
        assert reported_range(hop(outside)) == pytest.approx((low, high), abs=1e-7)
