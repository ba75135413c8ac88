"""Pre-grasp, straight approach and retreat of a grasp (DESIGN, "Robot frame").

A manipulation stack's pick (MoveIt's, say) moves the open hand to a
pre-grasp, approaches in a straight line along the approach axis, closes and
retreats.  :func:`pre_grasp` finds the pre-grasp of a grasp ``q = (x, y,
theta, d)``: ``theta`` kept, the centre moved back along the approach axis by
the approach's desired distance (metres of the robot's frame; shorter, down
to its minimum distance, where that is not free), the fingers open wider
than ``d``; the straight motion from it to the grasp centre at that opening,
and the closing to ``d``, are free.  :func:`through_pre_grasp` makes a path
end with exactly those two motions, and :func:`steady_opening` keeps the
opening of its transit steady wherever that is free, so that the hand
changes its opening only to pass a gap and to take the pre-grasp's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import motion
from .frames import RobotFrame

__all__ = ["Approach", "pre_grasp", "steady_opening", "through_pre_grasp"]

#: Extra opening (cells, both fingers together) tried for the pre-grasp, smallest first.
OPENINGS = (4.0, 8.0, 16.0)
#: Distances tried between the desired and the minimum one (the desired first).
DISTANCES = 5


@dataclass(frozen=True)
class Approach:
    """The pre-grasp of a grasp, the distance (metres) of its straight approach and
    the least distance that was acceptable (``approach.min_distance``)."""

    pre_grasp: tuple[float, float, float, float]
    distance_m: float
    min_distance_m: float

    def entry(self, q) -> tuple[float, float, float, float]:
        """The end of the approach: the grasp centre at the pre-grasp's opening."""
        return (float(q[0]), float(q[1]), float(q[2]), self.pre_grasp[3])


def _free(problem, q1, q2) -> bool:
    t = problem.gripper.templates
    free, _ = motion.motion_free(
        t.u0, t.sg, t.v, t.nv, problem.collider.grid, np.asarray(q1, float), np.asarray(q2, float)
    )
    return bool(free)


def pre_grasp(problem, frame: RobotFrame, q, desired_m: float, min_m: float) -> Approach | None:
    """The pre-grasp of the grasp ``q``, or None when no approach of at least
    ``min_m`` metres is free (see the module docstring)."""
    x, y, theta, d = (float(v) for v in q)
    v = np.array([-math.sin(theta), math.cos(theta)])
    metres_per_cell = float(np.linalg.norm(frame.jacobian(x, y) @ v))
    top = float(problem.gripper.max_opening)
    openings = sorted({min(top, d + extra) for extra in OPENINGS} | {top})
    openings = [o for o in openings if o > d] or [d]
    for dist in np.linspace(desired_m, min_m, DISTANCES) if desired_m > min_m else [desired_m]:
        back = dist / metres_per_cell
        for opening in openings:
            pre = (x - back * v[0], y - back * v[1], theta, opening)
            entry = (x, y, theta, opening)
            if problem.collider.is_free(pre) and _free(problem, pre, entry) and _free(problem, entry, q):
                return Approach(tuple(float(c) for c in pre), float(dist), float(min_m))
    return None


def through_pre_grasp(problem, path: np.ndarray, q, approach: Approach, extra_starts=()) -> np.ndarray | None:
    """``path`` (from the start to ``q``) re-routed to end with the straight
    approach and the closing: the latest state of ``path`` (or else of
    ``extra_starts``: ``(path to a state)`` arrays, tried in order) with a free
    motion to the pre-grasp, then the pre-grasp, the approach's end and ``q``.
    None when no such state exists."""
    tail = np.array([approach.pre_grasp, approach.entry(q), tuple(float(v) for v in q)])
    for k in range(len(path) - 1, -1, -1):
        if _free(problem, path[k], approach.pre_grasp):
            return np.vstack([path[: k + 1], tail])
    for prefix in extra_starts:
        if len(prefix) and _free(problem, prefix[-1], approach.pre_grasp):
            return np.vstack([prefix, tail])
    return None


def steady_opening(problem, path: np.ndarray, tail: int = 3) -> np.ndarray:
    """``path`` with the opening of its transit changed only where it must be.

    The transit is every state before the last ``tail`` ones (the pre-grasp,
    the approach's end and the grasp: :func:`through_pre_grasp`).  Each of its
    states after the start, in order, takes the opening of the state before
    it (as already changed), else the pre-grasp's, when that state is free
    and the motions from the state before it and to the state after it (as
    it is) are free; otherwise it keeps its own opening, the one the planner
    found to pass there.  Every motion of the result was checked, so a valid
    ``path`` stays valid.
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
