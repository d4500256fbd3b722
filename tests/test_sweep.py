"""Design studies on Dask: robot variants x targets as tasks on a LocalCluster, equal to the local batches."""

import json
import subprocess
import sys
from pathlib import Path

import distributed  # the test extra installs the dask extra: these tests must run, not skip
import numpy as np
import pandas
import pytest

import hoprs
from hoprs import sweeps

RNG = np.random.default_rng(8)
TARGETS = np.column_stack([RNG.uniform(-1, 1, 10), RNG.uniform(0, 0.45, 10), RNG.uniform(-0.5, 0.5, 10)])
ROBOTS = [
    hoprs.Robot(),
    hoprs.Robot(leg_mass=8.0, body_inertia=14.0),
    hoprs.Robot(body_mass=20.0, hip=(0.05, 0.02), thigh_mass=2.0, thigh_inertia=0.03, thigh_com=(0.2, 0.0)),
]
SWARM = hoprs.Swarm(iterations=30)


@pytest.fixture(scope="module")
def client():  # type: ignore[no-untyped-def]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        with distributed.Client(cluster) as c:
            yield c


def test_a_sweep_on_two_workers_equals_the_local_batches(client, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    table = hoprs.sweep(
        None, TARGETS, robots=ROBOTS, swarm=SWARM, chunk=3, scheduler=client, seed=4, out=tmp_path / "s.parquet"
    )
    assert len(table) == 30 and table["variant"].tolist() == [0] * 10 + [1] * 10 + [2] * 10
    for v, robot in enumerate(ROBOTS):
        local = hoprs.plan_many(hoprs.Problem(robot=robot), TARGETS, swarm=SWARM, seed=4)
        mine = table[table["variant"] == v].sort_values("row")
        assert mine["row"].tolist() == list(range(10)) and (mine["leg_mass"] == robot.leg_mass).all()
        assert (mine["body_mass"] == (np.inf if robot.body_mass is None else robot.body_mass)).all()
        assert (mine["hip_across"] == robot.hip[1]).all()
        lam = mine[[f"lambda_{j}" for j in range(8)]].to_numpy()
        assert np.array_equal(lam, local.params) and np.array_equal(mine["energy"].to_numpy(), local.energy)
        assert mine["ok"].tolist() == local.ok.tolist()
    again = pandas.read_parquet(tmp_path / "s.parquet")
    pandas.testing.assert_frame_equal(again, table)


def test_the_default_cluster_runs_from_a_script_without_a_main_guard(tmp_path: Path) -> None:
    script = tmp_path / "study.py"
    script.write_text(
        "import json, numpy as np, hoprs\n"
        f"targets = np.array({TARGETS[:4].tolist()!r})\n"
        "table = hoprs.sweep(None, targets, swarm=hoprs.Swarm(iterations=30), chunk=2, seed=4)\n"
        "print(json.dumps(table.sort_values('row')['energy'].tolist()))\n",
        encoding="utf-8",
    )
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    local = hoprs.plan_many(None, TARGETS[:4], swarm=SWARM, seed=4)
    assert json.loads(done.stdout.splitlines()[-1]) == local.energy.tolist()


def test_bad_studies_are_refused_before_any_task(client) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match=r"targets must have shape \(K, 3\)"):
        hoprs.sweep(None, np.zeros((2, 2)), scheduler=client)
    with pytest.raises(TypeError, match=r"robots must be a non-empty sequence of hoprs\.Robot"):
        hoprs.sweep(None, TARGETS, robots=[], scheduler=client)
    with pytest.raises(TypeError, match="sweep does not take first_index"):
        hoprs.sweep(None, TARGETS, scheduler=client, first_index=3)


def test_without_the_extra_the_message_says_what_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    real = sweeps.importlib.import_module

    def missing(name: str) -> object:
        if name.startswith("dask"):
            raise ModuleNotFoundError(name)
        return real(name)

    monkeypatch.setattr(sweeps.importlib, "import_module", missing)
    with pytest.raises(ImportError, match=r"hoprs.sweep needs dask: pip install 'hoprs\[dask\]'"):
        hoprs.sweep(None, TARGETS)
