"""The grid model of a grasp problem, built once and shared by everything that plans on it.

:class:`GraspModel` holds the scene, the gripper, the collision grid, the
stability test with the configured settings (``min_overlap``, ``friction``),
the two fields (:class:`Fields`; a non-convex target's border field narrowed
by :func:`graspable_contour`) and the potential.  :func:`omplgrasp.build_problem` builds it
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

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import cv2
import numpy as np

from .candidates import enumerate_lattice, lattice_size
from .errors import PlanningError
from .feasibility import MIN_SOLIDITY, solidity
from .fields import border_and_focus_fields, border_field, focus_field
from .grasp import GraspChecker

if TYPE_CHECKING:
    from .collision import GridCollider
    from .gripper import Gripper
    from .potential import Potential
    from .scene import Scene

__all__ = ["Fields", "GraspModel", "graspable_contour", "model_of"]


@dataclass(frozen=True)
class Fields:
    """The two wavefront fields (cells, int32, -1 unreached) and their cost.

    Attributes
    ----------
    border : (H, W) int32 array
        The border field: wavefront steps from the target's contour.
    focus : (H, W) int32 array
        The focus field: wavefront steps from the focus points.
    time_s : float
        Seconds it took to compute both.
    """

    border: np.ndarray
    focus: np.ndarray
    time_s: float

    @classmethod
    def compute(
        cls,
        scene: Scene,
        connectivity: int = 4,
        checker: GraspChecker | None = None,
        stop: Callable[[], bool] | None = None,
    ) -> Fields:
        """Both fields of a scene.

        With a ``checker``, the border field of a non-convex target attracts
        only to the parts of its contour that a stable grasp touches (see
        :func:`graspable_contour`).

        Parameters
        ----------
        scene : Scene
            The target, obstacles, focus points and excluded cells.
        connectivity : int
            4 or 8: the wavefront's neighbours.
        checker : GraspChecker, optional
            The stability test; without one, the whole contour attracts.
        stop : callable, optional
            Asked while the lattice of :func:`graspable_contour` runs: it is
            cut short (the whole contour attracts) when this says stop.

        Returns
        -------
        Fields
        """
        t0 = time.perf_counter()
        if checker is None:  # the two fields are independent: computed concurrently
            fields = border_and_focus_fields(
                scene.target, scene.obstacles, scene.focus_points, scene.excluded, connectivity
            )
            return cls(*fields, time.perf_counter() - t0)
        vf = focus_field(scene.target, scene.obstacles, scene.focus_points, connectivity)
        excluded = scene.excluded
        if checker is not None:
            excluded = excluded | ~graspable_contour(checker, vf, stop)
        vb = border_field(scene.target, scene.obstacles, excluded, connectivity)
        return cls(vb, vf, time.perf_counter() - t0)


#: Grasp lattice of :func:`graspable_contour`: orientations, and the largest size.
CONTOUR_ORIENTATIONS = 12
CONTOUR_MAX_POSES = 400_000


def graspable_contour(
    checker: GraspChecker, focus: np.ndarray, stop: Callable[[], bool] | None = None
) -> np.ndarray:
    """Target cells near a contact of some stable grasp of a coarse lattice.

    All target cells when the target is nearly convex, the lattice too large,
    ``stop`` says stop before it is done, or it holds no grasp.  On a non-convex
    target much of the contour may offer no stable grasp (a wrench's curved
    head: only fingertip pinches); attracting the search there
    costs it seconds of local minima.  The lattice (12 orientations) is coarse:
    its grasps mark the regions, the search then finds the grasps itself.

    Parameters
    ----------
    checker : GraspChecker
        The stability test (its scene is the target's).
    focus : (H, W) int32 array
        The focus field: the lattice's grasps nearest the focus first.
    stop : callable, optional
        Asked while the lattice runs.

    Returns
    -------
    (H, W) bool array
    """
    scene = checker.scene
    everything = np.ones(scene.shape, bool)
    if solidity(scene.target) >= MIN_SOLIDITY:
        return everything
    kw = dict(orientations=CONTOUR_ORIENTATIONS, spacing=1.0, openings=3)
    if lattice_size(checker, **kw) > CONTOUR_MAX_POSES:
        return everything
    done = enumerate_lattice(checker, focus, stop=stop, **kw)
    if not done.complete or not done.candidates:
        return everything
    found = done.candidates
    touched = np.zeros(scene.shape, np.uint8)
    for cand in found:
        for (x0, y0), (x1, y1) in cand.grasp.contacts:
            cv2.line(touched, (round(x0), round(y0)), (round(x1), round(y1)), 1, 1)
    return cv2.dilate(touched, np.ones((5, 5), np.uint8)) > 0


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
