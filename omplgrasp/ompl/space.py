"""The configuration space ``SE(2) x R`` of the gripper, ``q = (x, y, theta, d)``.

OMPL's compound distance is the weighted sum of the subspaces' distances.  The
weights make a unit of distance move the gripper's footprint by about one cell
whatever the degree of freedom:

* ``x, y`` (cells): weight 1 -- the footprint moves by the same amount;
* ``theta`` (radians), the SO(2) part inside SE(2): weight ``R``, the distance
  (cells) from the grasp centre to the farthest footprint point, which a
  rotation of one radian moves by ``R`` cells;
* ``d`` (cells): weight 1/2 -- each finger moves by half the change of opening.
"""

from __future__ import annotations

import math

import numpy as np
from ompl import base as ob
from ompl import geometric as og

from ..angles import turn, wrap
from ..gripper import Gripper

__all__ = ["GraspSpace"]


class GraspSpace:
    """The OMPL space for a gripper on an ``(H, W)`` grid, with converters.

    Attributes
    ----------
    space : ob.CompoundStateSpace
        Subspace 0 is ``SE2StateSpace`` (x in [0, W-1], y in [0, H-1] cells),
        subspace 1 ``RealVectorStateSpace(1)`` (d in [min_opening, max_opening]).
    yaw_weight, d_weight : float
        Subspace weights (see the module docstring).
    """

    def __init__(self, shape: tuple[int, int], gripper: Gripper):
        h, w = shape
        self.shape = (int(h), int(w))
        self.gripper = gripper
        self.radius = gripper.radius
        self.yaw_weight = self.radius
        self.d_weight = 0.5
        se2 = ob.SE2StateSpace()
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0, 0.0)
        bounds.setHigh(0, float(w - 1))
        bounds.setLow(1, 0.0)
        bounds.setHigh(1, float(h - 1))
        se2.setBounds(bounds)
        se2.setSubspaceWeight(1, self.yaw_weight)
        opening = ob.RealVectorStateSpace(1)
        ob_bounds = ob.RealVectorBounds(1)
        ob_bounds.setLow(float(gripper.min_opening))
        ob_bounds.setHigh(float(gripper.max_opening))
        opening.setBounds(ob_bounds)
        space = ob.CompoundStateSpace()
        space.addSubspace(se2, 1.0)
        space.addSubspace(opening, self.d_weight)
        # KPIECE-type planners need a projection: the grasp centre (x, y).
        space.registerDefaultProjection(ob.SubspaceProjectionEvaluator(space, 0))
        self.space = space
        self._keep = (se2, opening, bounds, ob_bounds)

    def set_validity_resolution(self, si, max_step_cells: float = 1.0) -> None:
        """Subdivide motions so that no footprint point moves more than
        ``max_step_cells`` between two of OMPL's intermediate states (call
        before ``si.setup()``).

        This is the resolution of OMPL's own subdivisions (``PathGeometric.
        interpolate``, ``validSegmentCount``); whether a motion is free is
        decided by the space's motion validator
        (:class:`~omplgrasp.ompl.validity.GridMotionValidator`), which sweeps
        the footprint exactly.  OMPL splits a motion into as many segments as
        the subspace that needs most asks for, each by its own longest valid
        segment: here (x, y) gets ``max_step_cells / 3`` cells, yaw the angle
        that moves the farthest footprint point (``R`` cells from the centre)
        by as much, and the opening twice as much (a finger moves half of it).
        A motion may move all three at once, hence the thirds.  OMPL takes
        fractions of a subspace's extent strictly between 0 and 1.
        """
        step = max_step_cells / 3.0
        h, w = self.shape
        diag = max(1.0, math.hypot(w - 1, h - 1))
        d_range = self.gripper.max_opening - self.gripper.min_opening
        si.setStateValidityCheckingResolution(_fraction(step / diag))
        se2, opening = self._keep[0], self._keep[1]
        se2.getSubspace(1).setLongestValidSegmentFraction(_fraction(step / self.radius / math.pi))
        opening.setLongestValidSegmentFraction(_fraction(2 * step / d_range))

    # -- converters --------------------------------------------------------
    @staticmethod
    def set_state(state, q) -> None:
        x, y, theta, d = map(float, q)
        state[0].setXY(x, y)
        state[0].setYaw(float(wrap(theta)))
        state[1][0] = d

    @staticmethod
    def get_q(state) -> tuple[float, float, float, float]:
        s0 = state[0]
        return (s0.getX(), s0.getY(), s0.getYaw(), state[1][0])

    @staticmethod
    def state(si, q):
        """A new OMPL state of ``si`` (owned by Python; never free it) set to ``q``."""
        s = si.allocState()
        GraspSpace.set_state(s, q)
        return s

    @staticmethod
    def path_to_array(path) -> np.ndarray:
        """(N, 4) array of the states of an ``og.PathGeometric``."""
        qs = [GraspSpace.get_q(path.getState(i)) for i in range(path.getStateCount())]
        return np.array(qs, float).reshape(-1, 4)

    @staticmethod
    def array_to_path(si, qs) -> og.PathGeometric:
        """An ``og.PathGeometric`` of ``si`` through the rows of ``qs``."""
        path = og.PathGeometric(si)
        s = si.allocState()
        for q in qs:
            GraspSpace.set_state(s, q)
            path.append(s)
        return path


def _fraction(f: float) -> float:
    """A longest-valid-segment fraction as OMPL accepts it: in (0, 1)."""
    return min(max(f, 1e-9), 0.999)


def interpolate(q1, q2, n: int) -> np.ndarray:
    """``n + 1`` configurations from ``q1`` to ``q2`` as OMPL interpolates them
    (x, y, d linearly, theta by :func:`omplgrasp.angles.turn`)."""
    q1 = np.asarray(q1, float)
    q2 = np.asarray(q2, float)
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    delta = q2 - q1
    delta[2] = turn(float(q1[2]), float(q2[2]))
    out = q1 + t * delta
    out[:, 2] = wrap(out[:, 2])
    return out


def motion_distance(gs: GraspSpace, q1, q2) -> float:
    """The compound distance of the space between two configurations."""
    dx, dy = q2[0] - q1[0], q2[1] - q1[1]
    dth = abs(turn(float(q1[2]), float(q2[2])))
    return math.hypot(dx, dy) + gs.yaw_weight * dth + gs.d_weight * abs(q2[3] - q1[3])


def motion_distances(qs, q, yaw_weight: float, d_weight: float = 0.5) -> np.ndarray:
    """:func:`motion_distance` from each row of ``qs`` (N, 4) to ``q``, with the
    space's weights given (``yaw_weight`` cells per radian, ``d_weight`` per cell of opening)."""
    dq = np.asarray(qs, float) - np.asarray(q, float)
    return np.hypot(dq[:, 0], dq[:, 1]) + yaw_weight * np.abs(wrap(dq[:, 2])) + d_weight * np.abs(dq[:, 3])


def segment_lengths(si) -> np.ndarray:
    """``(x-y, yaw, d)`` longest valid segments of the subspaces of ``si``'s
    ``SE(2) x R`` space, as OMPL's motion validator uses them (after ``si.setup()``)."""
    space = si.getStateSpace()
    se2 = space.getSubspace(0)
    return np.array(
        [
            se2.getSubspace(0).getLongestValidSegmentLength(),
            se2.getSubspace(1).getLongestValidSegmentLength(),
            space.getSubspace(1).getLongestValidSegmentLength(),
        ],
        float,
    )
