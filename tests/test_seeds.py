"""One verdict and one optimum on every seed where the limits shape the answer (issue: the same target refused
on some seeds and planned on others, or planned in a dearer basin)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import hoprs

TIGHT = hoprs.Limits(leg=(0, 0.5), hip=(-1, 1), speed=(1.0, 0.4), acceleration=(2.0, 1.0))

CASES = {
    # Refused as out of reach on 5 of 16 seeds, and planned 9% dearer on 4, before the escalation.
    "four limits": hoprs.Problem(
        robot=hoprs.Robot(limits=TIGHT),
        target=(-0.5779173353842149, 0.28796092457181954, -0.0261852790852119),
    ),
    # Planned 3.4% dearer on 6 of 12 seeds: the polish from the best basin's coarse optimum failed there.
    "stroke": hoprs.Problem(target=(0.0, 0.0, 0.5)),
    # 10 of 16 seeds 2.8% dearer: a swarm within the stroke reaches the best basin about once in fifty,
    # the limited polish from the optimum without the stroke does.
    "stroke, a basin the swarms rarely reach": hoprs.Problem(
        target=(-0.9522223720423766, 0.029503418588288966, 0.46446134016035734)
    ),
    # Seed 11 1.0% dearer: its 17 polishes all led to the basin where the leg reaches the stroke earlier
    # (3.2 s against 3.6 s); the limited polish from the free optimum with the leg's control reversed in time
    # reaches the best.
    "stroke, the leg out late": hoprs.Problem(target=(-0.43918248402792015, 0.21833593849423577, 0.48073719980123863)),
}


@pytest.mark.parametrize("name", CASES)
def test_every_seed_plans_the_same_optimum(name: str) -> None:
    problem = CASES[name]
    results = [hoprs.optimize(problem, seed=seed) for seed in range(16)]
    energies = np.array([r.energy for r in results])
    assert all(r.polish_converged for r in results)
    assert energies.max() - energies.min() <= 1e-6 * energies.min(), energies
    for r in results:
        assert r.final_error < 1e-10
        assert all(report.lowest >= report.low - 1e-12 and report.highest <= report.high + 1e-12 for report in r.limits)


def test_the_optimum_is_a_local_minimum_no_perturbed_polish_beats() -> None:
    """Warm starts from around the plan converge to no lower energy within the limits."""
    problem = CASES["stroke"]
    best = hoprs.optimize(problem, seed=0)
    rng = np.random.default_rng(0)
    for _ in range(10):
        start = best.params + 1e-3 * rng.standard_normal(best.params.shape)
        warm = hoprs.optimize(problem, initial=start)
        assert warm.energy >= best.energy * (1 - 1e-9)


def test_no_seed_ends_above_the_polish_from_the_optimum_without_the_limits() -> None:
    """The continuation a user would try by hand, a warm start from the free optimum, finds no cheaper motion."""
    problem = CASES["stroke, a basin the swarms rarely reach"]
    free = hoprs.optimize(dataclasses.replace(problem, robot=hoprs.Robot(limits=hoprs.Limits.none())))
    warm = hoprs.optimize(problem, initial=free.params)
    assert warm.warm_start == "polished"
    for seed in range(4):
        assert hoprs.optimize(problem, seed=seed).energy <= warm.energy * (1 + 1e-9)


def test_the_free_optimum_with_the_leg_reversed_in_time_reaches_the_other_basin() -> None:
    """u2(t) -> u2(T - t) keeps l(T) and the hip's motion; on this target its polish lands in the best basin,
    the free optimum's in a dearer one, and no seed plans above it."""
    problem = CASES["stroke, the leg out late"]
    free = hoprs.optimize(dataclasses.replace(problem, robot=hoprs.Robot(limits=hoprs.Limits.none())))
    n = free.params.size // 2
    reversed_leg = np.concatenate([free.params[:n], free.params[n:][::-1]])
    ends = hoprs.simulate(problem, free.params).q[-1], hoprs.simulate(problem, reversed_leg).q[-1]
    np.testing.assert_allclose(ends[0][:2], ends[1][:2], atol=1e-12)
    as_free = hoprs.optimize(problem, initial=free.params)
    as_reversed = hoprs.optimize(problem, initial=reversed_leg)
    assert as_free.warm_start == as_reversed.warm_start == "polished"
    assert as_reversed.energy < as_free.energy * (1 - 1e-3)
    assert hoprs.optimize(problem, seed=11).energy <= as_reversed.energy * (1 + 1e-9)
