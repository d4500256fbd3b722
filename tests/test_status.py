"""One status for a plan: good plans are converged, failed ones say why, strict runs raise, the command line
exits 1 on a plan that is not good."""

import subprocess
import sys
from pathlib import Path

import pytest

import hoprs
from hoprs import configfile


def test_a_good_plan_is_converged() -> None:
    res = hoprs.optimize()
    assert res.status is hoprs.Status.CONVERGED and res.ok and res.problems == []
    assert res.summary().splitlines()[0] == "status        converged: polished to the exact optimum, every limit held"


def test_the_papers_pure_pso_is_not_good_and_says_which_bound_it_breaks() -> None:
    res = hoprs.optimize(polish=False)
    assert res.status is hoprs.Status.NOT_CONVERGED and not res.ok
    assert res.problems == ["leg is above its high bound by 0.126 m"]


def test_a_motion_below_the_low_bound_names_the_low_bound() -> None:
    # The old report said "max 0.1979 m of stroke 0.5 m (OUTSIDE the stroke)" for a leg gone below zero.
    res = hoprs.optimize(hoprs.Problem(target=(-0.3, 0.05, -0.05)), polish=False, seed=0)
    (leg,) = res.limits
    assert leg.broken == "low" and leg.highest < 0.5
    assert f"leg is below its low bound by {-leg.lowest:.3g} m" in res.problems


def test_a_callback_that_stops_the_swarms_gives_stopped_early() -> None:
    res = hoprs.optimize(polish=False, callback=lambda it, cost: it < 20, callback_every=10)
    assert res.stopped and res.status is hoprs.Status.STOPPED and not res.ok
    assert res.status_line.startswith("stopped early by a callback: the target is missed by")


def test_strict_raises_the_failed_plan() -> None:
    with pytest.raises(hoprs.PlanningError, match="the plan is not good: not converged: leg is above") as info:
        hoprs.optimize(polish=False, strict=True)
    assert info.value.result.energy > 0.3 and not info.value.result.ok
    assert hoprs.optimize(strict=True).ok
    with pytest.raises(TypeError, match="strict must be a bool"):
        hoprs.optimize(strict="yes")  # type: ignore[arg-type]


def test_a_far_target_is_undecided_not_refused_and_the_command_line_exits_1(tmp_path: Path) -> None:
    # With the stroke alone the hip swings without bound and loops of any size turn the body: theta(T) has no
    # extreme within the limits, so no search can prove 1e6 rad out of reach, and none is claimed.
    far = hoprs.Problem(target=(1e6, 0.2, 1e6))
    with pytest.raises(hoprs.UndecidedError, match="reaches theta target 1000000 rad, and the search cannot refuse"):
        hoprs.optimize(far)
    study = tmp_path / "far.toml"
    study.write_text(configfile.dumps(configfile.Config(far, hoprs.planning.POLISHED_SWARM)))
    done = subprocess.run([sys.executable, "-m", "hoprs", "run", str(study)], capture_output=True, text=True)
    assert done.returncode == 1 and done.stderr.count("\n") == 1 and "cannot refuse it" in done.stderr


def test_the_command_line_exits_0_only_for_a_good_plan() -> None:
    good = subprocess.run([sys.executable, "-m", "hoprs", "paper"], capture_output=True, text=True)
    assert good.returncode == 0 and good.stdout.splitlines()[1].startswith("status        converged")
    pure = subprocess.run([sys.executable, "-m", "hoprs", "paper", "--pure"], capture_output=True, text=True)
    assert pure.returncode == 1
    assert pure.stderr == "hoprs: plan failed: not converged: leg is above its high bound by 0.126 m\n"
