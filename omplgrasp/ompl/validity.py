"""State validity: the rasterised footprint on the grid, and an FCL cross-check.

Both say a state is valid when no part of the gripper overlaps the target or
an obstacle and the gripper is inside the grid; touching is valid.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import cv2
import numpy as np
import shapely
from ompl import base as ob
from shapely.geometry import Polygon

from ..angles import wrap
from ..collision import GridCollider
from ..gripper import Gripper
from ..model import GraspModel
from ..scene import Scene
from .space import GraspSpace

if TYPE_CHECKING:
    import fcl

__all__ = [
    "GridValidityChecker",
    "GridMotionValidator",
    "FclValidityChecker",
    "FclCollider",
    "mask_polygons",
    "verify_path",
]


class _OnSpace(Protocol):
    """What :func:`verify_path` reads of a problem (a ``GraspProblem``): its grid
    model and the ``ob.SpaceInformation`` whose bounds a path keeps."""

    @property
    def model(self) -> GraspModel:
        """The grid model (:class:`~omplgrasp.model.GraspModel`)."""

    @property
    def si(self) -> ob.SpaceInformation:
        """The space information whose bounds a path keeps."""


class GridValidityChecker(ob.StateValidityChecker):
    """``isValid`` = the footprint covers no target/obstacle cell and stays on the grid.

    ``collider`` is public so that planners written for this package can test
    whole batches of configurations in compiled code; ``model`` is the
    problem's :class:`~omplgrasp.model.GraspModel` (None when built without
    one), which :func:`omplgrasp.model.model_of` finds from the space information.
    """

    def __init__(self, si, collider: GridCollider, *, model: GraspModel | None = None):
        super().__init__(si)
        self.collider = collider
        self.model = model
        self.checks = 0

    def isValid(self, state) -> bool:
        self.checks += 1
        return self.collider.is_free(GraspSpace.get_q(state))


class GridMotionValidator(ob.MotionValidator):
    """``checkMotion`` = the swept footprint of the straight motion is free
    (:func:`omplgrasp.motion.motion_free`: exact on the grid whatever the
    sizes of the gripper, the obstacles and the motion) and the end is in bounds.

    Installed on the problem's ``SpaceInformation``, it is the test every
    OMPL planner and ``si.checkMotion`` use, the same one the paper's planner
    and the path verification use.
    """

    def __init__(self, si, collider: GridCollider):
        super().__init__(si)
        # the space, not ``si``: ``si`` owns this validator, and a reference back to it
        # would be a cycle through C++ that Python's collector cannot see (the whole
        # problem would live on; see tests/test_memory.py)
        self._space = si.getStateSpace()
        self._collider = collider
        self.motions = 0
        self.tests = 0

    def checkMotion(self, s1, s2, *_last_valid) -> bool:
        self.motions += 1
        if not self._space.satisfiesBounds(s2):
            return False
        free, tests = self._collider.motion_free(GraspSpace.get_q(s1), GraspSpace.get_q(s2))
        self.tests += tests
        return free


def mask_polygons(mask: np.ndarray) -> list[Polygon]:
    """Polygons through the centres of a mask's boundary cells (holes kept).

    A cell centre lies in (or on) the polygons exactly when the cell is set,
    up to the one-cell boundary steps of the outline.
    """
    contours, hierarchy = cv2.findContours(mask.astype(np.uint8), cv2.RETR_CCOMP, cv2.CHAIN_APPROX_SIMPLE)
    polys = []
    if hierarchy is None:
        return polys
    hierarchy = hierarchy[0]
    for i, c in enumerate(contours):
        if hierarchy[i][3] >= 0:
            continue  # a hole; added to its parent below
        shell = c[:, 0, :].astype(float)
        holes = []
        j = hierarchy[i][2]
        while j >= 0:
            holes.append(contours[j][:, 0, :].astype(float))
            j = hierarchy[j][0]
        if len(shell) < 3:
            # one or two cells: a thin box around their centres
            x0, y0 = shell.min(axis=0)
            x1, y1 = shell.max(axis=0)
            polys.append(shapely.box(x0 - 0.01, y0 - 0.01, x1 + 0.01, y1 + 0.01))
            continue
        poly = Polygon(shell, [h for h in holes if len(h) >= 3]).buffer(0.01)
        polys.extend(getattr(poly, "geoms", [poly]))
    return polys


def _prism(poly: Polygon, z0: float, z1: float) -> fcl.BVHModel:
    import fcl  # python-fcl: only for the FCL checker

    tris = shapely.constrained_delaunay_triangles(poly)
    verts, faces = [], []
    for tri in tris.geoms:
        (a, b, c) = list(tri.exterior.coords)[:3]
        base = len(verts)
        for x, y in (a, b, c):
            verts.append((x, y, z0))
        for x, y in (a, b, c):
            verts.append((x, y, z1))
        faces += [(base, base + 1, base + 2), (base + 3, base + 4, base + 5)]
        for k in range(3):
            k2 = (k + 1) % 3
            faces += [(base + k, base + k2, base + 3 + k), (base + k2, base + 3 + k2, base + 3 + k)]
    model = fcl.BVHModel()
    model.beginModel(len(verts), len(faces))
    model.addSubModel(np.asarray(verts, float), np.asarray(faces, np.int64))
    model.endModel()
    return model


class FclCollider:
    """Gripper against scene polygons with python-fcl (independent of the grid).

    Scene objects are prisms ``z in [-1, 1]`` of the polygons; gripper parts
    prisms ``z in [-0.5, 0.5]``.  Leaving the grid is invalid: a footprint
    vertex beyond the cell centres one step outside the grid (where the grid
    test finds an off-grid cell, up to the one-cell boundary band).
    """

    def __init__(self, shape: tuple[int, int], gripper: Gripper, polygons: list[Polygon]):
        import fcl

        self.shape = shape
        self.gripper = gripper
        self.manager = fcl.DynamicAABBTreeCollisionManager()
        self._objects = [fcl.CollisionObject(_prism(p, -1.0, 1.0)) for p in polygons]
        if self._objects:
            self.manager.registerObjects(self._objects)
            self.manager.setup()
        t = gripper.parts
        self._parts = []
        for p in range(len(t.nv)):
            n = int(t.nv[p])
            local = Polygon(np.stack([t.u0[p, :n], t.v[p, :n]], axis=1))
            self._parts.append((fcl.CollisionObject(_prism(local, -0.5, 0.5)), float(t.sg[p, 0])))

    @classmethod
    def from_scene(cls, scene: Scene, gripper: Gripper) -> FclCollider:
        return cls(scene.shape, gripper, mask_polygons(scene.target) + mask_polygons(scene.obstacles))

    def is_free(self, q) -> bool:
        import fcl

        x, y, theta, d = map(float, q)
        h, w = self.shape
        for pts in self.gripper.parts.place(q):
            if pts[:, 0].min() < -1.0 or pts[:, 1].min() < -1.0:
                return False
            if pts[:, 0].max() > w or pts[:, 1].max() > h:
                return False
        if not self._objects:
            return True
        c, s = np.cos(theta), np.sin(theta)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        for obj, sg in self._parts:
            off = sg * d / 2
            obj.setTransform(fcl.Transform(rot, np.array([x + off * c, y + off * s, 0.0])))
            data = fcl.CollisionData()
            self.manager.collide(obj, data, fcl.defaultCollisionCallback)
            if data.result.is_collision:
                return False
        return True


class FclValidityChecker(ob.StateValidityChecker):
    """``isValid`` through :class:`FclCollider`: polygon scenes, and a cross-check."""

    def __init__(self, si, collider: FclCollider):
        super().__init__(si)
        self.collider = collider

    def isValid(self, state) -> bool:
        return self.collider.is_free(GraspSpace.get_q(state))


def verify_path(problem: _OnSpace, path: np.ndarray) -> int:
    """Index of the first invalid motion of ``path``, or -1 when the path is valid.

    Valid: every state within the space's bounds (the opening's range too),
    every motion's swept footprint free on the grid (the test the space's
    motion validator makes for OMPL), the first state's footprint free.  The
    path is checked as OMPL holds it once its states are set
    (:meth:`omplgrasp.ompl.space.GraspSpace.set_state`: yaws by
    :func:`omplgrasp.angles.wrap`), so that each half turn is checked on the
    arc OMPL's interpolation sweeps.

    Parameters
    ----------
    problem : GraspProblem
        The problem whose configurations ``path`` holds (a ``GraspProblem``).
    path : (N, 4) array_like
        Configurations ``(x, y, theta, d)``.

    Returns
    -------
    int
        ``i`` of the first motion ``path[i] -> path[i + 1]`` that is not valid
        (0 also when the first state collides; the motion into the first
        non-finite state), or -1.

    Raises
    ------
    ValueError
        If ``path`` is not an (N, 4) array.
    """
    path = np.array(path, float)  # a copy: its yaws are wrapped below
    if path.ndim != 2 or path.shape[1] != 4:
        raise ValueError(f"verify_path: a path is an (N, 4) array of (x, y, theta, d), not {path.shape}")
    finite = np.isfinite(path).all(axis=1)
    if not finite.all():
        return max(0, int(np.argmin(finite)) - 1)  # the motion into the first non-finite state
    path[:, 2] = wrap(path[:, 2])  # as set_state stores them: theta = +pi is OMPL's -pi
    if len(path) and not problem.model.collider.is_free(path[0]):
        return 0
    bad = problem.model.collider.path_free(path)
    state = problem.si.allocState()
    for i in range(1, len(path) if bad < 0 else bad + 1):
        GraspSpace.set_state(state, path[i])
        if not problem.si.satisfiesBounds(state):
            return i - 1
    return int(bad)
