"""The OMPL side of omplgrasp: state space, validity checkers, objective, goals.

Each is a small class behind OMPL's own interface, so that any OMPL planner
(and the paper's planner, :class:`omplgrasp.planners.PotentialBestFirst`) sees
the problem only through ``si`` and ``pdef``.
"""

from .goal import PathLengthObjective, StableGraspGoal, pregrasp_goal
from .objective import PotentialObjective
from .space import GraspSpace
from .validity import FclValidityChecker, GridValidityChecker

__all__ = [
    "GraspSpace",
    "GridValidityChecker",
    "FclValidityChecker",
    "PotentialObjective",
    "PathLengthObjective",
    "StableGraspGoal",
    "pregrasp_goal",
]
