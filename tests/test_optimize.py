"""The swarm's result: zero input at the ends, reproducible, thread-count independent, convergent."""

import os
import subprocess
import sys

import numpy as np

import hoprs


def test_paper_run_has_zero_input_at_both_ends() -> None:
    res = hoprs.optimize(polish=False)
    assert res.params.shape == (8,) and res.q.shape == (201, 3) and res.u.shape == (201, 2)
    assert res.t[0] == 0.0 and res.t[-1] == 5.0
    assert np.all(np.abs(res.u[0]) < 1e-15) and np.all(np.abs(res.u[-1]) < 1e-15)
    assert res.evaluations == 15 * 501
    assert res.history.shape == (500,)
    assert np.all(np.diff(res.history) <= 0)
    assert res.history[-1] == res.cost


def test_default_run_has_zero_input_at_both_ends() -> None:
    res = hoprs.optimize()
    assert np.all(np.abs(res.u[0]) < 1e-15) and np.all(np.abs(res.u[-1]) < 1e-15)
    # Each swarm stops once its best has settled: the polish needs only the basin.
    assert 4 * 15 * 6 <= res.evaluations < 4 * 15 * 101 and res.history.shape == (100,)
    assert res.starts == 4 and res.swarm == hoprs.planning.POLISHED_SWARM


def test_same_seed_same_result_other_seed_other_result() -> None:
    a, b, c = hoprs.optimize(seed=5), hoprs.optimize(seed=5), hoprs.optimize(seed=6)
    assert np.array_equal(a.params, b.params) and np.array_equal(a.history, b.history)
    assert not np.array_equal(a.params, c.params)


def test_serial_and_parallel_evaluation_agree() -> None:
    swarm = hoprs.Swarm(particles=150, iterations=40)
    a = hoprs.optimize(swarm=swarm, seed=2, parallel=True)
    b = hoprs.optimize(swarm=swarm, seed=2, parallel=False)
    assert np.array_equal(a.params, b.params) and np.array_equal(a.history, b.history)


# 160 particles, so that each batch of evaluations is spread over the threads (hoprs keeps small batches on
# one thread, where handing them over costs more than it saves).
SCRIPT = (
    "import hoprs; r = hoprs.optimize(swarm=hoprs.Swarm(particles=160, iterations=30), seed=11); "
    "print(r.params.tobytes().hex(), r.history.tobytes().hex())"
)


def test_bit_identical_at_any_thread_count() -> None:
    outputs = []
    for threads in ("1", "2", "3"):
        env = {**os.environ, "RAYON_NUM_THREADS": threads}
        done = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, check=True)
        outputs.append(done.stdout)
    assert outputs[0] == outputs[1] == outputs[2]


def test_swarm_positions_stay_in_bounds() -> None:
    res = hoprs.optimize(swarm=hoprs.Swarm(bounds=(-0.1, 0.1), iterations=100), polish=False)
    assert np.all(np.abs(res.params) <= 0.1)
