"""The command line for trees: ``hoprs tree`` plans an MJCF tree with every joint by name (and flies it in MuJoCo
with ``--replay``); ``hoprs export``, ``plot`` and ``replay`` take a tree's saved result; bad input exits 2 naming
the option and what is allowed."""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
import pytest
from tree_cases import EXAMPLES

import hoprs
from hoprs import cli

pytest.importorskip("mujoco")

KNEE = os.path.join(EXAMPLES, "knee_leg.xml")
PLAN = ["tree", KNEE, "--start", "knee=-0.8", "--target", "hip=0.3", "knee=-0.6", "theta=0.05"]


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("knee")
    assert cli.main([*PLAN, "--out", str(out)]) == 0
    return out / "result.npz"


def test_hoprs_tree_plans_every_joint_by_name_and_replays_it(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main([*PLAN, "--replay"]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith(f"hoprs tree: {KNEE} (2 joints: hip, knee; T = 0.5 s, N = 5; seed 0)\n")
    assert "\nknee   end -0.6000000000 (target -0.6000000000)" in printed
    assert "\ntheta  end  0.0500000000 (target  0.0500000000)" in printed
    landed = [line for line in printed.splitlines() if " landed " in line]
    assert [line.split()[0] for line in landed] == ["hip", "knee", "theta"]
    assert all(abs(float(line.split("error")[1].split()[0])) < 1e-5 for line in landed)


def test_the_saved_plan_is_the_problem_asked_for(saved: Path) -> None:
    result = hoprs.TreeResult.load(saved)
    assert result.problem.values[0] == (0.0, -0.8, 0.0) and result.problem.values[1] == (0.3, -0.6, 0.05)
    assert result.problem.values[2] == ((-1.2, 1.2), (-2.2, 0.0))
    text = (saved.parent / "config.toml").read_text(encoding="utf-8")
    assert "[problem.target]\nhip = 0.3\nknee = -0.6\ntheta = 0.05\n" in text


def test_a_tree_result_exports_plots_and_replays(saved: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["export", str(saved), "--rate", "20"]) == 0
    table = np.loadtxt(io.StringIO(capsys.readouterr().out), delimiter=",", skiprows=1)
    assert table.shape == (11, 6)
    assert cli.main(["export", str(saved), "--format", "json"]) == 0
    assert '"format": "hoprs-tree-controls"' in capsys.readouterr().out
    assert cli.main(["replay", str(saved), "--mjcf", KNEE]) == 0
    assert "\nknee   landed -0.60000" in capsys.readouterr().out
    assert cli.main(["replay", str(saved), "--mjcf", KNEE, "--hip", "hip"]) == 2
    assert "--hip and --leg name a two-joint robot's joints" in capsys.readouterr().err
    assert cli.main(["replay", str(saved), "--mjcf", os.path.join(EXAMPLES, "quadruped.xml")]) == 2
    assert "are not the motion's ('hip', 'knee')" in capsys.readouterr().err
    pytest.importorskip("matplotlib")
    assert cli.main(["plot", str(saved), "--out", str(saved.parent / "figures")]) == 0
    figures = sorted(p.name for p in (saved.parent / "figures").iterdir())
    assert figures == ["configuration.png", "controls.png", "robot.gif", "robot.png"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--target", "neck=1"], "--target neck=1: expected JOINT=VALUE with JOINT one of hip, knee, theta"),
        (["--target", "knee"], "--target knee: expected JOINT=VALUE"),
        (["--target", "knee=x"], "--target knee=x: VALUE must be a number"),
        (["--target", "knee=-1", "knee=-2"], "--target knee=-2: knee is given twice"),
        (
            ["--target", "knee=-1", "--range", "knee=1"],
            "--range knee=1: expected JOINT=LOW:HIGH (numbers) or JOINT=none",
        ),
        (["--target", "knee=-1", "--range", "knee=0:-1"], "TreeProblem.ranges['knee'] must have low < high"),
        (["--target", "knee=-1", "--intervals", "2"], "TreeProblem.intervals must be an int in [3, 1000], got 2"),
        (["--target", "knee=-1", "--speed", "knee=-1"], "TreeProblem.speed['knee'] must be > 0, got -1.0"),
        (["--target", "knee=-1", "--acceleration", "toe=3"], "--acceleration toe=3: expected JOINT=VALUE with JOINT"),
    ],
)
def test_bad_input_exits_2_naming_the_option(args: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["tree", KNEE, *args]) == 2
    assert message in capsys.readouterr().err


def test_a_target_outside_a_range_fails_the_plan_with_exit_1(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["tree", KNEE, "--target", "knee=1"]) == 1
    assert "outside its range [-2.2, 0]" in capsys.readouterr().err
    assert cli.main(["tree", KNEE, "--target", "knee=1", "--range", "knee=none", "--seed", "2"]) == 0


def test_hoprs_tree_holds_a_speed_bound_by_joint_name(capsys: pytest.CaptureFixture[str]) -> None:
    bounded = ["tree", KNEE, "--start", "knee=-0.8", "--target", "hip=0.3", "knee=-0.6", "theta=-0.2"]
    assert cli.main([*bounded, "--speed", "knee=3.0", "--replay"]) == 0
    printed = capsys.readouterr().out
    knee = next(line for line in printed.splitlines() if line.startswith("knee   end"))
    assert "speed |u| <= 3 (reached 3)" in knee
    free = hoprs.optimize(
        hoprs.TreeProblem(
            hoprs.PlanarTree.from_mjcf(KNEE),
            start={"hip": 0.0, "knee": -0.8, "theta": 0.0},
            target={"hip": 0.3, "knee": -0.6, "theta": -0.2},
        )
    )
    assert np.abs(free.u[:, 1]).max() > 3.0  # the bound shapes the plan
