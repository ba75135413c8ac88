"""Wavefront (BFS) grid fields of the method.

Two pure functions of boolean grids, no OMPL inside:

* :func:`border_field` ``Vb``: 0 on the target's border cells (target cells
  with a non-target 4-neighbour), less any excluded contour cells; then
  1, 2, ... over free cells only (neither target nor obstacle).
* :func:`focus_field` ``Vf``: 0 at the focus point(s); then 1, 2, ... over free
  cells *and* target cells, never through obstacles.
* :func:`border_and_focus_fields`: both, the two waves in two threads on
  large grids.

Unreached cells hold -1.  Distances are in cells, with 4-connectivity (the L1
metric of the paper) by default or 8-connectivity.

Examples
--------
>>> import numpy as np
>>> target = np.zeros((3, 5), bool); target[1, 1] = True
>>> border_field(target, np.zeros_like(target))
array([[2, 1, 2, 3, 4],
       [1, 0, 1, 2, 3],
       [2, 1, 2, 3, 4]], dtype=int32)
"""

from __future__ import annotations

import concurrent.futures
import os
import threading
from collections.abc import Iterable

import numba
import numpy as np

__all__ = ["border_and_focus_fields", "border_cells", "border_field", "focus_field", "wavefront"]


# Padded grids hold distances as uint16 (half the memory traffic of int32),
# or int32 when a distance would not fit (mazes on large grids).  The two
# largest values of the type mark a passable cell not yet reached (free) and
# a blocked cell or the padding (blocked).
_KINDS = {np.uint16: (65534, 65535), np.int32: (2**31 - 2, 2**31 - 1)}

# The kernels index with unsigned integers: a signed index costs numba a test
# for negative (wrap-around) indices on every access, and keeps LLVM from
# vectorizing the row loops.
_U = numba.uint64


@numba.njit(cache=True, nogil=True)
def _propagate(dist, queue, head, tail, width_padded, diagonal, free):
    """The BFS loop over the ring buffer ``queue`` (a power of two long,
    entries ``head`` .. ``tail`` - 1 waiting).  Returns ``(status, head,
    tail)``: 0 done, 1 the queue is nearly full (grow it and call again), 2 a
    distance reaches ``free`` (does not fit)."""
    one = _U(1)
    up = _U(width_padded)
    mask = _U(queue.size - 1)
    while head < tail:
        if tail - head + _U(8) > mask:
            return 1, head, tail
        i = _U(queue[head & mask])
        head += one
        nd = dist[i] + 1
        if nd >= free:
            return 2, head, tail
        j = i - up
        if dist[j] == free:
            dist[j] = nd
            queue[tail & mask] = j
            tail += one
        j = i + up
        if dist[j] == free:
            dist[j] = nd
            queue[tail & mask] = j
            tail += one
        j = i - one
        if dist[j] == free:
            dist[j] = nd
            queue[tail & mask] = j
            tail += one
        j = i + one
        if dist[j] == free:
            dist[j] = nd
            queue[tail & mask] = j
            tail += one
        if diagonal:
            j = i - up - one
            if dist[j] == free:
                dist[j] = nd
                queue[tail & mask] = j
                tail += one
            j = i - up + one
            if dist[j] == free:
                dist[j] = nd
                queue[tail & mask] = j
                tail += one
            j = i + up - one
            if dist[j] == free:
                dist[j] = nd
                queue[tail & mask] = j
                tail += one
            j = i + up + one
            if dist[j] == free:
                dist[j] = nd
                queue[tail & mask] = j
                tail += one
    return 0, head, tail


@numba.njit(cache=True, nogil=True)
def _wavefront_padded(dist, seeds, width_padded, diagonal, free, queue_size):
    """BFS in place over a flat grid padded by one blocked cell on every side.

    ``dist`` holds 0 on the seeds, ``free`` on the other passable cells and
    ``free + 1`` elsewhere (the padding included), so one read tells both
    "passable" and "not yet reached" and neighbour indices never leave the
    array.  ``seeds`` are flat indices, each once; ``diagonal`` adds the four
    diagonal steps to the four of 4-connectivity.  Returns False when a
    distance reaches ``free`` (does not fit).

    The queue is a ring buffer of ``queue_size`` (a power of two) or more
    entries, doubled when full: it holds the wave's front, not the grid, and
    stays in cache.
    """
    size = queue_size
    while size < 2 * seeds.size + 16:
        size *= 2
    queue = np.empty(size, np.uint32)
    for i in range(seeds.size):  # a loop, not a slice: no shape check to compile
        queue[i] = seeds[i]
    head, tail = _U(0), _U(seeds.size)
    while True:
        status, head, tail = _propagate(dist, queue, head, tail, width_padded, diagonal, free)
        if status != 1:
            return status == 0
        # twice as long, the waiting entries at their places modulo the new length
        grown = np.empty(2 * queue.size, np.uint32)
        mask, grown_mask = _U(queue.size - 1), _U(grown.size - 1)
        k = head
        while k < tail:
            grown[k & grown_mask] = queue[k & mask]
            k += _U(1)
        queue = grown


@numba.njit(cache=True, nogil=True)
def _fill_mask(dist, mask, blocking, seeds, use_seeds, free):
    """Fill a padded grid from a mask and a seed mask; the seeds' flat indices.

    The passable cells are those of ``mask`` (of its complement if
    ``blocking``).  Every cell of ``dist`` is written (it may come from
    ``np.empty``): 0 on seeds (if ``use_seeds``), ``free`` on the other
    passable cells, ``free + 1`` elsewhere.
    """
    h, w = mask.shape
    wp = w + 2
    blocked = free + 1
    zero = dist.dtype.type(0)
    dist[:wp] = blocked
    dist[(h + 1) * wp :] = blocked
    out = np.empty(h * w, np.uint32)
    n = 0
    for r in range(h):
        row = dist[(r + 1) * wp : (r + 2) * wp]
        row[0] = blocked
        row[w + 1] = blocked
        m = mask[r]
        s = seeds[r]
        any_seed = False
        for c in range(w):
            sc = use_seeds & s[c]
            any_seed |= sc
            row[c + 1] = zero if sc else (free if m[c] ^ blocking else blocked)
        if any_seed:
            for c in range(w):
                if s[c]:
                    out[n] = (r + 1) * wp + c + 1
                    n += 1
    return out[:n]


@numba.njit(cache=True, nogil=True)
def _border_cell(tc, inner, ex, oc, free):
    """A cell of the border field's padded grid from 0/1 bytes: 0 on a border
    cell not excluded, ``free`` on a free cell, ``free + 1`` otherwise."""
    one = np.uint8(1)
    seed = tc & (inner ^ one) & (ex ^ one)
    passable = (tc | oc) ^ one
    return 0 if seed else (free if passable else free + 1)


@numba.njit(cache=True, nogil=True)
def _border_row(row, t, tu, td, o, e, use_excluded, free):
    """One row of the border field's padded grid (``row`` without its padding
    cells) from rows of 0/1 bytes (bytes, not booleans: numba's booleans keep
    LLVM from vectorizing the loop); whether the row holds target cells.
    Beyond the grid's edge counts as target (no border there)."""
    w = t.size
    c = w - 1
    ue = np.uint8(use_excluded)
    if w == 0:
        return False
    if w == 1:
        row[0] = _border_cell(t[0], tu[0] & td[0], ue & e[0], o[0], free)
        return t[0] != 0
    row[0] = _border_cell(t[0], tu[0] & td[0] & t[1], ue & e[0], o[0], free)
    row[c] = _border_cell(t[c], tu[c] & td[c] & t[c - 1], ue & e[c], o[c], free)
    any_target = t[0] | t[c]
    one = np.uint8(1)
    blocked = free + 1
    for c in range(1, w - 1):
        # _border_cell written out, every load before the choice: LLVM
        # vectorizes the loop neither through the call nor with a load in a
        # branch of the conditional expression
        tc = t[c]
        any_target |= tc
        inner = tu[c] & td[c] & t[c - 1] & t[c + 1]
        seed = tc & (inner ^ one) & ((ue & e[c]) ^ one)
        passable = (tc | o[c]) ^ one
        row[c] = 0 if seed else (free if passable else blocked)
    return any_target != 0


@numba.njit(cache=True, nogil=True)
def _fill_border(dist, target, obstacles, excluded, use_excluded, free):
    """The border field's padded grid (free cells passable, seeds on the
    target's border cells less the excluded ones) and its seeds, in one pass."""
    h, w = target.shape
    wp = w + 2
    blocked = free + 1
    dist[:wp] = blocked
    dist[(h + 1) * wp :] = blocked
    out = np.empty(h * w, np.uint32)
    n = 0
    for r in range(h):
        row = dist[(r + 1) * wp : (r + 2) * wp]
        row[0] = blocked
        row[w + 1] = blocked
        t = target[r]
        # beyond the grid's edge counts as target: no border there
        tu = target[r - 1] if r > 0 else t
        td = target[r + 1] if r < h - 1 else t
        if _border_row(row[1 : w + 1], t, tu, td, obstacles[r], excluded[r], use_excluded, free):
            for c in range(w):
                if row[c + 1] == 0:
                    out[n] = (r + 1) * wp + c + 1
                    n += 1
    return out[:n]


@numba.njit(cache=True, nogil=True)
def _seed_cells(dist, cells, free):
    """Label 0 the passable cells of ``cells`` (flat indices); those, each once."""
    out = np.empty(cells.size, np.uint32)
    n = 0
    for i in cells:
        if dist[i] == free:
            dist[i] = 0
            out[n] = i
            n += 1
    return out[:n]


@numba.njit(cache=True, nogil=True)
def _unpad(dist, h, w, free):
    out = np.empty((h, w), np.int32)
    wp = w + 2
    minus_one = np.int32(-1)
    for r in range(h):
        row = dist[(r + 1) * wp + 1 : (r + 1) * wp + 1 + w]
        o = out[r]
        for c in range(w):
            v = row[c]
            o[c] = np.int32(v) if v < free else minus_one
    return out


#: Entries of the wave's queue at first (a power of two; doubled as needed).
QUEUE_SIZE = 4096


def _diagonal(connectivity: int) -> bool:
    if connectivity not in (4, 8):
        raise ValueError(f"connectivity: {connectivity!r} must be 4 or 8")
    return connectivity == 8


@numba.njit(cache=True, nogil=True)
def _mask_field(dist, mask, blocking, seeds, use_seeds, cells, diagonal, free, queue_size):
    """A whole field in one call (so in one release of the GIL): fill ``dist``
    as :func:`_fill_mask` does, label 0 the passable ``cells`` (flat indices)
    too, propagate, and unpad.  ``(field, True)``, or ``(empty, False)`` when a
    distance does not fit in ``dist``'s type."""
    h, w = mask.shape
    seeds_flat = _fill_mask(dist, mask, blocking, seeds, use_seeds, free)
    if cells.size:
        seeds_flat = np.concatenate((seeds_flat, _seed_cells(dist, cells, free)))
    if not _wavefront_padded(dist, seeds_flat, w + 2, diagonal, free, queue_size):
        return np.empty((0, 0), np.int32), False
    return _unpad(dist, h, w, free), True


@numba.njit(cache=True, nogil=True)
def _border_grid_field(dist, target, obstacles, excluded, use_excluded, diagonal, free, queue_size):
    """The border field in one call, as :func:`_mask_field` (the grid filled
    by :func:`_fill_border`)."""
    h, w = target.shape
    seeds = _fill_border(dist, target, obstacles, excluded, use_excluded, free)
    if not _wavefront_padded(dist, seeds, w + 2, diagonal, free, queue_size):
        return np.empty((0, 0), np.int32), False
    return _unpad(dist, h, w, free), True


def _run(shape, field) -> np.ndarray:
    """``field(dist, free) -> (field, fits)`` on a padded grid of uint16 if
    every distance fits, else of int32."""
    h, w = shape
    for dtype, (free, _) in _KINDS.items():
        out, fits = field(np.empty((h + 2) * (w + 2), dtype), dtype(free))
        if fits:
            return out
    raise ValueError(f"grid {w}x{h}: distances do not fit in int32")


def wavefront(passable: np.ndarray, seeds: np.ndarray, connectivity: int = 4) -> np.ndarray:
    """Number-propagating wave over ``passable`` cells from ``seeds``.

    Parameters
    ----------
    passable : (H, W) bool array
        Cells the wave may enter.
    seeds : (H, W) bool array
        Cells labelled 0.  Seeds need not be passable (the border field seeds
        on target cells and spreads into free cells only).
    connectivity : {4, 8}

    Returns
    -------
    (H, W) int32 array
        Distance in cells (steps of the chosen connectivity); -1 unreached.
    """
    passable = np.asarray(passable, bool)
    seeds = np.asarray(seeds, bool)
    if passable.ndim != 2 or passable.shape != seeds.shape:
        raise ValueError(f"passable {passable.shape} and seeds {seeds.shape} must be 2-D arrays of one shape")
    diagonal = _diagonal(connectivity)
    none = np.zeros(0, np.int64)
    return _run(
        passable.shape,
        lambda dist, free: _mask_field(dist, passable, False, seeds, True, none, diagonal, free, QUEUE_SIZE),
    )


def border_cells(target: np.ndarray) -> np.ndarray:
    """Target cells with at least one non-target 4-neighbour inside the grid.

    Parameters
    ----------
    target : (H, W) array_like
        The target's cells (non-zero = target).

    Returns
    -------
    (H, W) bool array
        The border cells; a target cell on the grid's edge is one only if a
        neighbour inside the grid is not target.
    """
    t = np.asarray(target, bool)
    interior = t.copy()
    interior[1:, :] &= t[:-1, :]
    interior[:-1, :] &= t[1:, :]
    interior[:, 1:] &= t[:, :-1]
    interior[:, :-1] &= t[:, 1:]
    return t & ~interior


def _check_grids(target: np.ndarray, obstacles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    target = np.asarray(target, bool)
    obstacles = np.asarray(obstacles, bool)
    if target.ndim != 2 or target.shape != obstacles.shape:
        raise ValueError(
            f"target {target.shape} and obstacles {obstacles.shape} must be 2-D arrays of one shape"
        )
    return target, obstacles


def border_field(
    target: np.ndarray,
    obstacles: np.ndarray,
    excluded: np.ndarray | None = None,
    connectivity: int = 4,
) -> np.ndarray:
    """Border attraction field ``Vb`` (cells), int32, -1 where unreached.

    Parameters
    ----------
    target, obstacles : (H, W) bool arrays
    excluded : (H, W) bool array, optional
        Contour cells not to grasp (fragile parts): removed from the seeds.
    connectivity : {4, 8}

    Returns
    -------
    (H, W) int32 array
        0 on the target's border cells (less ``excluded``), the distance in
        cells over free cells, -1 on the other cells and where unreached.

    Raises
    ------
    ValueError
        On arrays of different shapes, or another connectivity.
    """
    target, obstacles = _check_grids(target, obstacles)
    excluded = _check_excluded(target, excluded)
    return _border(target, obstacles, excluded, _diagonal(connectivity))


def focus_field(
    target: np.ndarray,
    obstacles: np.ndarray,
    focus_points: Iterable[tuple[float, float]],
    connectivity: int = 4,
) -> np.ndarray:
    """Focus attraction field ``Vf`` (cells), int32, -1 where unreached.

    Parameters
    ----------
    target, obstacles : (H, W) bool arrays
    focus_points : iterable of (x, y)
        Cells (column, row) labelled 0; rounded to the nearest cell.
    connectivity : {4, 8}

    Returns
    -------
    (H, W) int32 array
        The distance in cells from the nearest focus point over free and
        target cells, never through obstacles; -1 where unreached.

    Raises
    ------
    ValueError
        On arrays of different shapes, a focus point off the grid, or another
        connectivity.
    """
    target, obstacles = _check_grids(target, obstacles)
    return _focus(obstacles, _focus_cells(target.shape, focus_points), _diagonal(connectivity))


def border_and_focus_fields(
    target: np.ndarray,
    obstacles: np.ndarray,
    focus_points: Iterable[tuple[float, float]],
    excluded: np.ndarray | None = None,
    connectivity: int = 4,
) -> tuple[np.ndarray, np.ndarray]:
    """Both fields: ``(border_field(...), focus_field(...))``, concurrently.

    The two waves are independent: on a grid of at least
    :data:`THREAD_MIN_CELLS` cells, when the process may run on two CPUs or
    more, a worker thread computes the border field while this one computes
    the focus field (the kernels release the GIL); if the worker has not
    started on it by then (a busy machine), this thread computes it too.  The
    results are those of :func:`border_field` and :func:`focus_field`, cell
    for cell.

    Parameters
    ----------
    target, obstacles : (H, W) bool arrays
    focus_points : iterable of (x, y)
        Cells (column, row) of the focus field's 0; rounded to the nearest cell.
    excluded : (H, W) bool array, optional
        Contour cells not to grasp: removed from the border field's seeds.
    connectivity : {4, 8}

    Returns
    -------
    (border, focus) : two (H, W) int32 arrays
        ``Vb`` and ``Vf`` in cells, -1 where unreached.

    Raises
    ------
    ValueError
        As :func:`border_field` and :func:`focus_field` do.
    """
    target, obstacles = _check_grids(target, obstacles)
    excluded = _check_excluded(target, excluded)
    cells = _focus_cells(target.shape, focus_points)
    diagonal = _diagonal(connectivity)
    if target.size < THREAD_MIN_CELLS or _cpus() < 2:
        return _border(target, obstacles, excluded, diagonal), _focus(obstacles, cells, diagonal)
    # The border field is offered to the worker thread; whichever thread claims
    # it first computes it.  On a busy machine the worker may not run before
    # this thread is done with the focus field: then this thread computes
    # both, and waits for nobody.
    claim = threading.Lock()

    def border_job():
        if claim.acquire(blocking=False):
            return _border(target, obstacles, excluded, diagonal)
        return None

    job = _worker().submit(border_job)
    focus = _focus(obstacles, cells, diagonal)
    if claim.acquire(blocking=False):
        return _border(target, obstacles, excluded, diagonal), focus
    return job.result(), focus


_WORKER: concurrent.futures.ThreadPoolExecutor | None = None


def _worker() -> concurrent.futures.ThreadPoolExecutor:
    """The one worker thread of :func:`border_and_focus_fields`, started on first use."""
    global _WORKER
    if _WORKER is None:
        _WORKER = concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="omplgrasp-fields")
    return _WORKER


def _forget_worker() -> None:
    # a forked child has no worker thread: it starts its own when needed
    global _WORKER
    _WORKER = None


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_worker)


#: Grids of fewer cells compute both fields in this thread: handing a job to
#: the worker costs a few milliseconds when the machine is busy (the worker
#: waits for a CPU), as much as both fields of a 512x512 grid.
THREAD_MIN_CELLS = 1024 * 1024


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _check_excluded(target: np.ndarray, excluded: np.ndarray | None) -> np.ndarray | None:
    if excluded is None:
        return None
    excluded = np.asarray(excluded, bool)
    if excluded.shape != target.shape:
        raise ValueError(f"excluded {excluded.shape} must have the target's shape {target.shape}")
    return excluded


def _focus_cells(shape: tuple[int, int], focus_points: Iterable[tuple[float, float]]) -> np.ndarray:
    """Flat indices, in the padded grid, of the focus points' cells."""
    h, w = shape
    cells = []
    for x, y in focus_points:
        c, r = int(round(x)), int(round(y))
        if not (0 <= r < h and 0 <= c < w):
            raise ValueError(f"focus point ({x}, {y}) lies outside the {w}x{h} grid")
        cells.append((r + 1) * (w + 2) + c + 1)
    return np.array(cells, np.int64)


def _border(target: np.ndarray, obstacles: np.ndarray, excluded: np.ndarray | None, diagonal: bool):
    # 0/1 bytes, not booleans: numba's booleans keep LLVM from vectorizing the fill
    t, o = target.view(np.uint8), obstacles.view(np.uint8)
    ex = t if excluded is None else excluded.view(np.uint8)
    use = excluded is not None
    return _run(
        target.shape,
        lambda dist, free: _border_grid_field(dist, t, o, ex, use, diagonal, free, QUEUE_SIZE),
    )


def _focus(obstacles: np.ndarray, cells: np.ndarray, diagonal: bool) -> np.ndarray:
    # passable: not an obstacle; no seed mask, the focus cells are labelled
    # after the fill (those on an obstacle stay blocked)
    return _run(
        obstacles.shape,
        lambda dist, free: _mask_field(
            dist, obstacles, True, obstacles, False, cells, diagonal, free, QUEUE_SIZE
        ),
    )
