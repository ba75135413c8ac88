"""Wavefront (BFS) grid fields of the method.

Two pure functions of boolean grids, no OMPL inside:

* :func:`border_field` ``Vb``: 0 on the target's border cells (target cells
  with a non-target 4-neighbour), less any excluded contour cells; then
  1, 2, ... over free cells only (neither target nor obstacle).
* :func:`focus_field` ``Vf``: 0 at the focus point(s); then 1, 2, ... over free
  cells *and* target cells, never through obstacles.

Unreached cells hold -1.  Distances are in cells, with 4-connectivity (the L1
metric of the paper) by default or 8-connectivity.

Examples
--------
>>> import numpy as np
>>> target = np.zeros((3, 5), bool); target[1, 1] = True
>>> border_field(target, np.zeros_like(target))
array([[ 2,  1,  2,  3,  4],
       [ 1,  0,  1,  2,  3],
       [ 2,  1,  2,  3,  4]], dtype=int32)
"""

from __future__ import annotations

from collections.abc import Iterable

import numba
import numpy as np

__all__ = ["border_cells", "border_field", "focus_field", "wavefront"]


# Padded grids hold distances as uint16 (half the memory traffic of int32),
# or int32 when a distance would not fit (mazes on large grids).  The two
# largest values of the type mark a passable cell not yet reached (free) and
# a blocked cell or the padding (blocked).
_KINDS = {np.uint16: (65534, 65535), np.int32: (2**31 - 2, 2**31 - 1)}


@numba.njit(cache=True, nogil=True)
def _wavefront_padded(dist, seeds, offsets, free):
    """BFS in place over a flat grid padded by one blocked cell on every side.

    ``dist`` holds ``free`` on passable cells and ``free + 1`` elsewhere (the
    padding included), so one read tells both "passable" and "not yet
    reached" and neighbour indices never leave the array.  ``seeds`` are flat
    indices (distance 0, passable or not); ``offsets`` the flat neighbour
    steps.  Returns False when a distance reaches ``free`` (does not fit).
    """
    queue = np.empty(dist.size, np.int32)
    tail = 0
    for s in seeds:
        if dist[s] >= free:
            dist[s] = 0
            queue[tail] = s
            tail += 1
    head = 0
    n_off = offsets.size
    up, down, left, right = offsets[0], offsets[1], offsets[2], offsets[3]
    while head < tail:
        i = queue[head]
        head += 1
        nd = dist[i] + 1
        if nd >= free:
            return False
        if n_off == 4:
            # the default 4-connected case, unrolled
            j = i + up
            if dist[j] == free:
                dist[j] = nd
                queue[tail] = j
                tail += 1
            j = i + down
            if dist[j] == free:
                dist[j] = nd
                queue[tail] = j
                tail += 1
            j = i + left
            if dist[j] == free:
                dist[j] = nd
                queue[tail] = j
                tail += 1
            j = i + right
            if dist[j] == free:
                dist[j] = nd
                queue[tail] = j
                tail += 1
        else:
            for k in range(n_off):
                j = i + offsets[k]
                if dist[j] == free:
                    dist[j] = nd
                    queue[tail] = j
                    tail += 1
    return True


def _offsets(width_padded: int, connectivity: int) -> np.ndarray:
    w = width_padded
    four = [-w, w, -1, 1]
    if connectivity == 4:
        return np.array(four, np.int64)
    if connectivity == 8:
        return np.array(four + [-w - 1, -w + 1, w - 1, w + 1], np.int64)
    raise ValueError(f"connectivity: {connectivity!r} must be 4 or 8")


@numba.njit(cache=True, nogil=True)
def _fill(dist, passable, seeds, free):
    """Mark passable cells free in a padded grid; flat indices of the seeds."""
    h, w = passable.shape
    wp = w + 2
    flat_seeds = np.empty(h * w, np.int32)
    n_seeds = 0
    for r in range(h):
        base = (r + 1) * wp + 1
        for c in range(w):
            if passable[r, c]:
                dist[base + c] = free
            if seeds[r, c]:
                flat_seeds[n_seeds] = base + c
                n_seeds += 1
    return flat_seeds[:n_seeds]


@numba.njit(cache=True, nogil=True)
def _fill_border(dist, target, obstacles, excluded, use_excluded, free):
    """The border field's padded grid (free cells passable) and its seeds, in one pass."""
    h, w = target.shape
    wp = w + 2
    seeds = np.empty(h * w, np.int32)
    n = 0
    for r in range(h):
        base = (r + 1) * wp + 1
        for c in range(w):
            if target[r, c]:
                border = (
                    (r > 0 and not target[r - 1, c])
                    or (r < h - 1 and not target[r + 1, c])
                    or (c > 0 and not target[r, c - 1])
                    or (c < w - 1 and not target[r, c + 1])
                )
                if border and not (use_excluded and excluded[r, c]):
                    seeds[n] = base + c
                    n += 1
            elif not obstacles[r, c]:
                dist[base + c] = free
    return seeds[:n]


@numba.njit(cache=True, nogil=True)
def _unpad(dist, h, w, free):
    out = np.empty((h, w), np.int32)
    wp = w + 2
    for r in range(h):
        base = (r + 1) * wp + 1
        for c in range(w):
            v = dist[base + c]
            out[r, c] = np.int32(v) if v < free else np.int32(-1)
    return out


def _run(shape, fill, connectivity: int) -> np.ndarray:
    """Fill a padded grid with ``fill(dist, free) -> seeds`` and propagate, in
    uint16 if every distance fits, else in int32."""
    h, w = shape
    offsets = _offsets(w + 2, connectivity)
    for dtype, (free, blocked) in _KINDS.items():
        dist = np.full((h + 2) * (w + 2), blocked, dtype)
        seeds = fill(dist, dtype(free))
        if _wavefront_padded(dist, seeds, offsets, dtype(free)):
            return _unpad(dist, h, w, dtype(free))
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
    return _run(passable.shape, lambda dist, free: _fill(dist, passable, seeds, free), connectivity)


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
    if excluded is not None:
        excluded = np.asarray(excluded, bool)
        if excluded.shape != target.shape:
            raise ValueError(f"excluded {excluded.shape} must have the target's shape {target.shape}")
    ex = target if excluded is None else excluded
    return _run(
        target.shape,
        lambda dist, free: _fill_border(dist, target, obstacles, ex, excluded is not None, free),
        connectivity,
    )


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
    h, w = target.shape
    seeds = np.zeros((h, w), bool)
    for x, y in focus_points:
        c, r = int(round(x)), int(round(y))
        if not (0 <= r < h and 0 <= c < w):
            raise ValueError(f"focus point ({x}, {y}) lies outside the {w}x{h} grid")
        seeds[r, c] = not obstacles[r, c]
    passable = ~obstacles
    return _run(target.shape, lambda dist, free: _fill(dist, passable, seeds, free), connectivity)
