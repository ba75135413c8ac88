"""The potential objective: state cost ``Vg``, motion cost its integral.

In the ``ompl`` 2.0.1 wheel a ``stateCost`` override on
``StateCostIntegralObjective`` is silently ignored, so this subclasses
``ob.OptimizationObjective`` and defines both ``stateCost`` and ``motionCost``.
"""

from __future__ import annotations

import math

from ompl import base as ob

from ..model import GraspModel
from ..potential import Potential
from .space import GraspSpace, interpolate, motion_distance

__all__ = ["PotentialObjective"]


class PotentialObjective(ob.OptimizationObjective):
    """Cost of a motion = integral of ``Vg`` along it (trapezoid rule).

    Parameters
    ----------
    si : ob.SpaceInformation
    grasp_space : GraspSpace
    potential : Potential
    step : float
        Integration step (units of the space's distance, about cells of footprint travel).
    model : GraspModel, optional
        The problem's model (:func:`omplgrasp.model.model_of` finds it here too).
    """

    def __init__(
        self,
        si,
        grasp_space: GraspSpace,
        potential: Potential,
        *,
        step: float = 1.0,
        model: GraspModel | None = None,
    ):
        super().__init__(si)
        self.grasp_space = grasp_space
        self.potential = potential
        self.model = model
        self.step = float(step)

    def stateCost(self, state):
        return ob.Cost(self.potential.value(GraspSpace.get_q(state)))

    def motionCost(self, s1, s2):
        q1, q2 = GraspSpace.get_q(s1), GraspSpace.get_q(s2)
        length = motion_distance(self.grasp_space, q1, q2)
        if length == 0.0:
            return ob.Cost(0.0)
        n = max(1, math.ceil(length / self.step))
        vg, _ = self.potential.values(interpolate(q1, q2, n))
        mean = (vg[1:-1].sum() + 0.5 * (vg[0] + vg[-1])) / n
        return ob.Cost(float(mean * length))
