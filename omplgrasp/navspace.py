"""The free-cell bitmap of the navigation function's configuration space (:class:`CSpace`).

:func:`omplgrasp.navigation.free_cells` makes one at one opening, and
:func:`omplgrasp.navigation.layered_cells` one of a few openings (layers joined at
each pose); :class:`CSpace` says which cell holds a configuration, tests cells (a
lazy bitmap when first asked), finds the start's component and runs the wavefront.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .angles import lattice_angle
from .navcells import LazyCells, dense_wavefront, near_any
from .navwave import Wave, flood

__all__ = ["CSpace"]


@dataclass(frozen=True)
class CSpace:
    """The free-cell bitmap of ``(x, y, theta)`` at one opening.

    Attributes
    ----------
    free : (K, H', W') bool array
        ``free[k, j, i]``: every pose within the cell centred on
        ``(i * cell, j * cell, 2 pi k / K)`` is collision-free at ``opening``.
    cell : int
        Width of a cell (image cells).
    opening : float
        The opening ``d`` of the bitmap (cells).
    margin : float
        The growth of the footprint in the test (cells): the cell's half-diagonal and
        the angular sweep (whole cells), and the blocks' (cells wider than 1).
    lazy : LazyCells or None
        When set, ``free`` holds only the cells tested so far (the others count as
        blocked): :meth:`test` and :meth:`wave` test the cells they reach.
    openings : tuple of float
        Layered (:func:`omplgrasp.navlayers.layered_cells`): the openings of its
        layers, widest (``opening``) first; ``free`` is then ``(L K, H', W')``, layer
        ``l`` its rows ``l K ... l K + K - 1``, and a cell ``(l K + k, j, i)`` is joined
        to the cells of the next layers at the same pose.  Empty: one layer at ``opening``.
    """

    free: np.ndarray
    cell: int
    opening: float
    margin: float
    lazy: LazyCells | None = None
    openings: tuple[float, ...] = ()

    @property
    def layers(self) -> int:
        """``L``, the bitmap's openings (1 unless layered)."""
        return max(1, len(self.openings))

    @property
    def orientations(self) -> int:
        """``K``, the bitmap's orientations (per layer)."""
        return int(self.free.shape[0]) // self.layers

    def layer(self, d: np.ndarray | float) -> np.ndarray | int:
        """The layer of each opening ``d`` (cells): the one of the nearest opening."""
        if self.layers == 1:
            return np.zeros(np.shape(d), np.int64) if np.ndim(d) else 0
        ops = np.asarray(self.openings, float)
        out = np.argmin(np.abs(np.asarray(d, float)[..., None] - ops), axis=-1)
        return out if np.ndim(d) else int(out)

    def opening_of(self, kl: int) -> float:
        """The opening (cells) of the cells of row ``kl`` of :attr:`free`."""
        return float(self.openings[kl // self.orientations]) if self.openings else self.opening

    def neighbours(self, kl: int, j: int, i: int) -> list[tuple[int, int, int]]:
        """The neighbours ``(kl, j, i)`` on the bitmap of a cell: ``j + 1, j - 1, i + 1,
        i - 1, theta + 1, theta - 1`` (wrapping in its layer), then the next narrower
        and wider layer's cell at the same pose."""
        nk, hh, ww = self.orientations, self.free.shape[1], self.free.shape[2]
        base, k = kl - kl % nk, kl % nk
        out = [(kl, j + 1, i), (kl, j - 1, i), (kl, j, i + 1), (kl, j, i - 1)]
        out = [c for c in out if 0 <= c[1] < hh and 0 <= c[2] < ww]
        out += [(base + (k + 1) % nk, j, i), (base + (k - 1) % nk, j, i)]
        if kl + nk < self.free.shape[0]:
            out.append((kl + nk, j, i))
        if base > 0:
            out.append((kl - nk, j, i))
        return out

    def index(self, q: Sequence[float]) -> tuple[int, int, int]:
        """``(k, j, i)`` of the cell holding ``q``'s ``(x, y, theta)`` (layered: and ``d``).

        Parameters
        ----------
        q : sequence of float
            ``(x, y, theta, ...)`` (cells, radians); layered, ``(x, y, theta, d)``.

        Returns
        -------
        tuple of 3 int
            ``k`` wraps (layered: ``l K + k``, ``l`` the layer of ``d``); ``j`` and
            ``i`` may lie off the bitmap.
        """
        k = int(math.floor(q[2] * self.orientations / (2 * math.pi) + 0.5)) % self.orientations
        if self.layers > 1:
            k += self.layer(float(q[3])) * self.orientations
        return k, int(math.floor(q[1] / self.cell + 0.5)), int(math.floor(q[0] / self.cell + 0.5))

    def indices(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(k, j, i, inside)`` of the cells holding each row of ``poses``.

        Parameters
        ----------
        poses : (N, >= 3) array
            Rows ``(x, y, theta, ...)`` (cells, radians).

        Returns
        -------
        k, j, i : (N,) int64 arrays
            ``j`` and ``i`` clipped to the bitmap where ``inside`` is False.
        inside : (N,) bool array
        """
        poses = np.asarray(poses, float).reshape(len(poses), -1)
        _, hh, ww = self.free.shape
        kk = self.orientations
        k = np.floor(poses[:, 2] * kk / (2 * math.pi) + 0.5).astype(np.int64) % kk
        if self.layers > 1:
            k += self.layer(poses[:, 3]) * kk
        j = np.floor(poses[:, 1] / self.cell + 0.5).astype(np.int64)
        i = np.floor(poses[:, 0] / self.cell + 0.5).astype(np.int64)
        inside = (j >= 0) & (j < hh) & (i >= 0) & (i < ww)
        return k, np.clip(j, 0, hh - 1), np.clip(i, 0, ww - 1), inside

    def component(self, q: Sequence[float], reach: int = 2) -> np.ndarray:
        """The free cells joined to ``q``'s cell (or to the free cells near it).

        When ``q``'s cell is blocked (the bitmap is conservative), the free cells
        within ``reach`` cells of it seed the component instead.

        Parameters
        ----------
        q : sequence of float
            ``(x, y, theta, ...)`` (cells, radians).
        reach : int
            How far (cells) the seeds may lie from ``q``'s cell.

        Returns
        -------
        (K, H', W') bool array
        """
        _, hh, ww = self.free.shape
        kk = self.orientations
        k0, j0, i0 = self.index(q)
        for ring in range(reach + 1):
            r = np.arange(-ring, ring + 1)
            dk, dj, di = (a.ravel() for a in np.meshgrid(r, r, r, indexing="ij"))
            k, j, i = k0 - k0 % kk + (k0 + dk) % kk, j0 + dj, i0 + di
            ok = (j >= 0) & (j < hh) & (i >= 0) & (i < ww)
            k, j, i = k[ok], j[ok], i[ok]
            flat = np.ravel_multi_index((k, j, i), self.free.shape)
            seeds = flat[self.test(flat)]
            if len(seeds):
                if self.lazy is None:
                    return flood(self.free, seeds, self.orientations)
                return self.wave(seeds, np.zeros(len(seeds), np.int64)).dist1 > 0
        return np.zeros(self.free.shape, bool)

    def test(self, flat: np.ndarray) -> np.ndarray:
        """Whether each cell is free, testing it if the bitmap is lazy.

        Parameters
        ----------
        flat : (N,) int array
            Flat indices of cells of :attr:`free`.

        Returns
        -------
        (N,) bool array
        """
        flat = np.asarray(flat, np.int64)
        return self.free.reshape(-1)[flat] if self.lazy is None else self.lazy.test(flat)

    def wave(self, goals: np.ndarray, levels: np.ndarray, stop: int = -1, slack: int = 0) -> Wave:
        """:func:`wavefront` on this bitmap (if lazy, testing the cells it reaches).

        Parameters
        ----------
        goals, levels : (G,) int arrays
            As for :func:`wavefront`.
        stop, slack : int
            As for :func:`wavefront` (``stop`` -1: no early end).

        Returns
        -------
        Wave
            Its ``dist`` and ``level``, as :func:`wavefront` gives them, and its span.
        """
        goals = np.asarray(goals, np.int64)
        levels = np.asarray(levels, np.int64)
        order = np.argsort(levels, kind="stable")
        if self.lazy is None:
            return dense_wavefront(
                np.ascontiguousarray(self.free, np.bool_),
                goals[order],
                levels[order],
                stop,
                slack,
                self.orientations,
            )
        return self.lazy.wavefront(goals[order], levels[order], stop, slack)

    def near_free(self, poses: np.ndarray) -> np.ndarray:
        """Whether each pose's cell, or one next to it, is free (testing it if lazy).

        Next to: in x, y and theta (theta wrapping).

        Parameters
        ----------
        poses : (N, >= 3) array
            Rows ``(x, y, theta, ...)`` (cells, radians).

        Returns
        -------
        (N,) bool array
        """
        k, j, i, inside = self.indices(poses)
        if self.lazy is not None:
            return inside & self.lazy.near_free(k, j, i)
        return inside & near_any(self.free, k, j, i, self.orientations)

    @property
    def tested(self) -> int:
        """How many cells were tested (all, but for a lazy bitmap).

        Returns
        -------
        int
        """
        return int(self.free.size if self.lazy is None else self.lazy.tested.sum())

    def centre(self, k: int, j: int, i: int) -> np.ndarray:
        """The pose at the centre of a cell.

        Parameters
        ----------
        k, j, i : int
            The cell: orientation (layered: ``l K + k``), row and column.

        Returns
        -------
        (4,) float array
            ``(x, y, theta, opening)`` (cells, radians): the opening of its layer.
        """
        theta = lattice_angle(k % self.orientations, self.orientations)
        return np.array([i * self.cell, j * self.cell, theta, self.opening_of(k)], float)
