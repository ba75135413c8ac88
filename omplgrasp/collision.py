"""Grid collision of the gripper footprint (rasterised on the occupancy grid).

A configuration collides when a footprint cell (a cell whose centre lies in a
finger or the palm) is a target or obstacle cell, or lies off the grid.
Touching is allowed: a target cell right in front of an inner face is a
contact, not a collision.

:class:`GridCollider` is the one Python face of the compiled footprint and
motion tests (:mod:`omplgrasp.raster`, :mod:`omplgrasp.motion`): it holds the
footprint's :class:`~omplgrasp.gripper.Templates` and the :class:`Grid` and
hands them to the kernels, so that no caller unpacks them.
"""

from __future__ import annotations

import copy
import enum
import math
from typing import NamedTuple

import numpy as np

from . import motion, raster
from .gripper import Configuration, Gripper
from .raster import Grid, bound
from .scene import Scene

__all__ = ["CLEARANCE_MARGIN", "Changes", "Footprint", "Grid", "GridCollider", "bound", "changes"]


#: :meth:`GridCollider.updated` lowers the clearance map within the gripper's radius and
#: this many cells of the newly occupied cells, and holds it at most there elsewhere.
CLEARANCE_MARGIN = 16


class Changes(NamedTuple):
    """What changed between two scenes of one grid (:func:`changes`)."""

    #: the rows whose target cells changed, and those whose obstacle cells changed
    target_rows: np.ndarray
    obstacle_rows: np.ndarray
    #: ``(x0, y0, x1, y1)`` boxes of the changed target cells and of the changed obstacle
    #: cells (those that changed)
    boxes: list[tuple[int, int, int, int]]


def changes(before: Scene, scene: Scene) -> Changes:
    """What changed from ``before`` to ``scene``.

    Parameters
    ----------
    before, scene : Scene
        Two scenes of one grid shape.

    Returns
    -------
    Changes
    """
    dt, do = before.target != scene.target, before.obstacles != scene.obstacles
    rows_t, rows_o = np.flatnonzero(dt.any(axis=1)), np.flatnonzero(do.any(axis=1))
    boxes = []
    for rows, diff in ((rows_t, dt), (rows_o, do)):
        if len(rows):
            r0, r1, c0, c1 = raster.bounding_box(diff, rows)
            boxes.append((c0, r0, c1 + 1, r1 + 1))
    return Changes(rows_t, rows_o, boxes)


class Footprint(enum.IntEnum):
    """Result of a footprint test (precedence: out of bounds, obstacle, target).

    The values are the compiled kernels' codes (:data:`omplgrasp.raster.FREE` ...).
    """

    FREE = raster.FREE
    OUT_OF_BOUNDS = raster.OUT_OF_BOUNDS
    HITS_TARGET = raster.HITS_TARGET
    HITS_OBSTACLE = raster.HITS_OBSTACLE


class GridCollider:
    """Footprint and motion tests of one gripper on one scene's grid.

    Row prefix sums of the target and obstacle masks make a test cost one
    step per footprint row; a clearance map answers at once far from
    everything.

    Parameters
    ----------
    scene : Scene
        The grid: its target and obstacle cells are occupied.
    gripper : Gripper
        The footprint tested (its :attr:`~omplgrasp.gripper.Gripper.templates`).
    """

    def __init__(self, scene: Scene, gripper: Gripper) -> None:
        self.scene = scene
        self.gripper = gripper
        #: the footprint the kernels test (:attr:`omplgrasp.gripper.Gripper.templates`)
        self.foot = gripper.templates
        self.radius = gripper.radius
        #: what the compiled tests read of the grid
        self.grid = Grid(
            raster.prefix_rows(scene.target),
            raster.prefix_rows(scene.obstacles),
            raster.clearance(scene.target | scene.obstacles),
            float(self.radius),
        )
        #: the largest value of the clearance map when it was lowered by :meth:`updated`
        self.clearance_cap: float | None = None
        self._code = None  # the entry points, bound on first use
        self._motion = None

    def updated(self, scene: Scene, changes: Changes) -> GridCollider:
        """The collider of ``scene`` (of this one's size and gripper), made from this one's.

        Its row prefix sums are recomputed on the rows whose cells changed; its
        clearance map (an early out of the exact tests: a cell's clearance may be
        below its distance to the nearest occupied cell, never above) keeps the
        old values, lowered to the distance to the newly occupied cells within
        the gripper's radius and :data:`CLEARANCE_MARGIN` cells of them, and held
        at most at that margin elsewhere.  Every answer of its tests is that of
        ``GridCollider(scene, gripper)``.

        Parameters
        ----------
        scene : Scene
            The new grid, of this one's shape.
        changes : Changes
            What changed from :attr:`scene` to ``scene`` (:func:`changes`).

        Returns
        -------
        GridCollider
        """
        before = self.scene
        tpre, opre, clear, radius = self.grid
        if len(changes.target_rows):
            tpre = tpre.copy()
            tpre[changes.target_rows] = raster.prefix_rows(scene.target[changes.target_rows])
        if len(changes.obstacle_rows):
            opre = opre.copy()
            opre[changes.obstacle_rows] = raster.prefix_rows(scene.obstacles[changes.obstacle_rows])
        margin = int(math.ceil(radius)) + CLEARANCE_MARGIN
        if changes.boxes:
            clear = clear.copy() if self.clearance_cap == margin else np.minimum(clear, np.float32(margin))
        h, w = clear.shape
        for bx0, by0, bx1, by1 in changes.boxes:
            x0, y0 = max(0, bx0 - margin), max(0, by0 - margin)
            x1, y1 = min(w, bx1 + margin), min(h, by1 + margin)
            b = (slice(by0, by1), slice(bx0, bx1))
            new = np.zeros((y1 - y0, x1 - x0), bool)
            new[by0 - y0 : by1 - y0, bx0 - x0 : bx1 - x0] = (scene.target[b] | scene.obstacles[b]) & ~(
                before.target[b] | before.obstacles[b]
            )
            if new.any():
                near = raster.clearance(new)
                np.minimum(clear[y0:y1, x0:x1], near, out=clear[y0:y1, x0:x1])
        out = copy.copy(self)  # the same gripper, footprint and bound entry points
        out.scene = scene
        out.grid = Grid(tpre, opre, clear, radius)
        if changes.boxes:
            out.clearance_cap = margin
        return out

    def code(self, q: Configuration, *, early: bool = False) -> Footprint:
        """The footprint test at ``q = (x, y, theta, d)``; a non-finite ``q`` is off the grid.

        Parameters
        ----------
        q : Configuration
            ``(x, y, theta, d)`` (cells, radians).
        early : bool
            Return at the first occupied or off-grid cell found (the answer is
            then "not free", not necessarily the code of highest precedence).

        Returns
        -------
        Footprint
        """
        x, y, theta, d = map(float, q)
        if not math.isfinite(x + y + theta + d):
            return Footprint.OUT_OF_BOUNDS
        return Footprint(self._footprint(x, y, theta, d, bool(early)))

    def _footprint(self, x: float, y: float, theta: float, d: float, early: bool) -> int:
        if self._code is None:
            self._code = bound(raster.footprint_code, self.foot, x, y, theta, d, self.grid, early)
        return self._code(self.foot, x, y, theta, d, self.grid, early)

    def codes(self, qs: np.ndarray, *, early: bool = True) -> np.ndarray:
        """int8 :class:`Footprint` codes of every row of an (N, 4) array.

        Parameters
        ----------
        qs : (N, 4) array_like
            Configurations ``(x, y, theta, d)``; a row with a non-finite value
            is off the grid.
        early : bool
            As for :meth:`code` (here on by default).

        Returns
        -------
        (N,) int8 array
            One :class:`Footprint` value per row.
        """
        qs = np.ascontiguousarray(qs, np.float64).reshape(-1, 4)
        finite = np.isfinite(qs).all(axis=1)
        probes = self.gripper.probes
        early = bool(early)
        if finite.all():
            return raster.footprint_codes(self.foot, qs, self.grid, early, probes)
        out = np.full(len(qs), np.int8(Footprint.OUT_OF_BOUNDS))
        out[finite] = raster.footprint_codes(self.foot, qs[finite], self.grid, early, probes)
        return out

    def is_free(self, q: Configuration) -> bool:
        """Whether the footprint at ``q`` is free (:meth:`code` is ``FREE``).

        Parameters
        ----------
        q : Configuration
            ``(x, y, theta, d)`` (cells, radians).

        Returns
        -------
        bool
        """
        x, y, theta, d = map(float, q)
        if not math.isfinite(x + y + theta + d):
            return False
        return self._footprint(x, y, theta, d, True) == raster.FREE

    # -- motions (omplgrasp.motion) ------------------------------------------------------
    def motion_free(self, q1: Configuration, q2: Configuration) -> tuple[bool, int]:
        """Whether the straight motion ``q1 -> q2`` is free (:func:`omplgrasp.motion.motion_free`).

        Parameters
        ----------
        q1, q2 : Configuration
            The motion's ends ``(x, y, theta, d)``; ``q1`` is taken as checked.

        Returns
        -------
        free : bool
        tests : int
            The swept-hull and footprint tests made.
        """
        a = _q(q1)
        b = _q(q2)
        if self._motion is None:
            self._motion = bound(motion.motion_free, self.foot, self.grid, a, b)
        free, tests = self._motion(self.foot, self.grid, a, b)
        return bool(free), int(tests)

    def motions_free(self, q1s: np.ndarray, q2s: np.ndarray) -> np.ndarray:
        """:meth:`motion_free` of each pair ``q1s[i] -> q2s[i]`` (:func:`omplgrasp.motion.motions_free`).

        Parameters
        ----------
        q1s, q2s : (N, 4) array_like
            The motions' ends.

        Returns
        -------
        (N,) bool array
            Whether each motion is free.

        Raises
        ------
        ValueError
            If the two arrays hold different numbers of configurations.
        """
        a = np.ascontiguousarray(q1s, np.float64).reshape(-1, 4)
        b = np.ascontiguousarray(q2s, np.float64).reshape(-1, 4)
        if a.shape != b.shape:
            raise ValueError(f"motions_free: {a.shape} and {b.shape} ends differ in number")
        return motion.motions_free(self.foot, self.grid, a, b)

    def path_free(self, qs: np.ndarray) -> int:
        """Index of the first colliding motion of a path, or -1 (:func:`omplgrasp.motion.path_free`).

        Parameters
        ----------
        qs : (N, 4) array_like
            The path's configurations; its first state is taken as checked.

        Returns
        -------
        int
            ``i`` of the first motion ``qs[i] -> qs[i + 1]`` that is not free, or -1.
        """
        return motion.path_free(self.foot, self.grid, np.asarray(qs, np.float64).reshape(-1, 4))

    def shortcut(self, qs: np.ndarray) -> np.ndarray:
        """Greedy shortcutting of a valid path (:func:`omplgrasp.motion.shortcut`).

        Parameters
        ----------
        qs : (N, 4) array_like
            A valid path (every motion free).

        Returns
        -------
        (M,) int64 array
            The indices of the states kept, increasing, from 0 to ``N - 1``.
        """
        return motion.shortcut(self.foot, self.grid, np.ascontiguousarray(qs, np.float64).reshape(-1, 4))


def _q(q: Configuration) -> np.ndarray:
    out = np.array(q, np.float64)  # a copy: the kernel's own, C-contiguous
    if out.shape != (4,):
        raise ValueError(f"a configuration is (x, y, theta, d), not an array of shape {out.shape}")
    return out
