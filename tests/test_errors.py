"""Bad input raises ValueError or TypeError naming the field, before any work starts."""

import math

import numpy as np
import pytest

import hoprs

BAD = [
    (lambda: hoprs.Robot(body_inertia=0.0), ValueError, "Robot.body_inertia"),
    (lambda: hoprs.Robot(leg_mass=-1.0), ValueError, "Robot.leg_mass"),
    (lambda: hoprs.Robot(upper_leg=math.nan), ValueError, "Robot.upper_leg"),
    (lambda: hoprs.Robot(momentum=math.inf), ValueError, "Robot.momentum"),
    (lambda: hoprs.Robot(limits=hoprs.Limits(leg=(0.5, 0.0))), ValueError, "Robot.limits.leg"),
    (lambda: hoprs.Robot(leg_mass="10"), TypeError, "Robot.leg_mass"),
    (lambda: hoprs.Problem(robot="robot"), TypeError, "Problem.robot"),
    (lambda: hoprs.Problem(duration=-5.0), ValueError, "Problem.duration"),
    (lambda: hoprs.Problem(duration=math.inf), ValueError, "Problem.duration"),
    (lambda: hoprs.Problem(intervals=1), ValueError, "Problem.intervals"),
    (lambda: hoprs.Problem(intervals=2.5), TypeError, "Problem.intervals"),
    (lambda: hoprs.Problem(intervals=True), TypeError, "Problem.intervals"),
    (lambda: hoprs.Problem(target=(0.0, 1.0)), ValueError, "Problem.target"),
    (lambda: hoprs.Problem(target=(0.0, math.nan, 1.0)), ValueError, "Problem.target[1]"),
    (lambda: hoprs.Problem(start="abc"), TypeError, "Problem.start"),
    (lambda: hoprs.Problem(penalty=0.0), ValueError, "Problem.penalty"),
    (lambda: hoprs.Problem(rk4_steps=3), ValueError, "Problem.rk4_steps"),
    (lambda: hoprs.Problem(rk4_tolerance=0.0), ValueError, "Problem.rk4_tolerance"),
    (lambda: hoprs.Problem(rk4_steps=100, rk4_tolerance=1e-8), ValueError, "Problem.rk4_tolerance"),
    (lambda: hoprs.Swarm(particles=0), ValueError, "Swarm.particles"),
    (lambda: hoprs.Swarm(iterations=-3), ValueError, "Swarm.iterations"),
    (lambda: hoprs.Swarm(c1=math.nan), ValueError, "Swarm.c1"),
    (lambda: hoprs.Swarm(inertia=(0.9,)), ValueError, "Swarm.inertia"),
    (lambda: hoprs.Swarm(inertia=(0.9, -0.1)), ValueError, "Swarm.inertia[1]"),
    (lambda: hoprs.Swarm(bounds=(1.0, -1.0)), ValueError, "Swarm.bounds"),
    (lambda: hoprs.Swarm(max_velocity=0.0), ValueError, "Swarm.max_velocity"),
    (lambda: hoprs.optimize(seed=-1), ValueError, "seed"),
    (lambda: hoprs.optimize(seed=1.5), TypeError, "seed"),
    (lambda: hoprs.optimize(problem=hoprs.Swarm()), TypeError, "problem"),
    (lambda: hoprs.optimize(samples=1), ValueError, "samples"),
    (lambda: hoprs.optimize(callback=3), TypeError, "callback"),
    (lambda: hoprs.simulate(hoprs.Problem(), np.zeros(7)), ValueError, "params"),
    (lambda: hoprs.simulate(hoprs.Problem(), np.full(8, np.nan)), ValueError, "params[0]"),
    (lambda: hoprs.simulate(hoprs.Problem(), np.zeros((2, 4))), ValueError, "params"),
    (lambda: hoprs.simulate(hoprs.Problem(), ["a"] * 8), TypeError, "params"),
]


@pytest.mark.parametrize(("call", "kind", "field"), BAD, ids=[f"{i}-{b[2]}" for i, b in enumerate(BAD)])
def test_bad_input_names_the_field(call, kind, field) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(kind) as raised:
        call()
    assert field in str(raised.value)


def test_rk4_steps_and_tolerance_each_accepted_alone() -> None:
    assert hoprs.Problem(rk4_steps=400).rk4_steps == 400
    assert hoprs.Problem(rk4_tolerance=1e-9).rk4_tolerance == 1e-9


def test_settings_are_frozen() -> None:
    with pytest.raises(AttributeError):
        hoprs.Problem().duration = 1.0  # type: ignore[misc]
    res = hoprs.optimize(swarm=hoprs.Swarm(iterations=5))
    with pytest.raises(ValueError):
        res.params[0] = 1.0


COMBINATIONS = [
    (lambda: hoprs.optimize(hoprs.Problem(intervals=2)), ValueError, "Problem.intervals"),
    (
        lambda: hoprs.optimize(hoprs.Problem(intervals=2), method="bfgs", subspace=False),
        ValueError,
        "Problem.intervals",
    ),
    (lambda: hoprs.optimize(swarm=hoprs.Swarm(particles=10**6), starts=1024), ValueError, "Swarm.particles"),
    (lambda: hoprs.optimize(search_steps=10**7), ValueError, "search_steps"),
    (lambda: hoprs.optimize(search_steps=0), ValueError, "search_steps"),
    (lambda: hoprs.optimize(starts=0), ValueError, "starts"),
    (lambda: hoprs.optimize(parallel="no"), TypeError, "parallel"),
    (lambda: hoprs.optimize(method="ga", swarm=hoprs.Swarm(particles=10**5, iterations=10**8)), ValueError, "Swarm"),
    (lambda: hoprs.Problem(duration=1e300), ValueError, "Problem.duration"),
    (lambda: hoprs.Problem(target=(0.0, 0.0, 1e308)), ValueError, "Problem.target[2]"),
    (lambda: hoprs.Problem(intervals=2**70), ValueError, "Problem.intervals"),
    (lambda: hoprs.Problem(basis="fourier", harmonics=10**5), ValueError, "Problem.harmonics"),
]


@pytest.mark.parametrize(
    ("call", "kind", "field"), COMBINATIONS, ids=[f"{i}-{c[2]}" for i, c in enumerate(COMBINATIONS)]
)
def test_settings_that_clash_are_refused_by_name(call, kind, field) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(kind) as raised:
        call()
    assert field in str(raised.value)


def test_many_intervals_get_enough_default_steps() -> None:
    problem = hoprs.Problem(intervals=300)
    traj = hoprs.simulate(problem, np.zeros(problem.dimension))
    assert np.all(traj.q == 0.0)


def test_a_callback_that_stops_one_of_several_searches_stops_them_all() -> None:
    calls = []

    def stop_at_the_second_call(iteration: int, cost: float) -> bool:
        calls.append(iteration)
        return len(calls) < 2

    for method in ("ga", "pso", "bfgs"):
        calls.clear()
        res = hoprs.optimize(method=method, starts=3, callback=stop_at_the_second_call, callback_every=1)
        # Stopped, never called again, and the polish still ran on what was found.
        assert res.stopped and calls == [1, 2] and res.polish_converged


@pytest.mark.parametrize("worker", [False, True])
def test_a_panic_in_the_core_is_a_runtime_error_and_the_interpreter_goes_on(worker: bool) -> None:
    from hoprs import _hoprs

    with pytest.raises(RuntimeError, match=r"internal error in hoprs: triggered .*for tests; please report it"):
        _hoprs.trigger_internal_error(worker=worker)
    # Caught as an Exception (pyo3's PanicException is a BaseException), and the interpreter is usable.
    try:
        _hoprs.trigger_internal_error(worker=worker)
    except Exception as e:
        assert type(e) is RuntimeError
    assert hoprs.optimize().ok


def test_numbers_in_messages_read_well() -> None:
    with pytest.raises(ValueError, match=r"Problem\.duration must be in \[1e-6, 1e6\] s, got 1e-300$"):
        hoprs.Problem(duration=1e-300)
    with pytest.raises(ValueError, match=r"Robot\.limits\.leg must be .*, got \(1e-300, -1e300\)$"):
        hoprs.Robot(limits=hoprs.Limits(leg=(1e-300, -1e300)))
