"""The grid model of a grasp problem, built once and shared by everything that plans on it.

:class:`GraspModel` holds the scene, the gripper, the collision grid, the
stability test with the configured settings (``min_overlap``, ``friction``),
the two fields and the potential.  :func:`omplgrasp.build_problem` builds it
once (:attr:`omplgrasp.problem.GraspProblem.model`) and attaches it to the
OMPL objects it makes: the validity checker, the objective and the goal.
:func:`model_of` is the one way back to it from an OMPL object: a planner of
this package finds the problem's model from its ``SpaceInformation``, so that
the paper's planner, the two-phase pipelines, the goal and the grasp
enumeration all test grasps with the same test.

The OMPL objects own what is attached to them (a C++ reference that keeps the
Python object alive), so nothing attached to them may hold a reference back to
an OMPL object that owns it: such a cycle passes through C++, where Python's
collector cannot see it, and the whole problem (this model, its grids and
fields) would outlive every ``plan()`` (tests/test_memory.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from .errors import PlanningError

if TYPE_CHECKING:
    from .collision import GridCollider
    from .grasp import GraspChecker
    from .gripper import Gripper
    from .potential import Potential
    from .problem import Fields
    from .scene import Scene

__all__ = ["GraspModel", "model_of"]


@dataclass(frozen=True, eq=False)
class GraspModel:
    """Scene, gripper, collision grid, stability test, fields and potential of one problem.

    Attributes
    ----------
    scene : Scene
        The target, the obstacles and the focus points on the grid.
    gripper : Gripper
        The gripper (cells).
    collider : GridCollider
        The footprint against the grid: the validity test of every planner.
    checker : GraspChecker
        The stability test with the configured ``min_overlap`` and
        ``friction``: the goal's test, the planners' and the enumeration's.
    fields : Fields
        The border and focus fields.
    potential : Potential
        The potential ``Vg`` of the fields (the objective's state cost).
    """

    scene: Scene
    gripper: Gripper
    collider: GridCollider
    checker: GraspChecker
    fields: Fields
    potential: Potential


def model_of(obj: object) -> GraspModel:
    """The :class:`GraspModel` an OMPL object of this package's problem holds.

    Parameters
    ----------
    obj : object
        A :class:`~omplgrasp.problem.GraspProblem`, an ``ob.SpaceInformation``
        or ``og.SimpleSetup`` of one, a planner on its space information, or
        the problem's validity checker, objective or goal.

    Returns
    -------
    GraspModel
        The model that :func:`omplgrasp.build_problem` attached.

    Raises
    ------
    PlanningError
        When ``obj`` holds no model (a space information that
        :func:`omplgrasp.build_problem` did not make).
    """
    model = getattr(obj, "model", None)
    if isinstance(model, GraspModel):
        return model
    si = obj
    if not hasattr(si, "getStateValidityChecker") and hasattr(si, "getSpaceInformation"):
        si = si.getSpaceInformation()  # a planner or a SimpleSetup
    if hasattr(si, "getStateValidityChecker"):
        model = getattr(si.getStateValidityChecker(), "model", None)
        if isinstance(model, GraspModel):
            return model
    raise PlanningError(
        f"{type(obj).__name__} holds no omplgrasp problem (no GraspModel on its validity checker); "
        "build the problem with omplgrasp.build_problem"
    )
