"""``HOPRS_SIMD`` caps the build of the hot loops a process runs (``avx512``, ``avx2``, ``portable``): every build
does the same operations in the same order, so the plans are the same to the bit on every one (the paper's
robot, a robot as built on its multibody map, the quadruped free and with speed and acceleration bounds), and a
value that names no build is refused at import, naming the variable."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

import hoprs

pytest.importorskip("mujoco")

HERE = os.path.dirname(os.path.abspath(__file__))

#: Plans a few problems and prints the build, then each plan's energy and knot values, to the bit.
PLANS = """
import sys
sys.path.insert(0, {here!r})
import hoprs
from tree_cases import EXAMPLES, problem_of

built = hoprs.Robot.from_mjcf(EXAMPLES + "/heavy_thigh.xml")
problems = [
    hoprs.Problem(),
    hoprs.Problem(robot=built, target=(-0.6, 0.2, 0.2)),
    problem_of("quadruped"),
    problem_of("quadruped", speed={{"front_hip": 6.0}}, acceleration={{"rear_hip": 110.0}}),
]
print(hoprs._hoprs.simd_build())
for seed, problem in enumerate(problems):
    plan = hoprs.optimize(problem, seed=seed, parallel=False)
    print(plan.energy.hex(), plan.params.tobytes().hex())
"""


def run(code: str, simd: str | None) -> subprocess.CompletedProcess[str]:
    """``code`` run by this Python with ``HOPRS_SIMD`` set to ``simd`` (``None``: unset)."""
    env = {k: v for k, v in os.environ.items() if k != "HOPRS_SIMD"}
    if simd is not None:
        env["HOPRS_SIMD"] = simd
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)


def test_every_build_plans_the_same_bits() -> None:
    widest = run("import hoprs; print(hoprs._hoprs.simd_build())", None).stdout.strip()
    assert widest in ("avx512", "avx2", "portable")
    order = ["portable", "avx2", "avx512"]
    outputs = {}
    for simd in order:
        done = run(PLANS.format(here=HERE), simd)
        assert done.returncode == 0, done.stderr
        build, *plans = done.stdout.split("\n")
        # A cap wider than the processor's build runs the processor's.
        assert build == order[min(order.index(simd), order.index(widest))]
        outputs[simd] = [line for line in plans if line]
    assert len(outputs["portable"]) == 4
    assert outputs["portable"] == outputs["avx2"] == outputs["avx512"]


def test_a_simd_that_names_no_build_is_refused_at_import_naming_it() -> None:
    done = run("import hoprs", "sse4")
    assert done.returncode != 0
    assert 'ValueError: HOPRS_SIMD must be "avx512", "avx2", "portable" or unset, got "sse4"' in done.stderr
    assert run("import hoprs; print(hoprs._hoprs.simd_build())", "AVX2 ").stdout.strip() in ("avx2", "portable")


def test_this_process_runs_a_build_within_its_cap() -> None:
    cap = os.environ.get("HOPRS_SIMD", "").strip().lower() or "avx512"
    order = ["portable", "avx2", "avx512"]
    assert order.index(hoprs._hoprs.simd_build()) <= order.index(cap)
