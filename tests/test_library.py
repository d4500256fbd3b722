"""Motion libraries: built by continuation, kept in one file, and planning any target inside the grid to the
same optimum as a cold multi-start plan."""

import warnings
from pathlib import Path

import numpy as np
import pytest

import hoprs
from hoprs import cli

PSI, THETA = np.meshgrid(np.linspace(-0.9, -0.6, 12), np.linspace(0.1, 0.35, 12))
GRID = np.column_stack([PSI.ravel(), np.full(PSI.size, 0.25), THETA.ravel()])


@pytest.fixture(scope="module")
def library() -> hoprs.Library:
    return hoprs.Library.build(None, GRID)


def test_every_cell_is_solved_and_most_by_continuation(library: hoprs.Library) -> None:
    assert len(library) == 144 and library.ok.all()
    # Each region's first cell is cold, the rest are warm-started from their neighbours.
    assert hoprs.library.REGIONS <= library.cold.sum() <= hoprs.library.REGIONS + 2
    for i in (0, 50, 143):
        cold = hoprs.optimize(hoprs.Problem(target=tuple(GRID[i])), starts=8)
        assert library.energy[i] == pytest.approx(cold.energy, rel=1e-6)


def test_plans_inside_the_grid_match_a_cold_multistart_plan(library: hoprs.Library) -> None:
    rng = np.random.default_rng(11)
    disagreements = []
    n = 100
    for _ in range(n):
        target = np.array([rng.uniform(-0.9, -0.6), 0.25, rng.uniform(0.1, 0.35)])
        planned = library.plan(target)
        cold = hoprs.optimize(hoprs.Problem(target=tuple(target)), starts=8)
        assert planned.warm_start == "polished" and planned.polish_converged and planned.within_limits
        if abs(planned.energy - cold.energy) > 1e-6 * cold.energy:
            disagreements.append((target.tolist(), planned.energy, cold.energy))
    # Every disagreement is reported, and at most 1% are allowed.
    for target, mine, theirs in disagreements:
        warnings.warn(f"library plan at {target}: energy {mine} against the cold plan's {theirs}", stacklevel=1)
    assert len(disagreements) <= n // 100, disagreements


def test_outside_the_grid_the_plan_is_cold(library: hoprs.Library) -> None:
    outside = library.plan((-0.2, 0.25, 0.1))
    assert outside.warm_start is None and outside.polish_converged


def test_the_library_file_round_trips_and_knows_its_problem(library: hoprs.Library, tmp_path: Path) -> None:
    path = library.save(tmp_path / "lib.npz")
    again = hoprs.Library.load(path, problem=hoprs.Problem(target=(0.0, 0.1, 0.0)))
    for name in ("targets", "params", "energy", "ok", "cold"):
        assert np.array_equal(getattr(again, name), getattr(library, name))
    with pytest.raises(ValueError, match=r"a library of another problem .*differs in robot"):
        hoprs.Library.load(path, problem=hoprs.Problem(robot=hoprs.Robot(momentum=0.2)))
    hoprs.optimize(swarm=hoprs.Swarm(iterations=5)).save(tmp_path / "result.npz")
    with pytest.raises(ValueError, match="holds a Result, not a Library"):
        hoprs.Library.load(tmp_path / "result.npz")


def test_bad_grids_and_targets_are_refused_by_name(library: hoprs.Library) -> None:
    with pytest.raises(ValueError, match=r"targets must have shape \(M, 3\) with M >= 1, got \(0, 3\)"):
        hoprs.Library.build(None, np.zeros((0, 3)))
    with pytest.raises(ValueError, match=r"targets must be finite; row 1 is not"):
        hoprs.Library.build(None, np.array([[-0.5, 0.1, 0.2], [np.nan, 0.1, 0.2]]))
    with pytest.raises(ValueError, match="target must be 3 finite floats"):
        library.plan((0.0, np.inf, 0.0))


def test_the_command_line_builds_and_plans(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    study = tmp_path / "study.toml"
    study.write_text(cli.configfile.dumps(cli.Config(swarm=hoprs.planning.POLISHED_SWARM)))
    lib = tmp_path / "lib.npz"
    code = cli.main(["library", "build", str(study), "--grid", "psi=-0.9:-0.6:4", "--out", str(lib), "--no-progress"])
    assert code == 0 and "Library(4 cells, 4 solved" in capsys.readouterr().out
    code = cli.main(["library", "plan", str(lib), "--target", "-0.7", "0.25", repr(np.pi / 12)])
    out = capsys.readouterr().out
    assert code == 0 and "warm-started from the library" in out and "final state   -0.7000000000" in out
    assert cli.main(["library", "build", str(study), "--grid", "phi=0:1:3", "--out", str(lib)]) == 2
    assert "expected AXIS=LOW:HIGH:COUNT" in capsys.readouterr().err


def test_the_library_does_not_depend_on_the_thread_count(
    library: hoprs.Library, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(hoprs.library.os, "cpu_count", lambda: 1)
    serial = hoprs.Library.build(None, GRID)
    assert np.array_equal(serial.params, library.params) and np.array_equal(serial.cold, library.cold)
