"""Property tests of the public API with hypothesis, a bounded number of examples each (HOPRS_EXAMPLES
raises it for a long run): any settings in the documented ranges plan or are refused by name, any TOML text
loads or is refused in one line, and results round-trip through their files, which refuse damage."""

import math
import os
import zipfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import hoprs
from hoprs import configfile

EXAMPLES = int(os.environ.get("HOPRS_EXAMPLES", "0"))


def examples(n: int) -> settings:
    return settings(
        max_examples=EXAMPLES or n, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
    )


finite = st.floats(allow_nan=False, allow_infinity=False)
limits = st.builds(
    hoprs.Limits,
    leg=st.none() | st.tuples(st.floats(-0.2, 0.1), st.floats(0.3, 1.5)),
    hip=st.none() | st.tuples(st.floats(-3.0, -0.1), st.floats(0.1, 3.0)),
    speed=st.none() | st.tuples(st.floats(0.05, 3.0), st.floats(0.05, 3.0)),
    acceleration=st.none() | st.tuples(st.floats(0.05, 3.0), st.floats(0.05, 3.0)),
)
robots = st.builds(
    hoprs.Robot,
    body_inertia=st.floats(0.5, 50.0),
    leg_mass=st.floats(0.5, 30.0),
    upper_leg=st.floats(0.1, 2.0),
    momentum=st.floats(-2.0, 2.0),
    limits=limits,
)


@st.composite
def problems(draw: st.DrawFn) -> hoprs.Problem | ValueError:
    """A problem of the documented ranges, or the ValueError its construction raised (a target outside the
    drawn limits, say): both are outcomes the public API promises."""
    try:
        return hoprs.Problem(
            robot=draw(robots),
            duration=draw(st.floats(0.5, 10.0)),
            intervals=draw(st.integers(3, 8)),
            target=draw(st.tuples(st.floats(-1.5, 1.5), st.floats(-0.1, 0.6), st.floats(-1.0, 1.0))),
            rk4_steps=draw(st.none() | st.integers(40, 400)),
        )
    except ValueError as e:
        assert str(e).startswith(("Problem.target", "Problem.start", "Problem.rk4_steps")), e
        return e


swarms = st.builds(hoprs.Swarm, particles=st.integers(2, 20), iterations=st.integers(1, 30))
EXPECTED = (ValueError, TypeError)  # hoprs.InfeasibleError is a ValueError


@examples(30)
@given(problem=st.just(None) | problems(), swarm=swarms, seed=st.integers(0, 2**64 - 1), polish=st.booleans())
def test_any_settings_plan_with_a_true_status_or_are_refused(
    problem: hoprs.Problem | ValueError | None, swarm: hoprs.Swarm, seed: int, polish: bool
) -> None:
    if isinstance(problem, ValueError):
        return
    try:
        res = hoprs.optimize(problem, swarm, seed=seed, polish=polish)
    except EXPECTED:
        return
    except hoprs.UndecidedError as e:
        # No motion found, and the reach of theta(T) found does not prove there is none: said, not refused.
        assert "the search cannot refuse it" in str(e)
        return
    assert np.all(np.isfinite(res.params)) and math.isfinite(res.energy) and math.isfinite(res.cost)
    assert res.ok == (res.status is hoprs.Status.CONVERGED) and (res.ok == (not res.problems))
    if res.ok:
        assert res.within_limits and res.final_error <= (1e-9 if polish else 1e-3)


@examples(30)
@given(
    body=st.one_of(finite, st.text(max_size=5), st.integers(), st.booleans()),
    duration=st.one_of(finite, st.integers(-3, 3)),
    intervals=st.one_of(st.integers(-5, 2000), finite),
    leg=st.one_of(st.none(), st.tuples(finite, finite), st.just("x")),
)
def test_any_robot_or_problem_is_built_or_refused_by_name(
    body: object, duration: object, intervals: object, leg: object
) -> None:
    try:
        hoprs.Problem(
            robot=hoprs.Robot(body_inertia=body, limits=hoprs.Limits(leg=leg)),  # type: ignore[arg-type]
            duration=duration,  # type: ignore[arg-type]
            intervals=intervals,  # type: ignore[arg-type]
        )
    except EXPECTED as e:
        assert any(name in str(e) for name in ("Robot.", "Problem.")), e


toml_values = st.recursive(
    st.one_of(st.booleans(), st.integers(-10, 10**6), finite.map(repr), st.text(max_size=6).map(repr)),
    lambda inner: st.lists(inner, max_size=4).map(lambda xs: "[" + ", ".join(map(str, xs)) + "]"),
    max_leaves=6,
).map(lambda v: str(v).lower() if isinstance(v, bool) else str(v))
keys = st.sampled_from(
    ["leg", "hip", "speed", "body_inertia", "momentum", "duration", "intervals", "target", "particles", "seed", "x"]
)
tables = st.sampled_from(["limits", "robot", "problem", "swarm", "run", "other"])


@examples(60)
@given(st.lists(st.tuples(tables, keys, toml_values), max_size=6), st.text(max_size=20))
def test_any_toml_text_loads_or_is_refused_in_one_line(entries: list[tuple[str, str, str]], noise: str) -> None:
    by_table: dict[str, dict[str, str]] = {}
    for table, key, value in entries:
        by_table.setdefault(table, {})[key] = value
    text = "\n".join(f"[{t}]\n" + "\n".join(f"{k} = {v}" for k, v in kv.items()) for t, kv in by_table.items())
    for candidate in (text, text + "\n" + noise):
        try:
            config = configfile.loads(candidate)
        except configfile.ConfigError as e:
            assert "\n" not in str(e).strip() and str(e).startswith("<string>")
        else:
            assert isinstance(config.problem, hoprs.Problem)


@examples(15)
@given(seed=st.integers(0, 2**32), polish=st.booleans(), cut=st.floats(0.05, 0.95), flip=st.integers(0, 10**6))
@example(seed=0, polish=False, cut=0.5, flip=126)  # an array header numpy cannot parse (SyntaxError)
def test_results_round_trip_bit_for_bit_and_damaged_files_are_refused(
    tmp_path_factory, seed: int, polish: bool, cut: float, flip: int
) -> None:  # type: ignore[no-untyped-def]
    folder: Path = tmp_path_factory.mktemp("files")
    res = hoprs.optimize(swarm=hoprs.Swarm(iterations=8), seed=seed, polish=polish)
    path = res.save(folder / "r.npz")
    again = hoprs.Result.load(path)
    for name in ("params", "q", "u", "t", "history", "final_state", "multipliers"):
        assert np.array_equal(getattr(again, name), getattr(res, name), equal_nan=True)
    assert again.limit_extents == res.limit_extents and again.problem == res.problem and again.seed == res.seed
    data = path.read_bytes()
    truncated = folder / "truncated.npz"
    truncated.write_bytes(data[: int(len(data) * cut)])
    altered = folder / "altered.npz"
    position = flip % len(data)
    altered.write_bytes(data[:position] + bytes([data[position] ^ 0xFF]) + data[position + 1 :])
    foreign = folder / "foreign.npz"
    with zipfile.ZipFile(foreign, "w") as z:
        z.writestr("x.npy", b"not a result")
    for damaged in (truncated, foreign):
        try:
            hoprs.Result.load(damaged)
        except ValueError as e:
            assert str(damaged) in str(e)
        else:
            raise AssertionError(f"{damaged.name} loaded")
    try:
        loaded = hoprs.Result.load(altered)
    except (ValueError, TypeError) as e:
        assert str(altered) in str(e) or "must" in str(e)
    else:
        # A flipped byte in padding or a compressed member's unused bits may leave the content intact.
        assert np.array_equal(loaded.params, res.params)
