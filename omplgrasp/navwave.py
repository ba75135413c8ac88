"""The navigation function's waves as the wave writes them, and what they make.

:class:`Wave` holds a wavefront's distances and levels shifted by one, zero where the
wave did not reach (fresh zeroed memory is not written where the wave does not go:
a wave that ends near the start touches a small part of a large bitmap);
:func:`flood` is the start's component; :class:`Navigation` is the navigation
function of one problem (:func:`omplgrasp.navigation.build_navigation`), whose
values ``level * span + dist`` the guided potential reads cell by cell
(:mod:`omplgrasp.potential`) and :func:`nav_values` makes whole for a picture.
"""

from __future__ import annotations

import mmap
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, NamedTuple

import numba
import numpy as np

__all__ = [
    "zeroed",
    "neighbour",
    "layer_cell",
    "layer_neighbour",
    "Wave",
    "GoalCandidates",
    "flood",
    "Navigation",
    "nav_values",
    "nav_top",
]


def zeroed(shape: tuple[int, ...], dtype) -> np.ndarray:
    """A zeroed array on fresh memory of its own (a private anonymous map of small
    pages), made (zeroed by the system) only where first written or read.

    A wave reaches a part of a large bitmap: it pays for the pages it touches.  A
    private map, not the shared one ``mmap.mmap(-1, n)`` makes (shared memory, a
    costlier fault per page): the waves that fill their bitmap some 15 % sooner.
    Not huge pages (``np.zeros``, or ``MADV_HUGEPAGE``): twice as fast where the
    memory is reused, but a fresh huge page is dear at its first touch on a virtual
    machine (up to 40 times the wave's time on a 384 x 303 bitmap, 72 orientations).

    Returns
    -------
    ndarray
        C-contiguous, writable; its memory is freed with it.
    """
    dtype = np.dtype(dtype)
    size = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
    if size < mmap.PAGESIZE:
        return np.zeros(shape, dtype)
    private = getattr(mmap, "MAP_PRIVATE", 0) | getattr(mmap, "MAP_ANONYMOUS", 0)
    buf = mmap.mmap(-1, size, flags=private) if private else mmap.mmap(-1, size)
    return np.frombuffer(buf, dtype).reshape(shape)


@numba.njit(cache=True, nogil=True, inline="always")
def neighbour(c, m, k, j, i, kk, hh, ww):
    """Neighbour ``m`` (0-5: x - 1, x + 1, y - 1, y + 1, theta + 1, theta - 1, theta
    wrapping) of the flat cell ``c`` = ``(k, j, i)`` of a ``(kk, hh, ww)`` bitmap; -1
    off the bitmap."""
    plane = hh * ww
    if m == 0:
        return c - 1 if i > 0 else -1
    if m == 1:
        return c + 1 if i < ww - 1 else -1
    if m == 2:
        return c - ww if j > 0 else -1
    if m == 3:
        return c + ww if j < hh - 1 else -1
    if m == 4:
        return c + plane if k < kk - 1 else c - k * plane
    return c - plane if k > 0 else c + (kk - 1) * plane


@numba.njit(cache=True, nogil=True, inline="always")
def layer_neighbour(c, m, k, layer, j, i, nk, nl, hh, ww):
    """Neighbour ``m`` (0-7) of the flat cell ``c`` = ``(layer * nk + k, j, i)`` of a
    layered ``(nl * nk, hh, ww)`` bitmap: 0-5 as :func:`neighbour` within the layer
    (theta wrapping in it), 6 and 7 the next narrower and wider layer's cell at the
    same pose; -1 off the bitmap."""
    if m < 6:
        return neighbour(c, m, k, j, i, nk, hh, ww)
    if m == 6:
        return c + nk * hh * ww if layer < nl - 1 else -1
    return c - nk * hh * ww if layer > 0 else -1


@numba.njit(cache=True, nogil=True, inline="always")
def layer_cell(c, plane, ww, nk, nl):
    """``(k, layer, j, i)`` of the flat cell ``c`` of a layered ``(nl * nk, hh, ww)``
    bitmap (``plane = hh * ww``; ``k`` the orientation within the layer)."""
    k = c // plane
    r = c - k * plane
    j = r // ww
    layer = k // nk if nl > 1 else 0
    return k - layer * nk, layer, j, r - j * ww


@numba.njit(cache=True, nogil=True)
def _flood(free, kk, hh, ww, seeds, seen, nk):
    plane = hh * ww
    queue = np.empty(kk * plane, np.int64)
    tail = 0
    for s in seeds:
        if free[s] and not seen[s]:
            seen[s] = True
            queue[tail] = s
            tail += 1
    head = 0
    nl = kk // nk
    moves = 6 if nl == 1 else 8
    while head < tail:
        c = queue[head]
        head += 1
        k, layer, j, i = layer_cell(c, plane, ww, nk, nl)
        for m in range(moves):
            c2 = layer_neighbour(c, m, k, layer, j, i, nk, nl, hh, ww)
            if c2 >= 0 and free[c2] and not seen[c2]:
                seen[c2] = True
                queue[tail] = c2
                tail += 1


def flood(free: np.ndarray, seeds: np.ndarray, orientations: int = 0) -> np.ndarray:
    """The free cells of a ``(K, H, W)`` bitmap joined to free ``seeds`` (flat indices;
    6-connected, theta wrapping): the cells a wave from them reaches.  With
    ``orientations`` (a divisor of ``K``; 0: ``K``) the bitmap is layered
    (:func:`layer_neighbour`: 8-connected, theta wrapping within each layer)."""
    kk, hh, ww = free.shape
    flat = np.ascontiguousarray(free, np.bool_).reshape(-1)
    seen = zeroed(free.shape, bool)  # pages made only where the wave goes
    nk = int(orientations) or kk
    _flood(flat, kk, hh, ww, np.ascontiguousarray(seeds, np.int64), seen.reshape(-1), nk)
    return seen


class Wave(NamedTuple):
    """A wavefront's result as the wave wrote it: zero where it did not reach (fresh
    zeroed memory is not written where the wave does not go)."""

    #: ``(K, H, W)`` int32: the distance to the nearest goal of the cell's level, plus 1
    #: (0: unreached)
    dist1: np.ndarray
    #: ``(K, H, W)`` int32: the best level of a goal joined to the cell, plus 1 (0: none)
    level1: np.ndarray
    #: the largest distance reached plus one (1 when none)
    span: int
    #: how many cells it reached
    reached: int

    @property
    def dist(self) -> np.ndarray:
        """``(K, H, W)`` int32: the distance (-1: unreached)."""
        return self.dist1 - 1

    @property
    def level(self) -> np.ndarray:
        """``(K, H, W)`` int32: the level (-1: none)."""
        return self.level1 - 1


@numba.njit(cache=True, nogil=True)
def _values(dist, level, levels):
    span = 1
    for n in range(dist.shape[0]):
        span = max(span, dist[n] + 1)
    out = np.empty(dist.shape[0])
    for n in range(dist.shape[0]):
        out[n] = level[n] * float(span) + dist[n] if level[n] >= 0 else (levels + 1) * float(span)
    return out


@numba.njit(cache=True, nogil=True)
def _top(dist, level, levels, span):
    best = -1.0
    for n in range(dist.shape[0]):
        if level[n] < 0:
            return (levels + 1) * float(span)  # the largest value there is
        best = max(best, level[n] * float(span) + dist[n])
    return best


def nav_top(dist: np.ndarray, level: np.ndarray, levels: int, span: int) -> float:
    """The largest of :func:`nav_values` (without making them): ``(levels + 1) * span``
    when a cell is unreached."""
    d = np.ascontiguousarray(dist, np.int32).reshape(-1)
    lv = np.ascontiguousarray(level, np.int32).reshape(-1)
    return float(_top(d, lv, int(levels), int(span)))


def nav_values(dist: np.ndarray, level: np.ndarray, levels: int) -> np.ndarray:
    """The navigation function's values ``level * span + dist`` (``span`` the largest
    distance plus one); ``(levels + 1) * span`` where no goal is joined.

    Parameters
    ----------
    dist, level : int32 arrays of one shape
        :func:`omplgrasp.navigation.wavefront`'s.
    levels : int
        How many rank levels there are.

    Returns
    -------
    float64 array of the same shape
    """
    d = np.ascontiguousarray(dist, np.int32).reshape(-1)
    lv = np.ascontiguousarray(level, np.int32).reshape(-1)
    return _values(d, lv, int(levels)).reshape(np.shape(dist))


class GoalCandidates(Sequence):
    """The candidates each goal cell reaches, best first (a list per goal id), the
    motions of the pairs left to test tested when a goal's list is first asked for.

    Parameters
    ----------
    known : list of list of int
        Per goal: the candidates whose motion is known free.
    later : list of list of int
        Per goal: the pairs (indices into ``owners``) not tested yet.
    owners : (P,) int array
        The candidate of each pair.
    test : callable
        Pairs (an int array) -> whether each one's motion is free.
    """

    def __init__(self, known: list[list[int]], later: list[list[int]], owners: np.ndarray, test):
        self._known, self._later, self._owners, self._test = known, later, owners, test

    def __len__(self) -> int:
        return len(self._known)

    def __getitem__(self, goal):
        if isinstance(goal, slice):
            return [self[g] for g in range(len(self))[goal]]
        lst, todo = self._known[goal], self._later[goal]
        if todo:
            pairs = np.array(todo, np.int64)
            lst.extend(self._owners[pairs[self._test(pairs)]].tolist())
            todo.clear()
            lst.sort()  # candidates are ranked: the lowest index is the best
        return lst


@dataclass(eq=False)
class Navigation:
    """The navigation function of one problem, and what it covered.

    Attributes
    ----------
    space : omplgrasp.navigation.CSpace
        The free-cell bitmap.
    wave : Wave
        :meth:`CSpace.wave` of the goal cells (:attr:`dist`, :attr:`level`): the value
        of a cell is ``level * span + dist``, of an unreached one ``(levels + 1) *
        span`` (:attr:`value`; the guided potential reads it cell by cell).
    goal_cells : (G,) int64 array
        The goal cells (flat indices), sorted.
    goal_ids : (G,) int32 array
        Their goal ids (indices into ``goal_candidates``; :attr:`goal`).
    goal_candidates : list of list of int, or GoalCandidates
        The candidates (indices into ``candidates``) each goal cell reaches, best first
        (:class:`GoalCandidates`: the lists made when first asked for).
    candidates : list
        The enumeration's stable grasps (:class:`omplgrasp.candidates.Candidate`), ranked.
    scores : (L,) float array
        The rank score (focus distance, cells) of each level.
    covered : str
        What the enumeration and the bitmap covered, in words.
    seconds : dict
        Seconds of each part of the build (``free_cells``, ``goals``, ``wavefront``).
    keys : (L,) float array or None
        The rank key (lower is better) of each level, when the levels are those of
        ``(key, focus distance)`` (``quality.rank``); None: focus distance alone.
    """

    space: Any  # omplgrasp.navigation.CSpace (which imports this module)
    wave: Wave
    goal_cells: np.ndarray
    goal_ids: np.ndarray
    goal_candidates: Sequence[list[int]]
    candidates: list
    scores: np.ndarray
    covered: str
    seconds: dict = field(default_factory=dict)
    keys: np.ndarray | None = None

    @cached_property
    def dist(self) -> np.ndarray:
        """``(K, H', W')`` int32: :func:`wavefront`'s ``dist`` of the goal cells (-1: unreached)."""
        return self.wave.dist

    @cached_property
    def level(self) -> np.ndarray:
        """``(K, H', W')`` int32: :func:`wavefront`'s ``level`` (-1: none)."""
        return self.wave.level

    @property
    def span(self) -> int:
        """The largest distance plus one."""
        return self.wave.span

    @cached_property
    def goal(self) -> np.ndarray:
        """``(K, H', W')`` int32: the goal id of a goal cell, else -1."""
        out = np.full(self.space.free.shape, -1, np.int32)
        out.reshape(-1)[self.goal_cells] = self.goal_ids
        return out

    @cached_property
    def value(self) -> np.ndarray:
        """``(K, H', W')`` float64: ``level * span + dist``; unreached cells ``(levels + 1) * span``."""
        return nav_values(self.dist, self.level, len(self.scores))

    @property
    def top(self) -> float:
        """The largest value of a cell (:attr:`value`'s maximum)."""
        if self.wave.reached < self.space.free.size:
            return (len(self.scores) + 1) * float(self.span)  # an unreached cell's
        return nav_top(self.dist, self.level, len(self.scores), self.span)

    def start_level(self, q: Sequence[float]) -> int:
        """The best level reachable from ``q``.

        Parameters
        ----------
        q : sequence of float
            ``(x, y, theta, ...)`` (cells, radians).

        Returns
        -------
        int
            The best level of ``q``'s cell, or of the free cells around it (the
            start may lie in a blocked cell of a conservative bitmap); -1: none.
        """
        k, j, i = self.space.index(q)
        level1 = self.wave.level1  # the level + 1 (0: none)
        _, hh, ww = level1.shape
        kk = self.space.orientations  # (layered: theta wraps in the layer of q's opening)
        base = k - k % kk
        best = -1
        for ring in range(0, 3):
            for dk in range(-ring, ring + 1):
                for dj in range(-ring, ring + 1):
                    for di in range(-ring, ring + 1):
                        j2, i2 = j + dj, i + di
                        if 0 <= j2 < hh and 0 <= i2 < ww:
                            lv = int(level1[base + (k + dk) % kk, j2, i2]) - 1
                            if lv >= 0 and (best < 0 or lv < best):
                                best = lv
            if best >= 0:
                return best
        return best

    def best_reachable(self, q: Sequence[float]) -> float | None:
        """The focus distance of the best grasp (first by :attr:`keys` where set) reachable from
        ``q`` on this bitmap.

        Parameters
        ----------
        q : sequence of float
            ``(x, y, theta, ...)`` (cells, radians).

        Returns
        -------
        float or None
            Cells; None when no goal is joined to ``q``.
        """
        lv = self.start_level(q)
        return None if lv < 0 else float(self.scores[lv])

    def best_key(self, q: Sequence[float]) -> float | None:
        """The rank key (:attr:`keys`) of the best grasp reachable from ``q``: None
        when no goal is joined to ``q`` or the levels are of focus distance alone."""
        lv = self.start_level(q)
        return None if lv < 0 or self.keys is None else float(self.keys[lv])
