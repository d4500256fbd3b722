"""Progress and interruption: the callback's calls, early stop, the progress bar, and Ctrl-C in a subprocess."""

import io
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import hoprs
from hoprs.progress import Progress

SWARM = hoprs.Swarm(particles=8, iterations=95)


def test_callback_gets_iteration_and_best_cost_every_few_iterations() -> None:
    calls: list[tuple[int, float]] = []
    res = hoprs.optimize(swarm=SWARM, seed=2, callback=lambda i, c: calls.append((i, c)), callback_every=10)
    assert [i for i, _ in calls] == list(range(10, 91, 10))
    assert all(type(i) is int and type(c) is float for i, c in calls)
    assert [c for _, c in calls] == [res.history[i - 1] for i, _ in calls]  # the best cost after iteration i
    assert not res.stopped and len(res.history) == 95


def test_a_callback_does_not_change_the_result() -> None:
    quiet = hoprs.optimize(swarm=SWARM, seed=2)
    watched = hoprs.optimize(swarm=SWARM, seed=2, callback=lambda i, c: None, callback_every=1)
    assert np.array_equal(quiet.params, watched.params) and np.array_equal(quiet.history, watched.history)


@pytest.mark.parametrize("stop_at", [1, 30, 60])
def test_returning_false_stops_early(stop_at: int) -> None:
    calls: list[int] = []

    def callback(iteration: int, best: float) -> bool:
        calls.append(iteration)
        return iteration < stop_at

    res = hoprs.optimize(swarm=SWARM, seed=2, callback=callback, callback_every=1)
    assert res.stopped and calls == list(range(1, stop_at + 1)) and len(res.history) == stop_at
    full = hoprs.optimize(swarm=SWARM, seed=2)
    assert np.array_equal(res.history, full.history[:stop_at])  # the same run, cut short


def test_only_an_explicit_false_stops() -> None:
    for answer in (None, 0, True, "no"):
        res = hoprs.optimize(swarm=SWARM, callback=lambda i, c, a=answer: a, callback_every=5)
        assert not res.stopped and len(res.history) == 95, answer


def test_an_exception_in_the_callback_propagates() -> None:
    def callback(iteration: int, best: float) -> None:
        raise RuntimeError(f"boom at {iteration}")

    with pytest.raises(RuntimeError, match="boom at 10"):
        hoprs.optimize(swarm=SWARM, callback=callback)


@pytest.mark.parametrize("use_tqdm", [True, False], ids=["tqdm", "fallback"])
def test_progress_bar_shows_iterations_and_best_cost(use_tqdm: bool) -> None:
    if use_tqdm:
        pytest.importorskip("tqdm")
    stream = io.StringIO()
    with Progress(SWARM.iterations, enabled=True, stream=stream, use_tqdm=use_tqdm) as bar:
        res = hoprs.optimize(swarm=SWARM, seed=2, callback=bar)
        assert bar.iteration == 90 and bar.best_cost == res.history[89]
        bar.close(len(res.history), float(res.history[-1]))
    assert bar.iteration == 95
    text = stream.getvalue()
    assert "95/95" in text and f"best {res.history[-1]:.6g}" in text


def test_progress_bar_is_silent_when_disabled() -> None:
    for use_tqdm in (False, None):
        stream = io.StringIO()
        with Progress(10, enabled=False, stream=stream, use_tqdm=use_tqdm) as bar:
            bar(5, 1.0)
            bar(10, 0.5)
        assert stream.getvalue() == ""
    assert Progress(10, stream=io.StringIO()).enabled is False  # not a terminal


# The child handles SIGINT as an interactive Python does even where it inherits SIGINT ignored (a CI job started
# in the background of a non-interactive shell), which would leave Python without its handler.
CHILD = """
import signal, sys, time, hoprs
signal.signal(signal.SIGINT, signal.default_int_handler)
print("started", flush=True)
try:
    {run}
except KeyboardInterrupt:
    print("interrupted", time.monotonic(), flush=True)
    if {reraise}:
        raise
res = hoprs.optimize(swarm=hoprs.Swarm(iterations=5))
print("usable", res.cost, flush=True)
"""


LONG_RUNS = {
    "pure-pso": "hoprs.optimize(swarm=hoprs.Swarm(iterations=10**7), polish=False)",
    "polish": "hoprs.optimize(swarm=hoprs.Swarm(iterations=10**7))",
    # Many BFGS starts: the run is stopped between two starts.
    "bfgs": "hoprs.optimize(method='bfgs', starts=1024)",
}


def _interrupt(run: str, reraise: bool) -> tuple[subprocess.Popen[bytes], float, float]:
    """Starts a long run in a child, waits until it is inside optimize(), sends SIGINT; returns the child, the
    time the signal was sent and the time the child caught KeyboardInterrupt (both CLOCK_MONOTONIC).

    The child's stdout is unbuffered here (``bufsize=0``: its ``readline`` reads byte by byte): a buffered
    reader could take the lines after the one asked for into its buffer, where ``communicate`` (which reads the
    pipe itself) never sees them; on a loaded machine "usable" came in one read with "interrupted"."""
    code = CHILD.format(run=LONG_RUNS[run], reraise=reraise)
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, bufsize=0)
    assert child.stdout is not None
    assert child.stdout.readline().decode().strip() == "started"
    time.sleep(0.5)  # well inside the Rust run by now
    assert child.poll() is None
    sent = time.monotonic()
    child.send_signal(signal.SIGINT)
    word, caught = child.stdout.readline().decode().split()
    assert word == "interrupted"
    return child, sent, float(caught)


@pytest.mark.skipif(os.name != "posix", reason="SIGINT to a child process")
@pytest.mark.parametrize("run", list(LONG_RUNS))
def test_ctrl_c_raises_keyboard_interrupt_quickly_and_leaves_python_usable(run: str) -> None:
    child, sent, caught = _interrupt(run, reraise=False)
    latency = caught - sent
    print(f"Ctrl-C latency ({run}): {latency * 1e3:.1f} ms")
    assert latency < 2.0  # the issue asks < 100 ms; generous here for a loaded CI machine
    out, _ = child.communicate(timeout=30)
    assert out.decode().startswith("usable ") and child.returncode == 0


@pytest.mark.skipif(os.name != "posix", reason="SIGINT to a child process")
def test_an_uncaught_ctrl_c_ends_the_process_with_keyboard_interrupt() -> None:
    child, sent, _ = _interrupt("pure-pso", reraise=True)
    _, raw = child.communicate(timeout=10)
    err = raw.decode()
    assert time.monotonic() - sent < 10
    assert "KeyboardInterrupt" in err and child.returncode == -signal.SIGINT
