"""A numerical navigation function in the gripper's configuration space (NF1).

Barraquand and Latombe's NF1 (Latombe, *Robot Motion Planning*, 1991, ch. 7):
on a bitmap of the free cells of a discretised configuration space, the value
of a cell is the length (in cells) of the shortest chain of free neighbouring
cells from it to a goal cell; cells with no such chain have none.  Descending
it from any cell of a goal's component reaches a goal: it has no local
minimum other than the goals.

Here the space is ``(x, y, theta)`` at one opening ``d`` (the transit opening,
``max_opening``), or layered at a few (:func:`layered_cells`: a layer per opening,
each cell joined to the same pose's cells of the next wider and narrower layers,
where the fingers move between the two freely): ``K`` orientations ``theta_k = 2 pi k / K`` and square cells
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

import numpy as np

from . import motion
from .angles import wrap
from .gripper import Gripper
from .navcells import LazyCells, cell_tables, footprint_masks, padded_blocks
from .navspace import CSpace
from .navwave import GoalCandidates, Navigation, zeroed

__all__ = [
    "CSpace",
    "Navigation",
    "free_cells",
    "layer_openings",
    "layered_cells",
    "wavefront",
    "build_navigation",
]

#: Added to the growth of the footprint (cells): keeps rounding off the boundary.
MARGIN_EPS = 1e-6

#: The goal cells' motions are tested this many candidates at a time (:func:`_first_goals`).
GOAL_BLOCK = 8


def free_cells(
    occupied: np.ndarray,
    gripper: Gripper,
    *,
    orientations: int,
    cell: int = 1,
    opening: float | None = None,
    whole_cells: bool = True,
    lazy: bool = False,
    sweep: float | None = None,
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
    sweep : float, optional
        Test the footprint swept from ``opening`` to this opening instead (each
        convex part's hull at the two: :func:`~omplgrasp.navcells.footprint_mask`), so
        that a free cell's poses also change their opening to ``sweep`` freely.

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
        if sweep is not None:
            raise ValueError("free_cells: a lazy bitmap has no sweep")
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
    masks = footprint_masks(gripper, k, d, reach, hb, b, sweep)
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


def layer_openings(gripper: Gripper) -> np.ndarray:
    """The openings of a layered bitmap (:func:`layered_cells`), widest first.

    From ``max_opening`` down to the enumeration's narrowest (a third of it, at least
    ``min_opening``: :func:`~omplgrasp.candidates.lattice`'s openings), evenly, adjacent
    ones at most ``finger_thickness`` apart.

    Parameters
    ----------
    gripper : Gripper

    Returns
    -------
    (L,) float array
        Cells; one opening when the range is empty.
    """
    hi, lo = float(gripper.max_opening), max(float(gripper.min_opening), float(gripper.max_opening) / 3)
    if hi - lo <= 1e-9:
        return np.array([hi])
    return np.linspace(hi, lo, int(math.ceil((hi - lo) / float(gripper.finger_thickness) - 1e-9)) + 1)


def layered_cells(
    occupied: np.ndarray,
    gripper: Gripper,
    *,
    orientations: int,
    cell: int = 1,
    openings: Sequence[float],
    whole_cells: bool = True,
    first: CSpace | None = None,
) -> CSpace:
    """The conservative free-cell bitmap of ``(x, y, theta)`` at a few openings, a layer each.

    Layer ``l`` holds :func:`free_cells`' cells at ``openings[l]``; a free cell and the
    free cell of the next layer at the same pose are neighbours: the opening changes
    between the two freely.  With the default fingers (rectangles ``finger_thickness``
    wide) adjacent openings at most twice that apart make it so: a finger moving between
    them stays within its two places, and both are free.  With a ``finger_polygon``
    each narrower layer's footprint is swept to the wider one's opening
    (``free_cells(sweep=...)``): its free cells' opening changes are free themselves.

    Parameters
    ----------
    occupied, gripper, orientations, cell, whole_cells
        As for :func:`free_cells`.
    openings : sequence of float
        The layers' openings, widest first (:func:`layer_openings`).
    first : CSpace, optional
        The layers of the first openings, if built already (of the same other
        arguments): one layer at ``openings[0]``, or layered at the first ``m``.

    Returns
    -------
    CSpace
        Layered (:attr:`CSpace.openings`); one opening: a bitmap of one layer.
    """
    ops = [float(d) for d in openings]
    gaps = np.diff(ops)
    if np.any(gaps >= 0):
        raise ValueError("layered_cells: openings must decrease")
    rect = gripper.finger_polygon is None
    if rect and np.any(-gaps > 2.0 * float(gripper.finger_thickness)):
        raise ValueError("layered_cells: adjacent openings more than two finger thicknesses apart")
    args = dict(orientations=orientations, cell=cell, whole_cells=whole_cells)
    have = () if first is None or first.lazy is not None else tuple(first.openings or (first.opening,))
    if not have or have != tuple(ops[: len(have)]):
        first, have = free_cells(occupied, gripper, opening=ops[0], **args), (ops[0],)
    if len(ops) == len(have):
        return first
    spaces = [first]
    for wide, d in zip(ops[len(have) - 1 :], ops[len(have) :]):
        spaces.append(free_cells(occupied, gripper, opening=d, sweep=None if rect else wide, **args))
    free = np.concatenate([sp.free for sp in spaces])
    return CSpace(free, first.cell, ops[0], max(sp.margin for sp in spaces), None, tuple(ops))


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


def _goal_pairs(
    space: CSpace, pregrasps: np.ndarray, reach: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(flat cells, candidates, centre poses)``: the free cells within ``reach`` cells of
    each pre-grasp, by pre-grasp (the goal cells where their motion is free)."""
    _, hh, ww = space.free.shape
    kk = space.orientations
    n = len(pregrasps)
    none = np.zeros(0, np.int64)
    if n == 0:
        return none, none, np.zeros((0, 4))
    r = np.arange(-reach, reach + 1)
    dk, dj, di = (a.ravel() for a in np.meshgrid(r, r, r, indexing="ij"))
    k0 = np.floor(pregrasps[:, 2] * kk / (2 * math.pi) + 0.5).astype(np.int64)
    j0 = np.floor(pregrasps[:, 1] / space.cell + 0.5).astype(np.int64)
    i0 = np.floor(pregrasps[:, 0] / space.cell + 0.5).astype(np.int64)
    base = space.layer(pregrasps[:, 3]) * kk  # the layer of each pre-grasp's opening
    k = (k0[:, None] + dk) % kk + base[:, None]
    j = j0[:, None] + dj
    i = i0[:, None] + di
    cand = np.repeat(np.arange(n), len(dk)).reshape(n, -1)
    inside = (j >= 0) & (j < hh) & (i >= 0) & (i < ww)
    k, j, i, cand = k[inside], j[inside], i[inside], cand[inside]
    free = space.test((k * hh + j) * ww + i)
    k, j, i, cand = k[free], j[free], i[free], cand[free]
    theta = wrap(2 * math.pi * (k % kk) / kk)
    ops = np.asarray(space.openings or (space.opening,), float)
    starts = (
        np.column_stack([i * space.cell, j * space.cell, theta, ops[k // kk]]).astype(float).reshape(-1, 4)
    )
    return (k * hh + j) * ww + i, cand, starts


def _goal_cells(space: CSpace, fargs, pregrasps: np.ndarray, reach: int) -> tuple[np.ndarray, np.ndarray]:
    """``(flat cells, candidates)``: the free cells within ``reach`` cells of each
    pre-grasp whose centre pose reaches it by one free straight motion."""
    cells, cand, starts = _goal_pairs(space, pregrasps, reach)
    if len(cells) == 0:
        return cells, cand
    ok = motion.motions_free(*fargs, starts, np.ascontiguousarray(pregrasps[cand], float))
    return cells[ok], cand[ok]


def _first_goals(fargs, pregrasps: np.ndarray, cells: np.ndarray, cand: np.ndarray, starts: np.ndarray):
    """The goal cells in the order of their first free pair (pairs in candidate order), the
    candidate of that pair, and the cells' candidates, whose other pairs are tested when
    first asked for (:class:`~omplgrasp.navwave.GoalCandidates`).

    A pair whose cell is a goal cell already does not change the wave (the goals are
    seeded by level, and a candidate's level grows with its index): it is tested only
    when its cell's candidates are asked for (the guide asks at the goal cells it reaches)."""
    pre = np.ascontiguousarray(pregrasps, float)

    def test(pairs: np.ndarray) -> np.ndarray:
        return motion.motions_free(*fargs, starts[pairs], pre[cand[pairs]])

    goal_of: dict[int, int] = {}
    known: list[list[int]] = []
    later: list[list[int]] = []
    bounds = (
        np.searchsorted(cand, np.arange(0, int(cand[-1]) + 1 + GOAL_BLOCK, GOAL_BLOCK)) if len(cand) else [0]
    )
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        flat = cells[lo:hi].tolist()
        new = [n for n, f in enumerate(flat) if f not in goal_of]
        for n, f in enumerate(flat):
            if f in goal_of:
                later[goal_of[f]].append(lo + n)
        if not new:
            continue
        for n, ok in zip(new, test(lo + np.array(new, np.int64)).tolist()):
            if not ok:
                continue
            f = flat[n]
            if f not in goal_of:
                goal_of[f] = len(known)
                known.append([])
                later.append([])
            known[goal_of[f]].append(int(cand[lo + n]))
    first = np.array([lst[0] for lst in known], np.int64)
    return np.array(list(goal_of), np.int64), first, GoalCandidates(known, later, cand, test)


def _levels(candidates: list, focus: np.ndarray, owners: np.ndarray, rank) -> tuple:
    """``(level of each owner, focus distance of each level, rank key of each level or
    None)``: the goals' levels, best first, of (focus distance, overlap in whole cells,
    the larger first), or with ``rank`` of (rank key, focus distance)."""
    if rank is None:
        overlap = -np.round([c.grasp.overlap for c in candidates])
        seeds = np.column_stack([focus, overlap]).reshape(-1, 2)
        pairs, level_of = np.unique(seeds, axis=0, return_inverse=True)
        return level_of.reshape(-1)[owners].astype(np.int64), pairs[:, 0].copy(), None
    used = np.unique(owners)
    key = np.asarray(rank(used), float).reshape(-1)
    pairs, inverse = np.unique(np.column_stack([key, focus[used]]), axis=0, return_inverse=True)
    level_of = np.zeros(len(candidates), np.int64)
    level_of[used] = inverse.reshape(-1)
    return level_of[owners], pairs[:, 1].copy(), pairs[:, 0].copy()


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
        first (:attr:`Navigation.keys`); None: those of focus distance and then
        overlap, in whole cells (of equally near grasps, the one the fingers hold over
        more of their length is the better goal, as :func:`omplgrasp.candidates`
        ranks them).

    Returns
    -------
    Navigation
    """
    t0 = time.perf_counter()
    if space is None:
        space = free_cells(occupied, gripper, orientations=orientations, cell=cell, whole_cells=whole_cells)
    t1 = time.perf_counter()
    pre = np.array([c.pregrasp for c in candidates], float).reshape(-1, 4)
    focus = np.array([c.focus_distance for c in candidates], float)
    if rank is None and np.all(focus[1:] >= focus[:-1]):  # (a candidate's level grows with its index)
        cells, first, goal_candidates = _first_goals(fargs, pre, *_goal_pairs(space, pre, reach=1))
        goal_of = {c: n for n, c in enumerate(cells.tolist())}
        owners = first
    else:
        cells, owners = _goal_cells(space, fargs, pre, reach=1)
        goal_of = {}  # goal cell -> goal id, in the order of first appearance
        goal_candidates = []
        for flat, c in zip(cells.tolist(), owners.tolist()):
            if flat not in goal_of:
                goal_of[flat] = len(goal_candidates)
                goal_candidates.append([])
            goal_candidates[goal_of[flat]].append(c)
        for lst in goal_candidates:
            lst.sort()  # candidates are ranked: the lowest index is the best
    goal_cells = np.array(sorted(goal_of), np.int64)
    goal_ids = np.array([goal_of[c] for c in goal_cells.tolist()], np.int32)
    lv, scores, keys = _levels(candidates, focus, owners, rank)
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
    opening = f"opening {space.opening:g}"
    if space.layers > 1:
        opening = f"openings {', '.join(f'{d:.3g}' for d in space.openings)}"
    covered = (
        f"{space.orientations} orientations, cells of {space.cell} px, {opening} "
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
