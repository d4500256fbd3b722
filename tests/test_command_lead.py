"""The servos' commands within the joints' ranges (``Limits.command_lead``): a plan keeps ``r + tau r'`` within
the hip's and the leg's ranges at every instant (checked on a fine grid by SciPy alone), the limit is the same
at every time scale, a lead of zero changes nothing, the summary and TOML files carry it, and bad leads or a
target no lagging servo can reach are refused by name."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from reference import scipy_limits
from scipy.interpolate import CubicSpline

import hoprs
from hoprs.configfile import Config, dumps, loads

TARGET = (0.27, 0.12, -0.46)  # the free optimum of the paper's robot sends the leg past both ends of its stroke


def robot(**limits: object) -> hoprs.Robot:
    return hoprs.Robot(limits=hoprs.Limits(**limits))  # type: ignore[arg-type]


def commands(problem: hoprs.Problem, params: np.ndarray, lead: tuple[float, float], t: np.ndarray) -> np.ndarray:
    """``r_k(t) + tau_k u_k(t)`` per joint, from SciPy's natural spline through the knot values and its exact
    antiderivative."""
    knots = np.linspace(0.0, problem.duration, problem.intervals + 1)
    n = problem.intervals - 1
    out = []
    for c in range(2):
        values = np.r_[problem.start_controls[c], params[c * n : (c + 1) * n], 0.0]
        u = CubicSpline(knots, values, bc_type="natural")
        out.append(problem.start[c] + u.antiderivative()(t) + lead[c] * u(t))
    return np.array(out)


@pytest.mark.parametrize(("limits", "joint"), [({}, 1), ({"leg": None, "hip": (-0.3, 0.9)}, 0)])
def test_a_plan_keeps_the_servos_command_within_the_range_it_touches(limits: dict[str, object], joint: int) -> None:
    lead = (0.3, 0.3)
    problem = hoprs.Problem(robot=robot(command_lead=lead, **limits), target=TARGET)
    res = hoprs.optimize(problem)
    assert res.ok and res.within_limits
    low, high = (problem.robot.limits.hip, problem.robot.limits.leg)[joint]  # type: ignore[misc]
    t = np.linspace(0.0, problem.duration, 100_001)
    command = commands(problem, res.params, lead, t)[joint]
    # Within the range on the grid, and on its end where the plan runs outward.
    assert command.min() >= low - 1e-9 and command.max() <= high + 1e-9
    assert command.max() == pytest.approx(high, abs=1e-7)
    (report,) = (r for r in res.limits if r.name == f"command[{joint}]")
    assert report.active and report.multiplier_high > 0 and report.unit == ("rad", "m")[joint]
    # The plan without the lead is cheaper, and its command breaks the range.
    free = hoprs.optimize(replace(problem, robot=robot(**limits)))
    assert free.energy < res.energy
    assert commands(problem, free.params, lead, t)[joint].max() > high + 1e-2


def test_the_command_limit_is_the_same_at_every_time_scale() -> None:
    # t -> s t leaves every path and the command r + tau dr/dt the same with the lead s tau: the knot values of a
    # 0.4 s flight are those of the 5 s one times 5 / 0.4.
    long = hoprs.optimize(hoprs.Problem(robot=robot(command_lead=(0.5, 0.5)), target=TARGET))
    s = 5.0 / 0.4
    short = hoprs.optimize(hoprs.Problem(robot=robot(command_lead=(0.5 / s, 0.5 / s)), target=TARGET, duration=0.4))
    np.testing.assert_allclose(short.params, s * long.params, rtol=1e-8, atol=1e-8 * s)
    assert short.energy == pytest.approx(s * long.energy, rel=1e-10)


def test_a_lead_of_zero_changes_nothing() -> None:
    plain = hoprs.optimize(hoprs.Problem(robot=robot(leg=None, hip=(-0.3, 0.9)), target=TARGET))
    zero = hoprs.optimize(hoprs.Problem(robot=robot(leg=None, hip=(-0.3, 0.9), command_lead=(0.0, 0.0)), target=TARGET))
    assert np.array_equal(plain.params, zero.params) and plain.energy == zero.energy
    assert [r.name for r in zero.limits] == ["hip"]


def test_a_fourier_plan_keeps_the_command_within_the_range() -> None:
    lead = (0.5, 0.5)
    problem = hoprs.Problem(robot=robot(command_lead=lead), target=TARGET, basis="fourier", harmonics=3)
    res = hoprs.optimize(problem)
    assert res.ok
    # The command from the sampled motion: l + tau u2 over the returned samples.
    command = res.q[:, 1] + lead[1] * res.u[:, 1]
    assert command.max() <= 0.5 + 1e-9 and command.min() >= -1e-9
    (report,) = (r for r in res.limits if r.name == "command[1]")
    assert report.highest == pytest.approx(0.5, abs=1e-7)


def test_the_summary_and_the_configuration_file_carry_the_lead() -> None:
    problem = hoprs.Problem(robot=robot(command_lead=(0.25, 0.5)), target=TARGET)
    res = hoprs.optimize(problem)
    assert "command[1] in [0, 0.5] m" in res.summary()
    config = loads(dumps(Config(problem)))
    assert config.problem == problem and config.problem.robot.limits.command_lead == (0.25, 0.5)
    assert "command_lead = [0.25, 0.5]" in dumps(Config(problem))


def test_bad_leads_and_unreachable_targets_are_refused_by_name() -> None:
    for bad, message in [
        ((-0.01, 0.0), r"Robot\.limits\.command_lead\[0\] must be finite and in \[0, 60\] s"),
        ((0.0, float("nan")), r"Robot\.limits\.command_lead\[1\]"),
    ]:
        with pytest.raises(ValueError, match=message):
            robot(command_lead=bad)
    with pytest.raises(TypeError, match=r"Robot\.limits\.command_lead"):
        hoprs.Limits(command_lead=0.01)  # type: ignore[arg-type]
    # Behind a lag, with its command within the range, a servo reaches the range's end only as t -> infinity.
    with pytest.raises(ValueError, match=r"Problem\.target\[1\] must be inside Robot\.limits\.leg = \[0, 0\.5\] m"):
        hoprs.Problem(robot=robot(command_lead=(0.0, 0.01)), target=(0.2, 0.5, 0.0))
    hoprs.Problem(robot=robot(command_lead=(0.01, 0.0)), target=(0.2, 0.5, 0.0))  # no lead on the leg
    with pytest.raises(ValueError, match=r"Problem\.start_controls\[1\] must be a servo command"):
        hoprs.Problem(robot=robot(command_lead=(0.0, 0.1)), start=(0.0, 0.45, 0.0), start_controls=(0.0, 1.0))
    tree = hoprs.PlanarTree.from_mjcf("examples/quadruped.xml")
    with pytest.raises(ValueError, match=r"Limits\.command_lead is the two-joint robot's"):
        tree.with_limits(hoprs.Limits(leg=None, command_lead=(0.01, 0.01)))


def test_the_grid_check_agrees_with_the_shared_reference() -> None:
    # The reference model of the limits' tests sees the commands too: a plan within them passes, one without
    # the lead does not.
    problem = hoprs.Problem(robot=robot(command_lead=(0.3, 0.3)), target=TARGET)
    g = scipy_limits(problem, 20_001)
    assert g(hoprs.optimize(problem).params).min() >= -1e-9
    assert g(hoprs.optimize(replace(problem, robot=robot())).params).min() < -1e-2
