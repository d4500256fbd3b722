"""The compiled core of hoprs (private: use the ``hoprs`` package)."""

from collections.abc import Callable
from typing import Any, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "InfeasibleError",
    "ReplanCore",
    "TreeReplanCore",
    "UndecidedError",
    "__version__",
    "check_problem",
    "check_robot",
    "check_swarm",
    "jacobian",
    "momentum_coefficients",
    "optimize",
    "plan_many",
    "row_seed",
    "simd_build",
    "simulate",
    "tree_flight",
    "tree_momentum",
    "tree_momentum_derivatives",
    "tree_plan",
    "tree_rate_jet",
    "trigger_internal_error",
]
__version__: str

class InfeasibleError(ValueError):
    """No motion within the robot's limits meets the request; the message names the limits in the way."""

class UndecidedError(RuntimeError):
    """No motion was found that meets the request, but the search cannot prove that none exists within the
    robot's limits; the message says what it found."""

def check_robot(robot: Any) -> None: ...
def check_problem(problem: Any) -> None: ...
def check_swarm(swarm: Any, dimension: int) -> None: ...
def momentum_coefficients(robot: Any, psi: float, l: float) -> tuple[float, float, float]: ...

@final
class ReplanCore:
    """The replanner of one flight in the core (see ``hoprs.Replanner``, which checks every setting first)."""

    def __new__(
        cls,
        problem: Any,
        params: npt.NDArray[np.float64],
        *,
        hold: float,
        tolerance: float,
        from_reference: bool,
        rk4_steps: int,
        servo_lag: float,
        fit_lag: bool,
        budget: float | None,
        iterations: int,
        swarm: Any | None,
    ) -> ReplanCore: ...
    def reference(self, t: float) -> tuple[float, float, float, float]: ...
    def command(self, t: float) -> tuple[float, float]: ...
    def servo_lags(self) -> tuple[float, float]: ...
    def step(
        self, t: float, psi: float, l: float, theta: float, psi_rate: float, l_rate: float, theta_rate: float
    ) -> tuple[str, str, float, float, float, int]: ...
    def __len__(self) -> int: ...
    def segment(
        self, index: int
    ) -> tuple[float, npt.NDArray[np.float64], tuple[float, float, float], tuple[float, float], float, float]: ...
    def command_lead(self, index: int) -> tuple[float, float] | None: ...

@final
class TreeReplanCore:
    """The replanner of one tree's flight in the core (see ``hoprs.TreeReplanner``)."""

    def __new__(
        cls,
        tree: Any,
        params: npt.NDArray[np.float64],
        *,
        joints: list[str],
        duration: float,
        intervals: int,
        start: list[float],
        target: list[float],
        start_controls: list[float],
        momentum: float,
        ranges: list[tuple[float, float] | None],
        steps: int,
        hold: float,
        tolerance: float,
        from_reference: bool,
        rk4_steps: int,
        servo_lag: float,
        fit_lag: bool,
        budget: float | None,
        iterations: int | None,
        search: bool,
        speeds: list[float | None] | None = None,
        accelerations: list[float | None] | None = None,
        fit_masses: bool = False,
    ) -> TreeReplanCore: ...
    def reference(self, t: float) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def command(self, t: float) -> npt.NDArray[np.float64]: ...
    def servo_lags(self) -> npt.NDArray[np.float64]: ...
    def link_scales(self) -> npt.NDArray[np.float64]: ...
    def step(self, t: float, measured: npt.NDArray[np.float64]) -> tuple[str, str, float, float, float, int]: ...
    def __len__(self) -> int: ...
    def segment(
        self, index: int
    ) -> tuple[float, npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64], float, float]: ...
    def segment_links(self, index: int) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...

def optimize(
    problem: Any,
    swarm: Any,
    *,
    seed: int,
    method: str = "pso",
    polish: bool = True,
    starts: int = 4,
    subspace: bool = True,
    search_steps: int | None = None,
    parallel: bool = True,
    callback: Callable[[int, float], Any] | None = None,
    callback_every: int = 10,
    samples: int = 201,
    initial: npt.NDArray[np.float64] | None = None,
    fallback: bool = True,
) -> dict[str, Any]: ...
def simulate(problem: Any, params: npt.NDArray[np.float64], *, samples: int = 201) -> dict[str, Any]: ...
def jacobian(problem: Any, params: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
def plan_many(
    problem: Any,
    swarm: Any,
    targets: npt.NDArray[np.float64],
    *,
    start_states: npt.NDArray[np.float64] | None = None,
    momenta: npt.NDArray[np.float64] | None = None,
    seed: int,
    method: str = "pso",
    polish: bool = True,
    starts: int = 4,
    subspace: bool = True,
    search_steps: int | None = None,
    parallel: bool = True,
    callback: Callable[[int, int], Any] | None = None,
    first_index: int = 0,
) -> dict[str, Any]: ...
def row_seed(seed: int, index: int) -> int: ...
def trigger_internal_error(*, worker: bool = False) -> None: ...
def tree_momentum(tree: Any, r: npt.NDArray[np.float64]) -> tuple[float, npt.NDArray[np.float64]]: ...
def tree_momentum_derivatives(
    tree: Any, r: npt.NDArray[np.float64]
) -> tuple[
    float,
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
]: ...
def tree_rate_jet(
    tree: Any, r: npt.NDArray[np.float64], u: npt.NDArray[np.float64], momentum: float
) -> tuple[float, npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def tree_flight(
    tree: Any,
    params: npt.NDArray[np.float64],
    *,
    duration: float,
    intervals: int,
    start: npt.NDArray[np.float64],
    momentum: float,
    steps: int,
    samples: int,
    start_controls: npt.NDArray[np.float64],
) -> dict[str, Any]: ...
def tree_plan(
    tree: Any,
    *,
    duration: float,
    intervals: int,
    start: list[float],
    target: list[float],
    momentum: float,
    ranges: list[tuple[float, float] | None],
    steps: int,
    seed: int,
    starts: int,
    parallel: bool,
    initial: list[float] | None = None,
    start_controls: list[float] | None = None,
    speeds: list[float | None] | None = None,
    accelerations: list[float | None] | None = None,
    fallback: bool = True,
) -> dict[str, Any] | None: ...
def simd_build() -> str: ...
