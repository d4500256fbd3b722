"""The Fourier basis passes the spline's independent checks, and its ends are not pinned."""

import numpy as np
import pytest
from reference import assert_jacobian_matches_differences, controls, reference
from scipy.integrate import quad

import hoprs


def problem(harmonics: int = 2, **kw: object) -> hoprs.Problem:
    # These checks are of the series itself: no limits.
    kw.setdefault("robot", hoprs.Robot(limits=hoprs.Limits.none()))
    return hoprs.Problem(basis="fourier", harmonics=harmonics, intervals=6, **kw)  # type: ignore[arg-type]


@pytest.mark.parametrize("harmonics", [1, 2, 5])
def test_controls_and_energy_match_the_series(harmonics: int) -> None:
    p = problem(harmonics)
    assert p.dimension == 2 * (2 * harmonics + 1)
    params = np.random.default_rng(harmonics).uniform(-0.5, 0.5, p.dimension)
    traj = hoprs.simulate(p, params, samples=501)
    u = controls(p, params)
    for c in range(2):
        np.testing.assert_allclose(traj.u[:, c], u[c](traj.t), rtol=0, atol=1e-13)
    quadrature = sum(quad(lambda t, f=f: float(f(t)) ** 2, 0, p.duration, limit=200, epsabs=1e-14)[0] for f in u)
    assert traj.energy == pytest.approx(quadrature, rel=1e-12)
    assert traj.u_pieces.shape == (2, 0, 4)


@pytest.mark.parametrize("seed", range(3))
def test_simulate_matches_dop853(seed: int) -> None:
    # A Fourier control is not a cubic, so RK4 is not exact in psi and l as it is for splines: at the
    # default 200 steps its error is about 2e-8 here, at 1200 steps (fourth order) below 1e-11.
    p = problem(3, robot=hoprs.Robot(momentum=0.2), rk4_steps=1200)
    params = np.random.default_rng(seed).uniform(-0.4, 0.4, p.dimension)
    traj = hoprs.simulate(p, params)
    np.testing.assert_allclose(traj.q, reference(p, params, traj.t), rtol=0, atol=1e-9)


def test_sensitivities_match_central_differences() -> None:
    p = problem(2)
    assert_jacobian_matches_differences(p, np.random.default_rng(4).uniform(-0.4, 0.4, p.dimension))


def test_polished_fourier_motion_reaches_the_target_but_not_from_rest() -> None:
    res = hoprs.optimize(problem(2))
    assert res.polish_converged and np.max(np.abs(res.terminal_residual)) < 1e-10
    # The paper's point: the Fourier controls do not start or end at zero; the spline's do.
    assert np.max(np.abs(res.u[0])) > 1e-3 and np.max(np.abs(res.u[-1])) > 1e-3
    spline = hoprs.optimize(hoprs.Problem(intervals=6))
    assert np.max(np.abs(spline.u[[0, -1]])) < 1e-15


def test_bad_basis_is_refused() -> None:
    with pytest.raises(ValueError, match=r"Problem\.basis"):
        hoprs.Problem(basis="chebyshev")
    with pytest.raises(ValueError, match=r"Problem\.harmonics"):
        problem(0)


def test_limits_on_a_fourier_basis_are_held_and_reported_exactly() -> None:
    limited = problem(2, robot=hoprs.Robot())
    res = hoprs.optimize(limited)
    assert res.polish_converged and res.within_limits
    # The raw method runs and reports each limit from the exact extremes of its series.
    raw = hoprs.optimize(limited, polish=False, seed=1)
    (leg,) = raw.limits
    assert leg.name == "leg" and leg.exact
    # Above every sample of the motion (RK4 between them, accurate to about 1e-8), and close to the highest.
    assert raw.q[:, 1].max() - 1e-7 <= leg.highest <= raw.q[:, 1].max() + 1e-4
