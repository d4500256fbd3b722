"""A tree's plan in files: saved and loaded back bit for bit, exported as CSV and JSON with every joint named as in
its MJCF file (the CSV read back is the motion, the JSON's pieces are the spline and its configuration rebuilds
the problem); its TOML problem file, read, written and run by ``hoprs run``, a bad one refused naming the table,
the key and what is allowed."""

from __future__ import annotations

import dataclasses
import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from tree_cases import EXAMPLES, problem_of

import hoprs
from hoprs import cli, export, tree_config
from hoprs.configfile import ConfigError

pytest.importorskip("mujoco")


def assert_identical(a: Any, b: Any, where: str = "") -> None:
    """``a`` and ``b`` the same values of the same types, arrays bit for bit (and read-only when loaded), inner
    dataclasses field by field."""
    assert type(a) is type(b), where
    if isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), where
        assert not b.flags.writeable, where
    elif dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            assert_identical(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    else:
        assert a == b, where


@pytest.fixture(scope="module")
def knee() -> hoprs.TreeResult:
    return hoprs.optimize(problem_of("knee_leg", duration=0.4, intervals=6), seed=1)


@pytest.fixture(scope="module")
def tailed() -> hoprs.TreeResult:
    """A tree with a slide among its hinges."""
    return hoprs.optimize(problem_of("tailed_hopper"), seed=0)


def test_a_tree_result_round_trips_bit_for_bit(tmp_path: Path, knee: hoprs.TreeResult) -> None:
    loaded = hoprs.TreeResult.load(knee.save(tmp_path / "knee.npz"))
    assert_identical(knee, loaded)
    assert loaded.problem == knee.problem and loaded.motion.tree == knee.problem.tree
    assert loaded.summary() == knee.summary()
    assert [p.name for p in tmp_path.iterdir()] == ["knee.npz"]
    with pytest.raises(ValueError, match="holds a TreeResult, not a Result"):
        hoprs.Result.load(tmp_path / "knee.npz")


def test_an_infinitely_heavy_base_round_trips(tmp_path: Path) -> None:
    tree = hoprs.PlanarTree(
        joints=("hip",),
        parents=(None,),
        kinds=("hinge",),
        axes=((0.0, 0.0),),
        signs=(1.0,),
        masses=(float("inf"), 1.0),
        inertias=(1.0, 0.1),
        centres=((0.0, 0.0), (-0.5, 0.0)),
    )
    motion = tree.simulate([0.2, -0.1, 0.3], 0.5)
    problem = hoprs.TreeProblem(tree, target={"hip": 0.1, "theta": 0.0}, intervals=4, ranges=None)
    result = hoprs.TreeResult(problem, motion.params, motion.energy, motion.final_state, 0.0, 0.0, 0, 0, 0, motion)
    assert_identical(result, hoprs.TreeResult.load(result.save(tmp_path / "r.npz")))
    document = json.loads(export.to_json(result))
    assert document["configuration"]["tree"]["masses"] == ["inf", 1.0]


def test_a_problem_rebuilds_from_its_checked_values(knee: hoprs.TreeResult) -> None:
    problem = knee.problem
    start, target, ranges = problem.values
    again = hoprs.TreeProblem(
        problem.tree, target=target, start=start, ranges=ranges, duration=problem.duration, intervals=6
    )
    assert again == problem
    with pytest.raises(ValueError, match="one entry per joint"):
        hoprs.TreeProblem(problem.tree, target=target, ranges=[(0.0, 1.0)])
    with pytest.raises(TypeError, match=r"ranges\['hip'\] must be \(low, high\)"):
        hoprs.TreeProblem(problem.tree, target=target, ranges={"hip": 1.0})


def test_the_csv_names_every_joint_and_reads_back_as_the_motion(tailed: hoprs.TreeResult) -> None:
    text, used = export.to_csv(tailed, 100.0)
    assert used == 100.0
    header = text.splitlines()[0].split(",")
    assert header == ["t", "hip", "leg", "tail", "theta", "hip_rate", "leg_rate", "tail_rate"]
    assert export.units(tailed)["leg"] == "m" and export.units(tailed)["leg_rate"] == "m/s"
    assert export.units(tailed)["tail_rate"] == "rad/s" and export.units(tailed)["theta"] == "rad"
    table = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1)
    assert table.shape == (51, 8)  # 100 Hz over 0.5 s, both ends
    problem = tailed.problem
    motion = problem.tree.simulate(tailed.params, problem.duration, start=problem.values[0], samples=51)
    assert np.array_equal(table[:, 0], motion.t)  # repr round-trips: bit for bit
    assert np.array_equal(table[:, 1:5], motion.q) and np.array_equal(table[:, 5:], motion.u)
    np.testing.assert_allclose(table[-1, 1:5], tailed.final_state, rtol=0, atol=1e-13)  # the same 200 RK4 steps


def test_the_json_pieces_are_each_joints_spline(knee: hoprs.TreeResult) -> None:
    document = json.loads(export.to_json(knee, 50.0))
    assert document["format"] == "hoprs-tree-controls" and document["joints"] == ["hip", "knee"]
    assert document["units"]["knee_rate"] == "rad/s" and "s = t - knots[i]" in document["convention"]
    knots = np.array(document["knots"])
    t = np.linspace(0.0, knee.problem.duration, 1001)
    i = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
    s = t - knots[i]
    motion = knee.problem.tree.simulate(knee.params, knee.problem.duration, start=knee.problem.values[0], samples=1001)
    for j, joint in enumerate(("hip", "knee")):
        a, b, c, d = np.array(document["controls"][joint]["pieces"])[i].T
        np.testing.assert_allclose(a + s * (b + s * (c + s * d)), motion.u[:, j], rtol=0, atol=1e-12)
    assert document["target"] == dict(zip(("hip", "knee", "theta"), knee.problem.values[1], strict=True))
    assert document["samples"]["columns"] == ["t", "hip", "knee", "theta", "hip_rate", "knee_rate"]
    csv = np.loadtxt(io.StringIO(export.to_csv(knee, 50.0)[0]), delimiter=",", skiprows=1)
    assert np.array_equal(np.array(document["samples"]["rows"]), csv)


def test_the_json_configuration_rebuilds_the_plan(knee: hoprs.TreeResult) -> None:
    document = json.loads(export.to_json(knee))
    fields = document["configuration"]["tree"]
    tree = hoprs.PlanarTree(**{k: _tuples(v) if isinstance(v, list) else v for k, v in fields.items()})
    assert tree == knee.problem.tree
    settings = document["configuration"]["problem"]
    problem = hoprs.TreeProblem(tree, target=document["target"], start=document["start"], **settings)
    assert problem == knee.problem
    flown = tree.simulate(document["params"], problem.duration, start=problem.values[0], steps=problem.rk4_steps)
    assert flown.final_state.tobytes() == knee.final_state.tobytes()


def _tuples(value: list) -> tuple:  # type: ignore[type-arg]
    return tuple(_tuples(v) if isinstance(v, list) else v for v in value)


def test_names_that_make_two_columns_alike_are_refused(knee: hoprs.TreeResult) -> None:
    tree = dataclasses.replace(knee.problem.tree, joints=("hip", "hip_rate"))
    problem = hoprs.TreeProblem(tree, target=[0.0, 0.0, 0.0], ranges=None)
    clash = dataclasses.replace(knee, problem=problem)
    with pytest.raises(ValueError, match=r"make columns alike: \['hip_rate'\]"):
        export.to_csv(clash, 10.0)


QUADRUPED_TOML = Path(EXAMPLES) / "quadruped.toml"


def test_the_example_file_is_the_quadrupeds_case() -> None:
    config = tree_config.load(QUADRUPED_TOML)
    assert config.problem == problem_of("quadruped")
    assert config.mjcf == Path(EXAMPLES) / "quadruped.xml" and config.seed == 0 and config.out is None
    assert config.optimize_kwargs() == {"seed": 0, "starts": 4, "samples": 201, "parallel": True}
    assert tree_config.is_tree_file(QUADRUPED_TOML) and not tree_config.is_tree_file(Path(EXAMPLES) / "limited.toml")


def test_a_written_file_reads_back_equal(tmp_path: Path) -> None:
    problem = problem_of("tailed_hopper", duration=0.3, ranges={"tail": (-1.0, 1.2)}, momentum=0.01)
    config = tree_config.TreeConfig(Path(EXAMPLES) / "tailed_hopper.xml", problem, {"seed": 7, "starts": 2})
    text = tree_config.dumps(config, folder=tmp_path)
    (tmp_path / "t.toml").write_text(text, encoding="utf-8")
    again = tree_config.load(tmp_path / "t.toml")
    assert again.problem == problem and again.run == {"seed": 7, "starts": 2, "parallel": True, "samples": 201}
    assert again.mjcf.resolve() == config.mjcf.resolve()
    none = tree_config.TreeConfig(config.mjcf, problem_of("tailed_hopper", ranges=None))
    assert "ranges = []" in tree_config.dumps(none)
    assert tree_config.loads(tree_config.dumps(none), folder=".").problem.values[2] == (None, None, None)


BAD = {
    r"unknown table \[swarm\] \(allowed: tree, problem, run\)": ("", "\n[swarm]\nparticles = 3\n"),
    r"\[problem\] penalty: unknown key \(allowed: duration, intervals": (
        "duration = 0.5",
        "duration = 0.5\npenalty = 3",
    ),
    r"\[problem.target\] neck: unknown joint \(allowed: front_hip, .*, theta\)": (
        "theta = 0.05",
        "theta = 0.05\nneck = 1",
    ),
    r"\[problem.target\]: .*missing: \['rear_knee'\]": ("rear_knee = 0.5\n", ""),
    r"\[problem\] intervals: TreeProblem.intervals must be an int in \[3, 1000\], got 2": (
        "intervals = 5",
        "intervals = 2",
    ),
    r"\[problem\] duration: TreeProblem.duration must be > 0 s, got -1.0": ("duration = 0.5", "duration = -1.0"),
    r"\[problem\] duration: .* must be a float, got str": ("duration = 0.5", 'duration = "long"'),
    r'\[problem\] ranges: expected "tree" \(the MJCF ranges\), \[\] \(none\) or the table': (
        'ranges = "tree"',
        'ranges = "mine"',
    ),
    r"\[problem.ranges\] front_knee: .* must have low < high, got \(0.5, -0.5\)": (
        'ranges = "tree"\n',
        "[problem.ranges]\nfront_knee = [0.5, -0.5]\n\n",
    ),
    r"\[problem.target\] theta: .* must be a float, got str": ("theta = 0.05", 'theta = "x"'),
    r"\[tree\] mjcf: no such file .*nothere.xml": ("quadruped.xml", "nothere.xml"),
    r"\[tree\] hip_joint: unknown key \(allowed: mjcf\)": ('"quadruped.xml"', '"quadruped.xml"\nhip_joint = "a"'),
    r"\[run\] seed: must be an integer in \[0, 2\^64 - 1\], got -1": ("seed = 0", "seed = -1"),
    r'\[run\] starts: expected an integer, got a string \("4"\)': ("starts = 4", 'starts = "4"'),
    r"\[run\] samples: must be an integer in \[2, 1000001\], got 1": ("samples = 201", "samples = 1"),
    r"\[run\] method: unknown key \(allowed: seed, starts, parallel, samples, out\)": ("samples = 201", 'method = "x"'),
}


@pytest.mark.parametrize("message", list(BAD))
def test_a_bad_file_is_refused_naming_the_table_the_key_and_what_is_allowed(message: str) -> None:
    old, new = BAD[message]
    text = QUADRUPED_TOML.read_text(encoding="utf-8")
    text = text.replace(old, new, 1) if old else text + new
    assert text != QUADRUPED_TOML.read_text(encoding="utf-8")
    with pytest.raises(ConfigError, match=rf"^q.toml: {message}"):
        tree_config.loads(text, "q.toml", folder=EXAMPLES)


def test_hoprs_run_plans_a_tree_file_and_its_written_file_reruns_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("matplotlib")
    assert cli.main(["run", str(QUADRUPED_TOML), "--out", str(tmp_path / "a"), "--plot"]) == 0
    printed = capsys.readouterr().out
    for joint in ("front_hip", "front_knee", "rear_hip", "rear_knee", "theta"):
        assert f"\n{joint} " in printed
    assert "energy 24.4221989" in printed
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert names == ["config.toml", "configuration.png", "controls.png", "result.npz", "robot.gif", "robot.png"]
    assert cli.main(["run", str(tmp_path / "a" / "config.toml"), "--out", str(tmp_path / "b")]) == 0
    first, second = (hoprs.TreeResult.load(tmp_path / d / "result.npz") for d in "ab")
    assert_identical(first, second)
    assert cli.main(["run", str(QUADRUPED_TOML), "--seed", "3"]) == 0
    assert "seed 3" in capsys.readouterr().out


def test_hoprs_run_refuses_a_bad_tree_file_with_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bad.toml"
    text = QUADRUPED_TOML.read_text(encoding="utf-8").replace("intervals = 5", "intervals = 2")
    path.write_text(text.replace('"quadruped.xml"', json.dumps(str(Path(EXAMPLES) / "quadruped.xml"))))
    assert cli.main(["run", str(path)]) == 2
    assert "[problem] intervals: TreeProblem.intervals must be an int in [3, 1000], got 2" in capsys.readouterr().err
