"""Motions of the gripper: exact swept-footprint checks on the grid, paths, shortcuts.

A motion ``q1 -> q2`` is the straight segment OMPL interpolates (x, y and d
linearly, theta by :func:`omplgrasp.angles.turn`: along the shorter arc, and a
half turn the way ``SO2StateSpace::interpolate`` turns it, so that ``q1 -> q2``
and ``q2 -> q1`` sweep the same arc).  It is *free* when no footprint along
it, at any instant, covers an occupied or off-grid cell centre -- whatever the
size of the gripper's parts, of the obstacles and of the motion.

Each part of the footprint (a convex polygon) moves rigidly.  Without
rotation it translates, and the area it sweeps is exactly the convex hull of
its places at the two ends: one hull test per part decides the motion.  With
a rotation, a point's path bends away from the chord between its two places
by at most ``|p''| / 8``, where ``|p''| <= dtheta^2 R + |dtheta| |dd|``
(``R`` the footprint's radius); the hulls grown by that much
(:func:`omplgrasp.raster.swept_code`) hold the swept area, and exceed it by
at most that growth plus ``R |dtheta|`` (where the edges of the two places
cross).  When they cover an occupied cell centre the motion is halved until
that excess is at most ``TOLERANCE``; then the motion is refused.  So a
motion that touches an occupied cell centre is never accepted, and one that
passes within ``TOLERANCE`` cells of one while rotating may be refused.  Far
from everything the clearance map answers a whole motion at once.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numba
import numpy as np

from . import raster
from .angles import turn
from .raster import Grid, bound

if TYPE_CHECKING:
    from .gripper import Templates

__all__ = [
    "TOLERANCE",
    "motion_free",
    "motions_free",
    "path_free",
    "shortcut",
    "sweep_bound",
]

#: Cells: pieces of a motion are not halved below a growth of this much.
TOLERANCE = 1.0 / 16.0
_STACK = 128


@numba.njit(cache=True, nogil=True, inline="always")
def sweep_bound(q1, q2, radius):
    """Largest distance (cells) any footprint point travels on ``q1 -> q2``.

    Parameters
    ----------
    q1, q2 : (4,) float arrays
        The motion's ends ``(x, y, theta, d)``.
    radius : float
        The footprint's radius (:attr:`omplgrasp.gripper.Gripper.radius`).

    Returns
    -------
    float
        The centre's travel, plus ``radius`` times the turn, plus half the
        change of opening.
    """
    return (
        math.hypot(q2[0] - q1[0], q2[1] - q1[1]) + radius * abs(turn(q1[2], q2[2])) + 0.5 * abs(q2[3] - q1[3])
    )


@numba.njit(cache=True, nogil=True, inline="always")
def _at(q1, q2, dth, t, out):
    """The configuration at ``t`` of ``q1 -> q2`` (theta unwrapped from ``q1``'s)."""
    out[0] = q1[0] + t * (q2[0] - q1[0])
    out[1] = q1[1] + t * (q2[1] - q1[1])
    out[2] = q1[2] + t * dth
    out[3] = q1[3] + t * (q2[3] - q1[3])


@numba.njit(cache=True, nogil=True, inline="always")
def _free_at(foot, grid, q):
    return raster.footprint_code(foot, q[0], q[1], q[2], q[3], grid, raster.YES) == raster.FREE


@numba.njit(cache=True, nogil=True)
def motion_free(foot, grid, q1, q2):
    """Whether the motion ``q1 -> q2`` is free (``q1`` itself is taken as checked).

    From Python: :meth:`omplgrasp.collision.GridCollider.motion_free`.

    Parameters
    ----------
    foot : Templates
        The footprint (:attr:`omplgrasp.gripper.Gripper.templates`).
    grid : Grid
        :attr:`omplgrasp.collision.GridCollider.grid`.
    q1, q2 : (4,) float arrays
        The motion's ends ``(x, y, theta, d)``.

    Returns
    -------
    free : bool
        False when the motion may cover an occupied or off-grid cell centre
        (see the module docstring), or ``q2`` is not finite.
    tests : int
        The swept-hull and footprint tests made.
    """
    if not (math.isfinite(q2[0]) and math.isfinite(q2[1]) and math.isfinite(q2[2]) and math.isfinite(q2[3])):
        return False, 0  # a non-finite end is off every grid
    dth = turn(q1[2], q2[2])
    # |p''| <= dth^2 R + |dth| |dd| for every footprint point p(t), t in [0, 1]
    bend = dth * dth * grid.radius + abs(dth) * abs(q2[3] - q1[3])
    arc = grid.radius * abs(dth)  # the farthest footprint point's travel along its arc
    ta = np.empty(_STACK)
    tb = np.empty(_STACK)
    ta[0] = 0.0
    tb[0] = 1.0
    top = 1
    tests = 0
    end_checked = False
    qa = np.empty(4)
    qb = np.empty(4)
    while top > 0:
        top -= 1
        a = ta[top]
        b = tb[top]
        _at(q1, q2, dth, a, qa)
        _at(q1, q2, dth, b, qb)
        # a point's curve strays from its chord by at most |p''| (b - a)^2 / 8
        s = bend * (b - a) * (b - a) / 8.0
        tests += 1
        if raster.swept_code(foot, qa, qb, grid, s) == raster.FREE:
            continue
        # the grown hulls exceed the swept area by at most s + R |dtheta| (b - a)
        if s + arc * (b - a) <= TOLERANCE or top + 2 > _STACK:
            return False, tests
        # before halving, a footprint that collides ends the test at once: the
        # end first (where a motion into an obstacle collides), then the middle
        if not end_checked:
            end_checked = True
            tests += 1
            if not _free_at(foot, grid, q2):
                return False, tests
        t = 0.5 * (a + b)
        _at(q1, q2, dth, t, qa)
        tests += 1
        if not _free_at(foot, grid, qa):
            return False, tests
        ta[top] = t
        tb[top] = b
        ta[top + 1] = a
        tb[top + 1] = t
        top += 2
    return True, tests


@numba.njit(cache=True, nogil=True)
def motions_free(foot, grid, q1s, q2s):
    """:func:`motion_free` for each pair of rows ``q1s[i] -> q2s[i]``.

    Parameters
    ----------
    foot : Templates
        The footprint (:attr:`omplgrasp.gripper.Gripper.templates`).
    grid : Grid
        :attr:`omplgrasp.collision.GridCollider.grid`.
    q1s, q2s : (N, 4) float arrays
        The motions' ends.

    Returns
    -------
    (N,) bool array
        ``free`` of each motion.
    """
    out = np.empty(q1s.shape[0], np.bool_)
    for i in range(q1s.shape[0]):
        out[i], _ = motion_free(foot, grid, q1s[i], q2s[i])
    return out


def path_free(foot: Templates, grid: Grid, qs: np.ndarray) -> int:
    """Index of the first colliding motion of a path of configurations, or -1.

    From Python: :meth:`omplgrasp.collision.GridCollider.path_free`.

    Parameters
    ----------
    foot : Templates
        The footprint (:attr:`omplgrasp.gripper.Gripper.templates`).
    grid : Grid
        :attr:`omplgrasp.collision.GridCollider.grid`.
    qs : (N, 4) float array
        The path; its first state is taken as checked.

    Returns
    -------
    int
        ``i`` of the first motion ``qs[i] -> qs[i + 1]`` that is not free, or -1.
    """
    qs = np.ascontiguousarray(qs, np.float64)
    if len(qs) < 2:
        return -1
    # every motion by the batch kernel (one compiled kernel less; a valid path
    # has them all checked anyway)
    bad = np.flatnonzero(~motions_free(foot, grid, qs[:-1], np.ascontiguousarray(qs[1:])))
    return int(bad[0]) if len(bad) else -1


def shortcut(foot: Templates, grid: Grid, qs: np.ndarray) -> np.ndarray:
    """Greedy shortcutting of a valid path.

    From each kept state jump to a far state reachable by one free straight
    motion (exponential then binary search over the index); every jump is
    checked.  Python around the compiled :func:`motion_free` (a few dozen
    motions a path: one compiled kernel less).

    Parameters
    ----------
    foot : Templates
        The footprint (:attr:`omplgrasp.gripper.Gripper.templates`).
    grid : Grid
        :attr:`omplgrasp.collision.GridCollider.grid`.
    qs : (N, 4) float array
        A valid path (every motion free).

    Returns
    -------
    (M,) int64 array
        The indices of the states kept, increasing, from 0 to ``N - 1``.
    """
    qs = np.ascontiguousarray(qs, np.float64)
    n = qs.shape[0]
    if n == 0:
        return np.zeros(0, np.int64)
    entry = bound(motion_free, foot, grid, qs[0], qs[0])

    def check(a, b):  # the kernel's entry point: no dispatch per motion
        return entry(foot, grid, a, b)

    keep = np.empty(n, np.int64)
    m = 0
    i = 0
    keep[m] = 0
    m += 1
    while i < n - 1:
        good = i + 1  # a motion of the path itself
        span = 2
        bad = n
        while i + span < n:
            free, _ = check(qs[i], qs[i + span])
            if not free:
                bad = i + span
                break
            good = i + span
            span *= 2
        if bad == n and good < n - 1:
            free, _ = check(qs[i], qs[n - 1])
            if free:
                good = n - 1
            else:
                bad = n - 1
        while bad - good > 1:
            mid = (good + bad) // 2
            free, _ = check(qs[i], qs[mid])
            if free:
                good = mid
            else:
                bad = mid
        keep[m] = good
        m += 1
        i = good
    return keep[:m]
