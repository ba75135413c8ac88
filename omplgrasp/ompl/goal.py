"""Goals: a stable grasp, or the pre-grasps of a set of grasps.

``StableGraspGoal`` is a ``GoalRegion``: RRT, RRT*, Informed RRT*, SORRT* and
KPIECE1 accept it; RRTConnect, FMT*, BFMT*, BKPIECE1 and LBKPIECE1 refuse it
(``Unrecognized goal type``) and BIT* raises, for they need a sampleable goal.
The two-phase baseline gives OMPL planners ``pregrasp_goal``: OMPL's own
``GoalStates``, because PRM hangs with a Python sampleable goal in the wheel;
:meth:`omplgrasp.problem.GraspProblem.pregrasp_goal` makes one for users who
drive OMPL themselves.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from ompl import base as ob

from ..angles import wrap
from ..grasp import GraspChecker
from ..model import GraspModel
from ..potential import Potential
from .space import GraspSpace

__all__ = ["StableGraspGoal", "pregrasp_goal", "PathLengthObjective"]


class StableGraspGoal(ob.GoalRegion):
    """Satisfied by a stable grasp; distance = the border potential.

    The distance is 0 at a stable grasp and otherwise ``1 + sum of Vb`` over the
    inner-face control points.  OMPL's own rule is ``distanceGoal < threshold``;
    with the threshold at 1/2 that means exactly "stable grasp", whichever of
    the two OMPL asks.

    ``model`` is the problem's :class:`~omplgrasp.model.GraspModel`: its
    ``checker`` is then this goal's ``checker``, the one stability test of
    the problem (:func:`omplgrasp.problem.GraspProblem` builds it so).
    """

    def __init__(self, si, checker: GraspChecker, potential: Potential, *, model: GraspModel | None = None):
        if model is not None and checker is not model.checker:
            raise ValueError("StableGraspGoal: checker must be the model's checker (the problem's one test)")
        super().__init__(si)
        self.setThreshold(0.5)
        self.checker = checker
        self.model = model
        self._potential = potential
        self._border = None  # the border-only potential, built when OMPL first asks a distance

    def isSatisfied(self, state) -> bool:
        return self.checker.check(GraspSpace.get_q(state)).stable

    def distanceGoal(self, state) -> float:
        q = GraspSpace.get_q(state)
        if self.checker.check(q).stable:
            return 0.0
        if self._border is None:
            p = self._potential
            self._border = Potential(
                self.checker.gripper, p.border, np.zeros_like(p.focus), alpha=1.0, beta=0.0
            )
        return 1.0 + self._border.value(q)


def pregrasp_goal(
    si, grasp_space: GraspSpace, pregrasps: Sequence[Sequence[float]], threshold: float = 1e-6
) -> ob.GoalStates:
    """OMPL ``GoalStates`` holding the given pre-grasp configurations."""
    goal = ob.GoalStates(si)
    goal.setThreshold(threshold)
    s = si.allocState()
    for q in pregrasps:
        grasp_space.set_state(s, q)
        goal.addState(s)
    return goal


def reached_pregrasp(pregrasps: Sequence[Sequence[float]], q) -> int:
    """The index of the pre-grasp a path of a :func:`pregrasp_goal` reached, its
    end being ``q``: the nearest (sum of the coordinates' differences, angles wrapped)."""
    diff = np.asarray(pregrasps, float) - np.asarray(q, float)
    diff[:, 2] = wrap(diff[:, 2])
    return int(np.argmin(np.abs(diff).sum(axis=1)))


class PathLengthObjective(ob.OptimizationObjective):
    """Path length as a Python objective.

    The wheel's informed samplers (BIT*, Informed RRT*, SORRT*) reject the
    compound space with OMPL's own path-length objective; with a Python
    objective they fall back to rejection sampling and work.
    """

    def __init__(self, si):
        super().__init__(si)
        self._si = si

    def stateCost(self, state):
        return ob.Cost(0.0)

    def motionCost(self, s1, s2):
        return ob.Cost(self._si.distance(s1, s2))
