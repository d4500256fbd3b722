"""Figures and the animation: valid, non-empty images of the expected size, and a clear error without matplotlib."""

import sys
from pathlib import Path

import numpy as np
import pytest

import hoprs

pytest.importorskip("matplotlib")
PIL = pytest.importorskip("PIL.Image")

from hoprs import animation, plotting  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def result() -> hoprs.Result:
    return hoprs.optimize(swarm=hoprs.Swarm(iterations=60), seed=1)


def assert_png(path: Path, width: int, height: int) -> None:
    data = path.read_bytes()
    assert data.startswith(PNG) and len(data) > 10_000, (path, len(data))
    with PIL.open(path) as image:
        assert image.format == "PNG" and image.size == (width, height)
        pixels = np.asarray(image.convert("L"))
    assert pixels.std() > 10  # something drawn, not a blank page


@pytest.mark.parametrize(
    ("make", "size"),
    [
        (plotting.configuration_figure, (704, 660)),
        (plotting.controls_figure, (704, 506)),
        (plotting.convergence_figure, (704, 396)),
        (animation.snapshots_figure, (1320, 286)),
    ],
    ids=["fig2", "fig3", "convergence", "snapshots"],
)
def test_figures_are_valid_pngs(tmp_path: Path, result: hoprs.Result, make, size) -> None:  # type: ignore[no-untyped-def]
    path = plotting.save(make(result), tmp_path / "f.png")
    assert_png(path, *size)


def test_figure_content_follows_the_motion(result: hoprs.Result) -> None:
    figure = plotting.controls_figure(result)
    axes = figure.axes
    assert len(axes) == 2
    for c, ax in enumerate(axes):
        curve = ax.lines[-3]  # the spline, then the free knot values, then the zero ends
        assert np.array_equal(curve.get_ydata(), result.u[:, c])
        ends = ax.lines[-1]
        assert np.array_equal(ends.get_xdata(), [0.0, result.problem.duration])
        np.testing.assert_allclose(ends.get_ydata(), 0.0, atol=1e-15)
        knots = ax.lines[-2]
        np.testing.assert_allclose(knots.get_ydata(), result.params[c * 4 : (c + 1) * 4], rtol=0, atol=1e-15)
    q = plotting.configuration_figure(result)
    for i, ax in enumerate(q.axes):
        planned = next(line for line in ax.lines if line.get_label() == "planned")
        assert np.array_equal(planned.get_ydata(), result.q[:, i])
    assert plotting.convergence_figure(result).axes[0].get_yscale() == "log"


def test_the_animation_is_a_small_gif_of_the_motion(tmp_path: Path, result: hoprs.Result) -> None:
    path = animation.animate(result, tmp_path / "robot.gif", frames=40)
    data = path.read_bytes()
    assert data[:6] in (b"GIF87a", b"GIF89a") and 20_000 < len(data) < 1_000_000, len(data)
    with PIL.open(path) as image:
        assert image.n_frames == 40 and image.size == (240, 240)
        assert image.info["loop"] == 0
        image.seek(0)
        first = np.asarray(image.convert("L"), dtype=float)
        image.seek(39)
        last = np.asarray(image.convert("L"), dtype=float)
    assert np.abs(first - last).mean() > 0.5  # the robot moved


def test_pose_follows_the_model() -> None:
    robot = hoprs.Robot()
    p = animation.pose(robot, np.array([0.0, 0.3, 0.0]))
    np.testing.assert_allclose(p["foot"], [0.0, -(robot.upper_leg + 0.3)], atol=1e-15)
    p = animation.pose(robot, np.array([np.pi / 4, 0.0, np.pi / 4]))  # the leg at psi + theta = 90 degrees
    np.testing.assert_allclose(p["foot"], [robot.upper_leg, 0.0], atol=1e-15)
    np.testing.assert_allclose(p["up"] / np.linalg.norm(p["up"]), [-np.sqrt(0.5), np.sqrt(0.5)], atol=1e-15)


def test_missing_matplotlib_is_a_clear_error(monkeypatch: pytest.MonkeyPatch, result: hoprs.Result) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    with pytest.raises(plotting.MissingDependency, match=r"pip install 'hoprs\[plot\]'"):
        plotting.controls_figure(result)


def horizontal_lines(axes) -> set[float]:  # type: ignore[no-untyped-def]
    """The heights of the dotted horizontal lines (the limits) drawn on ``axes``."""
    return {
        float(line.get_ydata()[0])
        for line in axes.get_lines()
        if line.get_linestyle() == ":" and len(set(line.get_ydata())) == 1
    }


def test_every_limit_that_is_set_is_drawn_as_a_line() -> None:
    limits = hoprs.Limits(leg=(0.0, 0.5), hip=(-0.9, 0.2), speed=(0.4, 0.35), acceleration=(0.5, 0.6))
    res = hoprs.optimize(hoprs.Problem(robot=hoprs.Robot(limits=limits)), swarm=hoprs.Swarm(iterations=30))
    psi, leg, _ = plotting.configuration_figure(res).axes
    assert horizontal_lines(psi) == {-0.9, 0.2} and horizontal_lines(leg) == {0.0, 0.5}
    u1, u2, a1, a2 = plotting.controls_figure(res).axes
    assert horizontal_lines(u1) == {-0.4, 0.4} and horizontal_lines(u2) == {-0.35, 0.35}
    assert horizontal_lines(a1) == {-0.5, 0.5} and horizontal_lines(a2) == {-0.6, 0.6}
    # The exact slopes of the pieces agree with differences of the sampled controls.
    slopes = plotting._slopes(res)
    np.testing.assert_allclose(slopes[1:-1], np.gradient(res.u, res.t, axis=0)[1:-1], atol=5e-3)
