"""Result.save / Result.load: an exact round trip over every field, whatever fields the class has."""

import dataclasses
import json
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import hoprs
from hoprs import storage


def assert_identical(a: object, b: object) -> None:
    assert type(a) is type(b)
    for f in dataclasses.fields(a):  # type: ignore[arg-type]
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.shape == y.shape, f.name
            assert x.tobytes() == y.tobytes(), f.name  # bit for bit, NaN included
            assert not y.flags.writeable, f.name
        elif isinstance(x, float) and np.isnan(x):
            assert np.isnan(y), f.name
        else:
            assert x == y and type(x) is type(y), f.name


@pytest.fixture(scope="module")
def result() -> hoprs.Result:
    problem = hoprs.Problem(target=(-0.5, 0.1, 0.2), robot=hoprs.Robot(momentum=0.1), rk4_steps=120)
    return hoprs.optimize(problem, hoprs.Swarm(particles=8, iterations=40), seed=3)


def test_round_trip_is_exact(tmp_path: Path, result: hoprs.Result) -> None:
    path = result.save(tmp_path / "r.npz")
    assert path == tmp_path / "r.npz" and path.stat().st_size > 1000
    assert_identical(result, hoprs.Result.load(path))
    assert [p.name for p in tmp_path.iterdir()] == ["r.npz"]  # no temporary left behind


def test_the_exact_path_is_used(tmp_path: Path, result: hoprs.Result) -> None:
    result.save(tmp_path / "run.result")
    assert (tmp_path / "run.result").exists() and not (tmp_path / "run.result.npz").exists()
    assert_identical(result, hoprs.Result.load(tmp_path / "run.result"))


def test_a_trajectory_round_trips(tmp_path: Path) -> None:
    traj = hoprs.simulate(hoprs.Problem(), np.linspace(-0.3, 0.3, 8))
    assert_identical(traj, hoprs.Trajectory.load(traj.save(tmp_path / "t.npz")))
    with pytest.raises(ValueError, match="holds a Trajectory, not a Result"):
        hoprs.Result.load(tmp_path / "t.npz")


@dataclasses.dataclass(frozen=True, eq=False)
class Extended(hoprs.Result):
    """A result with fields of every kind a later version may add."""

    method: str = "pso"
    note: str | None = None
    polished: bool = False
    iterations_spent: int = 0
    residual: float = float("nan")
    limits: tuple[float, float] = (0.0, 1.0)
    multipliers: np.ndarray = dataclasses.field(default_factory=lambda: np.full(3, np.nan))
    reference: hoprs.Problem = dataclasses.field(default_factory=hoprs.Problem)


def test_new_fields_round_trip_without_code_changes(tmp_path: Path, result: hoprs.Result) -> None:
    multipliers = np.array([1.5, -2.25, np.nan])
    multipliers.setflags(write=False)
    fields = {f.name: getattr(result, f.name) for f in dataclasses.fields(result)}
    fields.update(
        method="bfgs",
        note=None,
        polished=True,
        iterations_spent=2**63,
        residual=1e-300,
        limits=(-0.25, 0.5),
        multipliers=multipliers,
        reference=hoprs.Problem(intervals=9, robot=hoprs.Robot(limits=hoprs.Limits(leg=(0.0, 0.75)))),
    )
    extended = Extended(**fields)
    assert_identical(extended, storage.read(storage.write(extended, tmp_path / "e.npz"), Extended))


def _rewrite_meta(path: Path, change: Callable[[dict[str, Any]], None]) -> None:
    with np.load(path) as archive:
        entries = {name: archive[name] for name in archive.files}
    meta = json.loads(str(entries["__hoprs__"][()]))
    change(meta)
    entries["__hoprs__"] = np.array(json.dumps(meta))
    np.savez(path, **entries)


def test_foreign_and_newer_files_are_refused(tmp_path: Path, result: hoprs.Result) -> None:
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a hoprs result"):
        hoprs.Result.load(tmp_path / "junk.npz")
    np.savez(tmp_path / "plain.npz", a=np.zeros(3))
    with pytest.raises(ValueError, match="not a hoprs result"):
        hoprs.Result.load(tmp_path / "plain.npz")
    path = result.save(tmp_path / "newer.npz")
    _rewrite_meta(path, lambda meta: meta.update(format_version=storage.FORMAT_VERSION + 1))
    with pytest.raises(ValueError, match="format 2"):
        hoprs.Result.load(path)
    path = result.save(tmp_path / "extra.npz")
    _rewrite_meta(path, lambda meta: meta["fields"].update(future_field=1.0))
    with pytest.raises(ValueError, match="future_field"):
        hoprs.Result.load(path)
    with pytest.raises(FileNotFoundError):
        hoprs.Result.load(tmp_path / "missing.npz")


def test_an_archive_of_an_unreadable_zip_version_is_refused(tmp_path: Path, result: hoprs.Result) -> None:
    # One flipped byte of a central directory entry's "version needed to extract" makes zipfile raise
    # NotImplementedError (found by the property test of damaged files).
    path = result.save(tmp_path / "version.npz")
    data = bytearray(path.read_bytes())
    entry = data.index(b"PK\x01\x02")
    data[entry + 6] = 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError, match=r"not a hoprs result .*zip file version"):
        hoprs.Result.load(path)


def test_the_file_is_numpy_without_pickle(tmp_path: Path, result: hoprs.Result) -> None:
    path = result.save(tmp_path / "r.npz")
    with zipfile.ZipFile(path) as archive:
        names = set(archive.namelist())
    assert "__hoprs__.npy" in names and "params.npy" in names and "history.npy" in names
    with np.load(path, allow_pickle=False) as archive:
        meta = json.loads(str(archive["__hoprs__"][()]))
        assert np.array_equal(archive["params"], result.params)
    assert meta["format"] == "hoprs-result" and meta["hoprs_version"] == hoprs.__version__
    assert meta["fields"]["problem"]["dataclass"] == "Problem"
