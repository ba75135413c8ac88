"""Grid collision of the gripper footprint (rasterised on the occupancy grid).

A configuration collides when a footprint cell (a cell whose centre lies in a
finger or the palm) is a target or obstacle cell, or lies off the grid.
Touching is allowed: a target cell right in front of an inner face is a
contact, not a collision.
"""

from __future__ import annotations

import enum
import math

import numpy as np

from . import raster
from .gripper import Configuration, Gripper
from .scene import Scene

__all__ = ["Footprint", "GridCollider"]


class Footprint(enum.IntEnum):
    """Result of a footprint test (precedence: out of bounds, obstacle, target)."""

    FREE = raster.FREE
    OUT_OF_BOUNDS = raster.OUT_OF_BOUNDS
    HITS_TARGET = raster.HITS_TARGET
    HITS_OBSTACLE = raster.HITS_OBSTACLE


class GridCollider:
    """Footprint tests of one gripper on one scene's grid.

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
        self._t = gripper.templates
        self.radius = gripper.radius
        #: what the compiled footprint test reads: (target prefix sums, obstacle
        #: prefix sums, clearance, radius).  A plain tuple, not a named one: the
        #: validity checks call the kernels from Python once per state, and numba
        #: takes about 1.7 us longer to type a named tuple on each call.
        self.grid = (
            raster.prefix_rows(scene.target),
            raster.prefix_rows(scene.obstacles),
            raster.clearance(scene.target | scene.obstacles),
            self.radius,
        )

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
        t = self._t
        return Footprint(raster.footprint_code(t.u0, t.sg, t.v, t.nv, x, y, theta, d, self.grid, early))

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
        t = self._t
        finite = np.isfinite(qs).all(axis=1)
        probes = self.gripper.probes
        if finite.all():
            return raster.footprint_codes(t.u0, t.sg, t.v, t.nv, qs, self.grid, early, probes)
        out = np.full(len(qs), np.int8(Footprint.OUT_OF_BOUNDS))
        out[finite] = raster.footprint_codes(t.u0, t.sg, t.v, t.nv, qs[finite], self.grid, early, probes)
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
        return self.code(q, early=True) == Footprint.FREE
