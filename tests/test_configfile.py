"""TOML configuration files: an exact round trip, and every bad file named by file, table and key."""

import dataclasses
import inspect
import math
from pathlib import Path

import numpy as np
import pytest

import hoprs
from hoprs.configfile import Config, ConfigError, dumps, load, loads, run_options


def test_the_paper_configuration_round_trips() -> None:
    text = dumps()
    config = loads(text)
    assert config.problem == hoprs.Problem() and config.swarm == hoprs.Swarm() and config.seed == 0
    assert loads(dumps(config)) == config


def test_every_field_and_optimize_keyword_is_a_key() -> None:
    text = dumps()
    for cls in (hoprs.Limits, hoprs.Robot, hoprs.Problem, hoprs.Swarm):
        for f in dataclasses.fields(cls):
            if f.name not in ("robot", "limits"):
                assert f"\n{f.name} = " in text or f"\n# {f.name} is unset" in text, f.name
    for name in inspect.signature(hoprs.optimize).parameters:
        if name not in ("problem", "swarm", "callback"):
            assert name in run_options()
            assert f"\n{name} = " in text or f"\n# {name} is unset" in text, name


def test_unusual_values_round_trip_exactly() -> None:
    problem = hoprs.Problem(
        robot=hoprs.Robot(body_inertia=1 / 3, momentum=-1e-300),
        duration=0.1 + 0.2,
        intervals=7,
        target=(-math.pi, 1e-17, 2.5e5),
        penalty=123456789.123456789,
        rk4_tolerance=1e-11,
    )
    swarm = hoprs.Swarm(particles=3, iterations=7, inertia=(0.95, 0.25), bounds=(-2.0, 3.0))
    config = Config(problem, swarm, {"seed": 2**64 - 1, "samples": 33, "parallel": False, "out": "here"})
    again = loads(dumps(config))
    assert again.problem == config.problem and again.swarm == config.swarm
    # The file pins optimize()'s defaults for the keys it was not given, so it means the same in later versions.
    assert {k: again.run[k] for k in config.run} == config.run and again.run["callback_every"] == 10
    assert loads(dumps(again)) == again
    assert again.problem.target[1] == 1e-17 and again.problem.penalty == problem.penalty


def test_missing_tables_and_keys_keep_the_defaults() -> None:
    config = loads("[problem]\nduration = 4\n[robot]\nleg_mass = 2\n")
    assert config.problem == hoprs.Problem(duration=4.0, robot=hoprs.Robot(leg_mass=2.0))
    assert config.swarm == hoprs.Swarm() and config.seed == 0 and config.out is None
    assert isinstance(config.problem.duration, float)


BAD = [
    ("[problem]\nduraton = 5.0\n", "[problem] duraton: unknown key"),
    ("[robto]\n", "unknown table [robto]"),
    ("[run]\nsede = 1\n", "[run] sede: unknown key"),
    ("[run]\ncallback = 1\n", "[run] callback: unknown key"),
    ('[problem]\nduration = "5"\n', "[problem] duration: expected a float, got a string"),
    ("[problem]\nintervals = 5.0\n", "[problem] intervals: expected an integer, got a float"),
    ("[problem]\nintervals = true\n", "[problem] intervals: expected an integer, got a boolean"),
    ("[problem]\ntarget = [1.0, 2.0]\n", "[problem] target: expected an array of 3 floats"),
    ("[problem]\ntarget = 1.0\n", "[problem] target: expected an array of 3 floats"),
    ("[problem]\nrobot = 1\n", "[problem] robot: robot is its own table [robot]"),
    ("[swarm]\nparticles = 0\n", "[swarm] particles: Swarm.particles must be"),
    ("[problem]\npenalty = -1.0\n", "[problem] penalty: Problem.penalty must be"),
    ("[problem]\nrk4_steps = 100\nrk4_tolerance = 1e-9\n", "[problem] rk4_"),
    ("[robot]\nbody_inertia = nan\n", "[robot] body_inertia: Robot.body_inertia"),
    ("[run]\nseed = -1\n", "[run] seed: must be in [0, 2^64 - 1]"),
    ("[run]\nseed = 1.5\n", "[run] seed: expected an integer"),
    ("[run]\nparallel = 1\n", "[run] parallel: expected a boolean"),
    ("[run]\nout = 3\n", "[run] out: expected a string"),
    ("run = 3\n", "run must be a table"),
    ("[problem\n", "not valid TOML"),
]


@pytest.mark.parametrize(("text", "message"), BAD, ids=[b[1] for b in BAD])
def test_bad_files_name_the_file_table_and_key(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "study.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as raised:
        load(path)
    assert str(raised.value).startswith(f"{path}: ")
    assert message in str(raised.value)
    assert "\n" not in str(raised.value)


def test_a_missing_file_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read"):
        load(tmp_path / "nothing.toml")


def test_relative_out_is_relative_to_the_file(tmp_path: Path) -> None:
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "c.toml").write_text('[run]\nout = "results"\n')
    assert load(tmp_path / "a" / "c.toml").out == tmp_path / "a" / "results"


def test_a_file_reproduces_its_run_bit_for_bit() -> None:
    problem = hoprs.Problem(target=(-0.5, 0.1, 0.2), intervals=6, duration=4.0)
    swarm = hoprs.Swarm(particles=10, iterations=60)
    config = loads(dumps(Config(problem, swarm, {"seed": 7, "samples": 51})))
    direct = hoprs.optimize(problem, swarm, seed=7, samples=51)
    again = hoprs.optimize(config.problem, config.swarm, **config.optimize_kwargs())
    for name in ("params", "history", "q", "u", "u_pieces", "final_state"):
        assert np.array_equal(getattr(direct, name), getattr(again, name)), name
    assert direct.cost == again.cost and direct.evaluations == again.evaluations
