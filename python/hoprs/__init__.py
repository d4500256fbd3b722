"""hoprs: minimum-energy attitude motion planning for a one-legged hopping robot in flight.

Spline-parametrised controls, zero at both ends, optimised by particle swarm optimisation under conservation
of angular momentum; the hot loop is compiled Rust.
"""

from ._hoprs import InfeasibleError, UndecidedError, __version__
from .batch import Batch, plan_many, row_seed
from .config import Limits, Problem, Robot, Swarm
from .flight import shortest_duration
from .hop import flight_time
from .library import Library
from .planning import PlanningError, jacobian, optimize, simulate
from .replan import Replanner, Tick
from .results import LimitReport, Result, Status, Trajectory
from .sweeps import sweep
from .tree import PlanarTree, TreeMotion
from .tree_batch import TreeBatch, plan_trees
from .tree_planning import TreeProblem, TreeResult
from .tree_replan import TreeReplanner

__all__ = [
    "Batch",
    "InfeasibleError",
    "Library",
    "LimitReport",
    "Limits",
    "PlanarTree",
    "PlanningError",
    "Problem",
    "Replanner",
    "Result",
    "Robot",
    "Status",
    "Swarm",
    "Tick",
    "Trajectory",
    "TreeBatch",
    "TreeMotion",
    "TreeProblem",
    "TreeReplanner",
    "TreeResult",
    "UndecidedError",
    "__version__",
    "flight_time",
    "jacobian",
    "optimize",
    "plan_many",
    "plan_trees",
    "row_seed",
    "shortest_duration",
    "simulate",
    "sweep",
]
