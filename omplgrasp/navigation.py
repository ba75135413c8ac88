"""A numerical navigation function in the gripper's configuration space (NF1).

Barraquand and Latombe's NF1 (Latombe, *Robot Motion Planning*, 1991, ch. 7):
on a bitmap of the free cells of a discretised configuration space, the value
of a cell is the length (in cells) of the shortest chain of free neighbouring
cells from it to a goal cell; cells with no such chain have none.  Descending
it from any cell of a goal's component reaches a goal: it has no local
minimum other than the goals.

Here the space is ``(x, y, theta)`` at one opening ``d`` (the transit opening,
``max_opening``): ``K`` orientations ``theta_k = 2 pi k / K`` and square cells
``cell`` image cells wide centred on ``(i * cell, j * cell)``, 6-connected,
``theta`` wrapping.  A cell is *free* when every pose in it (its square times
its angular interval) is collision-free: the footprint's convex parts at the
cell's centre, grown by the cell's half-diagonal plus the angular sweep
(``cell / sqrt 2 + R * pi / K``, ``R`` the footprint's radius), hold no
occupied or off-grid cell centre (FFT correlations of the occupancy grid with
the grown footprint, :func:`scipy.fft.rfft2`, read at the cells' centres only;
:mod:`omplgrasp.navcells` holds the same test compiled per cell).  Two neighbouring
free cells are then joined by a free straight motion between any of their
poses, so a chain of free cells is a free path; a blocked cell proves nothing
(the bitmap is conservative).

The goals are cells from which a pre-grasp of a stable grasp is reached by
one free straight motion (checked exactly), each seeded with the rank of its
grasp: the value is ``rank level * span + NF1 distance`` (``span`` the largest
distance plus one), so the descent from the start leads to the best grasp of
the start's component, and that component says which grasp is the best one
reachable on this bitmap.  Given the start, the wave ends a few cells past it
(:func:`wavefront`'s ``stop``): the cells farther from every goal stay unreached.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from . import motion
from .angles import lattice_angle, wrap
from .gripper import Gripper
from .navcells import LazyCells, cell_tables, dense_wavefront, footprint_masks, near_any, padded_blocks
from .navwave import Navigation, Wave, flood, zeroed

__all__ = ["CSpace", "Navigation", "free_cells", "wavefront", "build_navigation"]

#: Added to the growth of the footprint (cells): keeps rounding off the boundary.
MARGIN_EPS = 1e-6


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
    """

    free: np.ndarray
    cell: int
    opening: float
    margin: float
    lazy: LazyCells | None = None

    @property
    def orientations(self) -> int:
        """``K``, the bitmap's orientations."""
        return int(self.free.shape[0])

    def index(self, q: Sequence[float]) -> tuple[int, int, int]:
        """``(k, j, i)`` of the cell holding ``q``'s ``(x, y, theta)``.

        Parameters
        ----------
        q : sequence of float
            ``(x, y, theta, ...)`` (cells, radians).

        Returns
        -------
        tuple of 3 int
            ``k`` wraps; ``j`` and ``i`` may lie off the bitmap.
        """
        k = int(math.floor(q[2] * self.orientations / (2 * math.pi) + 0.5)) % self.orientations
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
        kk, hh, ww = self.free.shape
        k = np.floor(poses[:, 2] * kk / (2 * math.pi) + 0.5).astype(np.int64) % kk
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
        kk, hh, ww = self.free.shape
        k0, j0, i0 = self.index(q)
        for ring in range(reach + 1):
            r = np.arange(-ring, ring + 1)
            dk, dj, di = (a.ravel() for a in np.meshgrid(r, r, r, indexing="ij"))
            k, j, i = (k0 + dk) % kk, j0 + dj, i0 + di
            ok = (j >= 0) & (j < hh) & (i >= 0) & (i < ww)
            k, j, i = k[ok], j[ok], i[ok]
            flat = np.ravel_multi_index((k, j, i), self.free.shape)
            seeds = flat[self.test(flat)]
            if len(seeds):
                if self.lazy is None:
                    return flood(self.free, seeds)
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
                np.ascontiguousarray(self.free, np.bool_), goals[order], levels[order], stop, slack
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
        return inside & near_any(self.free, k, j, i)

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
            The cell: orientation, row and column.

        Returns
        -------
        (4,) float array
            ``(x, y, theta, opening)`` (cells, radians).
        """
        theta = lattice_angle(k, self.orientations)
        return np.array([i * self.cell, j * self.cell, theta, self.opening], float)


def free_cells(
    occupied: np.ndarray,
    gripper: Gripper,
    *,
    orientations: int,
    cell: int = 1,
    opening: float | None = None,
    whole_cells: bool = True,
    lazy: bool = False,
) -> CSpace:
    """The conservative free-cell bitmap of ``(x, y, theta)`` at one opening.

    Parameters
    ----------
    occupied : (H, W) bool array
        Target and obstacle cells.
    gripper : Gripper
        Its footprint (fingers and palm).
    orientations : int
        ``K``: orientations ``2 pi k / K`` (radians).
    cell : int
        Width of a bitmap cell (image cells).
    opening : float, optional
        The opening ``d`` (cells); default ``gripper.max_opening``.
    whole_cells : bool
        True: a cell is free when every pose in it is (the footprint grown by
        the cell's half-diagonal and the angular sweep); False: when the pose at
        its centre is (no growth: narrow passages stay open, but two free
        neighbours need not be joined by a free motion).
    lazy : bool
        True: test no cell yet (:class:`~omplgrasp.navcells.LazyCells`: the
        component and the wavefront test the cells they reach, the same test
        compiled per cell); False: every cell, one FFT correlation per orientation.

    Returns
    -------
    CSpace
        ``free[k, j, i]`` only where no pose of the cell (or, without
        ``whole_cells``, its centre pose) collides or leaves the grid.
    """
    occupied = np.asarray(occupied, bool)
    d = float(gripper.max_opening if opening is None else opening)
    k = int(orientations)
    cell = int(cell)
    radius = float(gripper.radius)
    grow = MARGIN_EPS
    if whole_cells:
        grow += cell / math.sqrt(2.0) + 2.0 * radius * math.sin(math.pi / (2 * k))
    if lazy:
        tables, reach = cell_tables(
            occupied, gripper, orientations=k, cell=cell, opening=d, grow=grow, whole_cells=whole_cells
        )
        cells = LazyCells(tables)
        return CSpace(cells.free, cell, d, reach, cells)
    h, w = occupied.shape
    # Blocks of b x b image cells, block (J, I) holding rows J * b - b // 2 ... (so the
    # centre (I * b, J * b) lies in it): a block is occupied when one of its cells is, or
    # lies off the grid; a block whose square meets the grown footprint is within
    # grow + (b // 2) * sqrt 2 of it at the block's centre.  Whole cells are tested on
    # blocks of the cell's width; centre poses exactly, on blocks of one cell.
    b = cell if whole_cells else 1
    sub = cell // b
    hb = int(math.ceil((radius + grow) / b)) + 2  # kernel half-width (blocks)
    blocks = padded_blocks(occupied, b, hb)
    reach = grow + (b // 2) * math.sqrt(2.0)
    # hits(x) = sum over the kernel's offsets a of blocks(x + a), read at the cells' centres
    # x = hb + j * sub only: a sum over the sub^2 phases p of correlations of blocks[p::sub]
    # with kernel[p::sub] (one inverse FFT of 1/sub^2 the size per orientation); the padding
    # keeps every offset of a kept x inside, so nothing wraps.  Single precision: a count
    # of at most the kernel's cells, read against 0.5, rounds far below that (the tests
    # check the bitmap cell for cell against the exact per-cell test).
    import scipy.fft as sp_fft  # here: a plan that builds no guide does not import scipy

    n = 2 * hb + 1
    span = -(-n // sub)  # the phases' kernel width
    fft_shape = tuple(sp_fft.next_fast_len(-(-m // sub), real=True) for m in blocks.shape)
    phases = [(py, px) for py in range(sub) for px in range(sub)]
    hh, ww = (h - 1) // cell + 1, (w - 1) // cell + 1
    grids = [blocks]
    # theta + pi: the mask turned half a turn (footprint_masks) on the grid turned half a
    # turn about the middle of the cells' centres, read turned back (one kernel transform
    # for both; blocks of one cell: whole blocks map onto whole blocks)
    pairs = b == 1 and k % 2 == 0
    if pairs:
        ry, rx = 2 * hb + (hh - 1) * sub, 2 * hb + (ww - 1) * sub  # the last rows read
        turned = np.ones_like(blocks)
        turned[: ry + 1, : rx + 1] = blocks[ry::-1, rx::-1]
        grids.append(turned)
    spectra = [
        [sp_fft.rfft2(g[py::sub, px::sub].astype(np.float32), fft_shape) for py, px in phases] for g in grids
    ]
    masks = footprint_masks(gripper, k, d, reach, hb, b)
    grid = np.zeros((span * sub, span * sub), np.float32)
    free = zeroed((k, hh, ww), bool)  # (not huge pages: every cell is written once)
    for kk in range(k // 2 if pairs else k):
        grid[:n, :n] = masks[kk]
        kernels = []
        for py, px in phases:
            kernel = grid[py::sub, px::sub][::-1, ::-1]  # flipped: a correlation
            # rfft2 of the kernel zero-padded to fft_shape, the rows' pass on its rows only
            kernels.append(sp_fft.fft(sp_fft.rfft(kernel, n=fft_shape[1], axis=1), n=fft_shape[0], axis=0))
        for g, occupancy in enumerate(spectra):
            total = sum(o * kern for o, kern in zip(occupancy, kernels))
            # irfft2, the rows' pass on the rows read only: the flipped kernel's origin sits
            # at (span - 1, span - 1), so cell j is read at j + span - 1
            cols = sp_fft.ifft(total, axis=0)[span - 1 : span - 1 + hh]
            hits = sp_fft.irfft(cols, n=fft_shape[1], axis=1)[:, span - 1 : span - 1 + ww]
            if g == 0:
                free[kk] = hits < 0.5
            else:
                free[kk + k // 2] = (hits < 0.5)[::-1, ::-1]
    return CSpace(free, cell, d, reach)


def wavefront(
    free: np.ndarray, goals: np.ndarray, levels: np.ndarray, stop: int = -1, slack: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """NF1 from goal cells of rank levels, the lowest level first.

    Each level's wave spreads over the cells no better level reached.  With a
    ``stop`` cell (flat index) the wave ends once every cell within ``slack`` of
    ``stop``'s distance is settled (``stop``'s level is the best one joined to it;
    the farther cells and the worse levels stay unreached).

    Parameters
    ----------
    free : (K, H, W) bool array
        The free cells; 6-connected, the first axis (theta) wrapping.
    goals : (G,) int array
        Flat indices of the goal cells (blocked ones are ignored).
    levels : (G,) int array
        The rank level of each goal (lower is better).
    stop : int
        A cell (flat index) past which the wave ends; -1: none.
    slack : int
        How far (cells) past ``stop``'s distance the wave still settles cells.

    Returns
    -------
    dist : (K, H, W) int32 array
        Cells from the nearest goal of the cell's level (-1: no goal reached it).
    level : (K, H, W) int32 array
        The best level of a goal joined to the cell (-1: none).
    """
    wave = CSpace(np.asarray(free, bool), 1, 0.0, 0.0).wave(goals, levels, stop, slack)
    return wave.dist, wave.level


def _goal_cells(space: CSpace, fargs, pregrasps: np.ndarray, reach: int) -> tuple[np.ndarray, np.ndarray]:
    """``(flat cells, candidates)``: the free cells within ``reach`` cells of each
    pre-grasp whose centre pose reaches it by one free straight motion."""
    kk, hh, ww = space.free.shape
    n = len(pregrasps)
    if n == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    r = np.arange(-reach, reach + 1)
    dk, dj, di = (a.ravel() for a in np.meshgrid(r, r, r, indexing="ij"))
    k0 = np.floor(pregrasps[:, 2] * kk / (2 * math.pi) + 0.5).astype(np.int64)
    j0 = np.floor(pregrasps[:, 1] / space.cell + 0.5).astype(np.int64)
    i0 = np.floor(pregrasps[:, 0] / space.cell + 0.5).astype(np.int64)
    k = (k0[:, None] + dk) % kk
    j = j0[:, None] + dj
    i = i0[:, None] + di
    cand = np.repeat(np.arange(n), len(dk)).reshape(n, -1)
    inside = (j >= 0) & (j < hh) & (i >= 0) & (i < ww)
    k, j, i, cand = k[inside], j[inside], i[inside], cand[inside]
    free = space.test((k * hh + j) * ww + i)
    k, j, i, cand = k[free], j[free], i[free], cand[free]
    if len(k) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    theta = wrap(2 * math.pi * k / kk)
    starts = np.column_stack([i * space.cell, j * space.cell, theta, np.full(len(k), space.opening)])
    ok = motion.motions_free(*fargs, starts.astype(float), np.ascontiguousarray(pregrasps[cand], float))
    return ((k * hh + j) * ww + i)[ok], cand[ok]


def build_navigation(
    occupied: np.ndarray,
    gripper: Gripper,
    candidates: list,
    fargs: tuple,
    *,
    orientations: int,
    cell: int,
    whole_cells: bool = True,
    enumeration: str = "",
    space: CSpace | None = None,
    start: Sequence[float] | None = None,
    slack: int = 0,
    rank: Callable[[np.ndarray], np.ndarray] | None = None,
) -> Navigation:
    """The navigation function to the pre-grasps of ``candidates``.

    Parameters
    ----------
    occupied : (H, W) bool array
        Target and obstacle cells.
    gripper : Gripper
        The footprint.
    candidates : list of Candidate
        Stable grasps and their pre-grasps, ranked best first (their focus
        distances are the rank scores).
    fargs : tuple
        The exact motion test's arguments (footprint templates and grid, as
        :attr:`SearchContext.motion_args <omplgrasp.planners.context.SearchContext.motion_args>` gives).
    orientations, cell : int
        The bitmap's ``K`` and cell width (image cells).
    whole_cells : bool
        As for :func:`free_cells`.
    enumeration : str
        What the enumeration covered, for :attr:`Navigation.covered`.
    space : CSpace, optional
        The free-cell bitmap, if built already (else :func:`free_cells` of the
        other arguments).
    start : sequence of float, optional
        When the cell of ``start`` is free: the wave ends ``slack``
        cells beyond it (:meth:`CSpace.wave`); the start's level is the same.
    slack : int
        How far (cells) beyond the start the wave settles the start's level.
    rank : callable, optional
        The rank keys (lower is better) of the candidates of the given indices (an
        int array): the goals' levels are those of ``(key, focus distance)``, best
        first (:attr:`Navigation.keys`); None: focus distance alone.

    Returns
    -------
    Navigation
    """
    t0 = time.perf_counter()
    if space is None:
        space = free_cells(occupied, gripper, orientations=orientations, cell=cell, whole_cells=whole_cells)
    t1 = time.perf_counter()
    scores = np.unique([c.focus_distance for c in candidates]) if candidates else np.zeros(0)
    pre = np.array([c.pregrasp for c in candidates], float).reshape(-1, 4)
    cells, owners = _goal_cells(space, fargs, pre, reach=1)
    goal_of: dict[int, int] = {}  # goal cell -> goal id, in the order of first appearance
    goal_candidates: list[list[int]] = []
    for flat, c in zip(cells.tolist(), owners.tolist()):
        if flat not in goal_of:
            goal_of[flat] = len(goal_candidates)
            goal_candidates.append([])
        goal_candidates[goal_of[flat]].append(c)
    goal_cells = np.array(sorted(goal_of), np.int64)
    goal_ids = np.array([goal_of[c] for c in goal_cells.tolist()], np.int32)
    for lst in goal_candidates:
        lst.sort()  # candidates are ranked: the lowest index is the best
    focus = np.array([c.focus_distance for c in candidates], float)
    keys = None
    if rank is None:
        lv = np.searchsorted(scores, focus[owners]).astype(np.int64)
    else:  # levels of (key, focus distance), lexicographic: only the goals' candidates measured
        used = np.unique(owners)
        key = np.asarray(rank(used), float).reshape(-1)
        pairs, inverse = np.unique(np.column_stack([key, focus[used]]), axis=0, return_inverse=True)
        keys, scores = pairs[:, 0].copy(), pairs[:, 1].copy()
        level_of = np.zeros(len(candidates), np.int64)
        level_of[used] = inverse.reshape(-1)
        lv = level_of[owners]
    t2 = time.perf_counter()
    stop = -1
    if start is not None:
        k0, j0, i0 = space.index(start)
        kk, hh, ww = space.free.shape
        if 0 <= j0 < hh and 0 <= i0 < ww and space.test([(k0 * hh + j0) * ww + i0])[0]:
            stop = (k0 * hh + j0) * ww + i0
    wave = space.wave(cells, lv, stop, slack)
    t3 = time.perf_counter()
    n_free = np.count_nonzero(space.free)
    covered = (
        f"{space.orientations} orientations, cells of {space.cell} px, opening {space.opening:g} "
        f"(footprint grown by {space.margin:.2f}), {n_free} of {space.free.size} cells free"
        + (f" (of {space.tested} tested)" if space.lazy is not None else "")
        + ", "
        f"{len(goal_candidates)} goal cells of {len(candidates)} stable grasps"
        + (f" ({enumeration})" if enumeration else "")
    )
    return Navigation(
        space,
        wave,
        goal_cells,
        goal_ids,
        goal_candidates,
        list(candidates),
        scores,
        covered,
        {"free_cells": t1 - t0, "goals": t2 - t1, "wavefront": t3 - t2},
        keys,
    )
