"""Load and concurrency: optimize from 8 Python threads at once gives the serial results."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np

import hoprs

TARGETS = [(-0.5, 0.1, 0.2), (0.3, 0.2, -0.1), (-0.785, 0.25, 0.26), (0.1, 0.05, 0.3)] * 2


def plan(target: tuple[float, float, float]) -> hoprs.Result:
    return hoprs.optimize(hoprs.Problem(target=target), seed=3)


def test_eight_threads_at_once_give_the_serial_results() -> None:
    serial = [plan(t) for t in TARGETS]
    with ThreadPoolExecutor(max_workers=8) as pool:
        concurrent = list(pool.map(plan, TARGETS))
    for a, b in zip(serial, concurrent, strict=True):
        assert np.array_equal(a.params, b.params) and a.energy == b.energy and b.ok
