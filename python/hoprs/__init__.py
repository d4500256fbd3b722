"""hoprs: minimum-energy attitude motion planning for a one-legged hopping robot in flight.

Spline-parametrised controls, zero at both ends, optimised by particle swarm optimisation under conservation
of angular momentum; the hot loop is compiled Rust.
"""

from ._hoprs import __version__
from .config import Problem, Robot, Swarm
from .planning import jacobian, optimize, simulate
from .results import Result, Trajectory

__all__ = ["Problem", "Result", "Robot", "Swarm", "Trajectory", "__version__", "jacobian", "optimize", "simulate"]
