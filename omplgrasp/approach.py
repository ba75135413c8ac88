"""Pre-grasp, straight approach and retreat of a grasp (DESIGN, "Robot frame").

A manipulation stack's pick (MoveIt's, say) moves the open hand to a
pre-grasp, approaches in a straight line along the approach axis, closes and
retreats.  :func:`pre_grasp` finds the pre-grasp of a grasp ``q = (x, y,
theta, d)``: ``theta`` kept, the centre moved back along the approach axis by
the approach's desired distance (metres of the robot's frame; shorter, down
to its minimum distance, where that is not free), the fingers open wider
than ``d``; the straight motion from it to the grasp centre at that opening,
and the closing to ``d``, are free.  A ``top_down`` tool (``robot.approach``)
comes down from above: its pre-grasp in the plane is the grasp centre itself,
open, the approach's desired distance straight above it (the space above the
table holds no obstacle of the scene), and only the closing is a motion in the
plane.  :func:`through_pre_grasp` makes a path
end with exactly those two motions, and :func:`steady_opening` keeps the
opening of its transit steady wherever that is free, so that the hand
changes its opening only to pass a gap and to take the pre-grasp's.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from .frames import RobotFrame

if TYPE_CHECKING:
    from .collision import GridCollider
    from .gripper import Configuration, Gripper

__all__ = ["Approach", "pre_grasp", "steady_opening", "through_pre_grasp"]


class _OnGrid(Protocol):
    """What the approach reads of a problem: its gripper and its footprint tests
    (a :class:`~omplgrasp.model.GraspModel`, or a ``GraspProblem``, which holds one)."""

    @property
    def gripper(self) -> Gripper:
        """The gripper (cells)."""

    @property
    def collider(self) -> GridCollider:
        """The footprint against the grid."""


#: Extra opening (cells, both fingers together) tried for the pre-grasp, smallest first.
OPENINGS = (4.0, 8.0, 16.0)
#: Distances tried between the desired and the minimum one (the desired first).
DISTANCES = 5


@dataclass(frozen=True)
class Approach:
    """The pre-grasp of a grasp and the distance of its straight approach.

    Attributes
    ----------
    pre_grasp : tuple of 4 floats
        The open configuration ``(x, y, theta, d)`` the approach starts from.
    distance_m : float
        The distance (metres) of the straight approach.
    min_distance_m : float
        The least distance that was acceptable (``approach.min_distance``).
    """

    pre_grasp: tuple[float, float, float, float]
    distance_m: float
    min_distance_m: float

    def entry(self, q: Configuration) -> tuple[float, float, float, float]:
        """The end of the approach: the grasp centre at the pre-grasp's opening.

        Parameters
        ----------
        q : Configuration
            The grasp ``(x, y, theta, d)``.

        Returns
        -------
        tuple of 4 floats
            ``(x, y, theta)`` of ``q`` and the pre-grasp's opening.
        """
        return (float(q[0]), float(q[1]), float(q[2]), self.pre_grasp[3])

    def tail(self, q: Configuration) -> list[tuple[float, float, float, float]]:
        """The states a path to the grasp ``q`` ends with.

        The pre-grasp, the approach's end (unless it is the pre-grasp: a
        ``top_down`` approach) and ``q``.

        Parameters
        ----------
        q : Configuration
            The grasp ``(x, y, theta, d)``.

        Returns
        -------
        list of 2 or 3 tuples of 4 floats
        """
        entry = self.entry(q)
        grasp = tuple(float(v) for v in q)
        if entry == self.pre_grasp:
            return [self.pre_grasp, grasp]  # type: ignore[list-item]
        return [self.pre_grasp, entry, grasp]  # type: ignore[list-item]


def _free(problem, q1, q2) -> bool:
    return problem.collider.motion_free(q1, q2)[0]


def pre_grasp(
    problem: _OnGrid, frame: RobotFrame, q: Configuration, desired_m: float, min_m: float
) -> Approach | None:
    """The pre-grasp of the grasp ``q`` (see the module docstring).

    Parameters
    ----------
    problem : GraspModel or GraspProblem
        Its gripper and footprint tests.
    frame : RobotFrame
        The frame whose metres the distances are in.
    q : Configuration
        The grasp ``(x, y, theta, d)``.
    desired_m, min_m : float
        The approach's desired and least distance (metres); distances from
        the desired one down to the least are tried, with openings a little
        wider than ``d`` up to ``max_opening``.

    Returns
    -------
    Approach or None
        None when no approach of at least ``min_m`` metres is free; for a
        ``top_down`` tool (``frame.tool``), when no opening at the grasp centre
        is free to close from.
    """
    x, y, theta, d = (float(v) for v in q)
    top = float(problem.gripper.max_opening)
    openings = sorted({min(top, d + extra) for extra in OPENINGS} | {top})
    openings = [o for o in openings if o > d] or [d]
    if frame.tool.top_down:  # straight down from desired_m above the grasp, open
        for opening in openings:
            pre = (x, y, theta, opening)
            if problem.collider.is_free(pre) and _free(problem, pre, q):
                return Approach(pre, float(desired_m), float(min_m))
        return None
    v = np.array([-math.sin(theta), math.cos(theta)])
    metres_per_cell = float(np.linalg.norm(frame.jacobian(x, y) @ v))
    for dist in np.linspace(desired_m, min_m, DISTANCES) if desired_m > min_m else [desired_m]:
        back = dist / metres_per_cell
        for opening in openings:
            pre = (x - back * v[0], y - back * v[1], theta, opening)
            entry = (x, y, theta, opening)
            if problem.collider.is_free(pre) and _free(problem, pre, entry) and _free(problem, entry, q):
                return Approach(tuple(float(c) for c in pre), float(dist), float(min_m))
    return None


def through_pre_grasp(
    problem: _OnGrid,
    path: np.ndarray,
    q: Configuration,
    approach: Approach,
    extra_starts: Iterable[np.ndarray] = (),
) -> np.ndarray | None:
    """``path`` re-routed to end with the straight approach and the closing.

    Parameters
    ----------
    problem : GraspModel or GraspProblem
        Its gripper and footprint tests.
    path : (N, 4) array
        Configurations from the start towards ``q``.
    q : Configuration
        The grasp.
    approach : Approach
        The grasp's pre-grasp (:func:`pre_grasp`).
    extra_starts : iterable of (M, 4) arrays
        Paths from the start to other states, tried in order when no state of
        ``path`` has a free motion to the pre-grasp.

    Returns
    -------
    (K, 4) float array or None
        ``path`` up to its latest state with a free motion to the pre-grasp
        (or else one of ``extra_starts`` whose last state has one), then
        :meth:`Approach.tail`: the pre-grasp, the approach's end and ``q``;
        None when no such state exists.
    """
    tail = np.array(approach.tail(q))
    for k in range(len(path) - 1, -1, -1):
        if _free(problem, path[k], approach.pre_grasp):
            return np.vstack([path[: k + 1], tail])
    for prefix in extra_starts:
        if len(prefix) and _free(problem, prefix[-1], approach.pre_grasp):
            return np.vstack([prefix, tail])
    return None


def steady_opening(problem: _OnGrid, path: np.ndarray, tail: int = 3) -> np.ndarray:
    """``path`` with the opening of its transit changed only where it must be.

    The transit is every state before the last ``tail`` ones (the pre-grasp,
    the approach's end and the grasp: :func:`through_pre_grasp`).  Each of its
    states after the start, in order, takes the opening of the state before
    it (as already changed), else the pre-grasp's, when that state is free
    and the motions from the state before it and to the state after it (as
    it is) are free; otherwise it keeps its own opening, the one the planner
    found to pass there.  Every motion of the result was checked, so a valid
    ``path`` stays valid.

    Parameters
    ----------
    problem : GraspModel or GraspProblem
        Its gripper and footprint tests.
    path : (N, 4) array_like
        Configurations ``(x, y, theta, d)``, ending with the ``tail`` states.
    tail : int
        The states at the end that are not transit.

    Returns
    -------
    (N, 4) float array
        A new array; ``path`` is not changed.
    """
    path = np.array(path, float)
    last = len(path) - tail  # the pre-grasp
    for i in range(1, max(last, 0)):
        for opening in (path[i - 1, 3], path[last, 3]):
            if path[i, 3] == opening:
                break
            q = path[i].copy()
            q[3] = opening
            if (
                problem.collider.is_free(q)
                and _free(problem, path[i - 1], q)
                and _free(problem, q, path[i + 1])
            ):
                path[i] = q
                break
    return path
