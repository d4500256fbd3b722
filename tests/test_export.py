"""Export for a motor controller: the JSON pieces re-evaluate to the spline, the CSV samples are the motion."""

import io
import json

import numpy as np
import pytest

import hoprs
from hoprs import export


@pytest.fixture(scope="module")
def result() -> hoprs.Result:
    problem = hoprs.Problem(intervals=7, duration=3.5, target=(-0.6, 0.2, 0.15))
    return hoprs.optimize(problem, hoprs.Swarm(particles=10, iterations=50), seed=4)


def evaluate(document: dict, t: np.ndarray) -> np.ndarray:  # type: ignore[type-arg]
    """u(t) from the exported pieces, as firmware would: find the interval, then Horner in s = t - knot."""
    knots = np.array(document["knots"])
    i = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
    s = t - knots[i]
    out = []
    for name in ("u1", "u2"):
        a, b, c, d = np.array(document["controls"][name]["pieces"])[i].T
        out.append(a + s * (b + s * (c + s * d)))
    return np.column_stack(out)


def test_json_pieces_re_evaluate_to_the_spline(result: hoprs.Result) -> None:
    document = json.loads(export.to_json(result))
    for samples in (2, 101, 1001):
        motion = hoprs.simulate(result.problem, result.params, samples=samples)
        np.testing.assert_allclose(evaluate(document, motion.t), motion.u, rtol=0, atol=1e-12)
    assert np.array_equal(np.array(document["controls"]["u1"]["pieces"]), result.u_pieces[0])
    assert np.array_equal(np.array(document["knots"]), result.knots)
    assert np.array_equal(np.array(document["params"]), result.params)
    ends = evaluate(document, np.array([0.0, result.problem.duration]))
    assert np.all(np.abs(ends) < 1e-15)


def test_json_carries_units_convention_and_configuration(result: hoprs.Result) -> None:
    document = json.loads(export.to_json(result))
    assert document["format"] == "hoprs-controls" and document["hoprs_version"] == hoprs.__version__
    assert document["units"] == {"t": "s", "u1": "rad/s", "u2": "m/s", "psi": "rad", "l": "m", "theta": "rad"}
    assert "s = t - knots[i]" in document["convention"] and "[a, b, c, d]" in document["convention"]
    configuration = document["configuration"]
    assert configuration["problem"]["intervals"] == 7 and configuration["problem"]["robot"]["leg_mass"] == 10.0
    assert configuration["swarm"]["particles"] == 10 and configuration["seed"] == 4
    robot = configuration["problem"]["robot"]
    limits = hoprs.Limits(**robot["limits"])
    assert limits == result.problem.robot.limits
    rebuilt = hoprs.Robot(**{**robot, "limits": limits})
    assert hoprs.Problem(**{**configuration["problem"], "robot": rebuilt}) == result.problem
    assert "samples" not in document


def test_csv_samples_the_motion_at_the_rate(result: hoprs.Result) -> None:
    text, used = export.to_csv(result, 100.0)
    assert used == 100.0
    lines = text.splitlines()
    assert lines[0] == "t,u1,u2,psi,l,theta"
    table = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1)
    assert table.shape == (351, 6)  # 100 Hz over 3.5 s, both ends
    np.testing.assert_allclose(np.diff(table[:, 0]), 0.01, rtol=0, atol=1e-12)
    motion = hoprs.simulate(result.problem, result.params, samples=351)
    assert np.array_equal(table[:, 0], motion.t)  # repr round-trips: bit for bit
    assert np.array_equal(table[:, 1:3], motion.u) and np.array_equal(table[:, 3:], motion.q)
    assert np.array_equal(table[-1, 3:], hoprs.simulate(result.problem, result.params).final_state)


def test_a_rate_that_does_not_divide_T_uses_the_nearest_that_does(result: hoprs.Result) -> None:
    assert export.sample_rate(3.5, 100.0) == (350, 100.0)
    assert export.sample_rate(3.5, 1.0) == (4, 4 / 3.5)  # 3.5 steps -> 4
    assert export.sample_rate(5.0, 33.0) == (165, 33.0)
    assert export.sample_rate(0.1, 1.0) == (1, 10.0)  # at least one step
    text, used = export.to_csv(result, 1.0)
    assert used == pytest.approx(4 / 3.5) and len(text.splitlines()) == 1 + 5
    with pytest.raises(ValueError, match="rate"):
        export.sample_rate(1.0, 0.0)


def test_json_with_a_rate_carries_the_csv_samples(result: hoprs.Result) -> None:
    document = json.loads(export.to_json(result, 20.0))
    csv = np.loadtxt(io.StringIO(export.to_csv(result, 20.0)[0]), delimiter=",", skiprows=1)
    assert document["samples"]["rate"] == 20.0 and document["samples"]["columns"] == list(export.COLUMNS)
    assert np.array_equal(np.array(document["samples"]["rows"]), csv)


def test_a_trajectory_exports_without_swarm_settings() -> None:
    traj = hoprs.simulate(hoprs.Problem(), np.linspace(-0.2, 0.2, 8))
    document = json.loads(export.to_json(traj))
    assert set(document["configuration"]) == {"problem"}
    np.testing.assert_allclose(evaluate(document, traj.t), traj.u, rtol=0, atol=1e-12)
