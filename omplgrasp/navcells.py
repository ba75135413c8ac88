"""The free-cell test of the navigation function's bitmap, one cell at a time.

:mod:`omplgrasp.navigation` defines a free cell of ``(x, y, theta)`` as one whose
grown footprint (the offsets :func:`footprint_mask` gives at the cell's
orientation) holds no occupied or off-grid grid point.  Testing every cell is one
FFT correlation per orientation (:func:`omplgrasp.navigation.free_cells`);
here the same test is compiled per cell, so that a wavefront tests only the
cells it reaches (:class:`LazyCells`):

- the mask of each orientation is cut into square tiles; a tile is free when the
  clearance of the grid (the exact Euclidean distance transform of the occupied
  points) at its centre exceeds the tile's radius, and blocked when it is below
  the radius of the disc of mask points around that centre;
- the other tiles are tested row by row on per-row prefix sums of the grid.

Every step decides exactly what the correlation decides (the tests check it
against :func:`~omplgrasp.navigation.free_cells` cell for cell), only sooner.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import cv2
import numba
import numpy as np

from .angles import lattice_angle
from .gripper import Gripper
from .navwave import Wave, layer_cell, layer_neighbour, zeroed
from .raster import convex_hull

__all__ = [
    "footprint_mask",
    "footprint_masks",
    "padded_blocks",
    "CellTables",
    "cell_tables",
    "LazyCells",
    "every_cell",
    "dense_wavefront",
    "near_any",
]

#: Tile width of the masks (grid points).
TILE = 6
#: Slack of the clearance tests against the distance transform's float32 rounding.
EDT_EPS = 1e-3


@numba.njit(cache=True, nogil=True)
def _mask(polys, nv, grow, half, step):
    n = 2 * half + 1
    out = np.zeros((n, n), np.bool_)
    for p in range(polys.shape[0]):
        m = nv[p]
        x0 = np.empty(m)
        y0 = np.empty(m)
        nx = np.empty(m)
        ny = np.empty(m)
        e = 0
        cx = 0.0
        cy = 0.0
        for v in range(m):
            cx += polys[p, v, 0]
            cy += polys[p, v, 1]
        cx /= m
        cy /= m
        side = 0.0
        for v in range(m):
            w = (v + 1) % m
            ex = polys[p, w, 0] - polys[p, v, 0]
            ey = polys[p, w, 1] - polys[p, v, 1]
            length = math.hypot(ex, ey)
            if length <= 1e-12:
                continue
            x0[e], y0[e] = polys[p, v, 0], polys[p, v, 1]
            nx[e], ny[e] = ey / length, -ex / length
            side += (cx - x0[e]) * nx[e] + (cy - y0[e]) * ny[e]
            e += 1
        if side > 0:  # make them point outwards
            for q in range(e):
                nx[q], ny[q] = -nx[q], -ny[q]
        for r in range(n):
            py = (r - half) * float(step)
            for c in range(n):
                px = (c - half) * float(step)
                inside = True
                for q in range(e):
                    if (px - x0[q]) * nx[q] + (py - y0[q]) * ny[q] > grow:
                        inside = False
                        break
                if inside:
                    out[r, c] = True
    return out


def _hull(points: np.ndarray) -> np.ndarray:
    """The convex hull's vertices of ``(N, 2)`` points, in order (:func:`raster.convex_hull
    <omplgrasp.raster.convex_hull>`)."""
    pts = np.array(points, float)
    out = np.empty((len(pts) + 1, 2))
    return out[: convex_hull(pts, len(pts), out)]


def footprint_mask(
    gripper: Gripper,
    theta: float,
    opening: float,
    grow: float,
    half: int,
    step: int = 1,
    sweep: float | None = None,
) -> np.ndarray:
    """The ``(2 half + 1)^2`` mask of offsets ``step * (a, b)`` (row ``b``, column ``a``)
    within ``grow`` of the footprint's convex parts at ``(0, 0, theta, opening)``
    (each part's edges pushed out by ``grow``: a superset of the rounded growth).
    With ``sweep``, of the parts swept from ``opening`` to ``sweep`` (each part's convex
    hull at the two openings: a part translates as the opening changes).

    Parameters
    ----------
    gripper : Gripper
    theta, opening : float
        The pose's orientation (radians) and opening (cells).
    grow : float
        How far the parts' edges are pushed out (cells).
    half, step : int
        The mask's half-width (grid points) and grid spacing (cells).

    Returns
    -------
    (2 half + 1, 2 half + 1) bool array
    """
    parts = gripper.templates.place((0.0, 0.0, theta, opening))
    if sweep is not None:
        ends = gripper.templates.place((0.0, 0.0, theta, sweep))
        parts = [_hull(np.concatenate([a, b])) for a, b in zip(parts, ends)]
    nv = np.array([len(p) for p in parts], np.int64)
    polys = np.zeros((len(parts), int(nv.max()), 2))
    for p, pts in enumerate(parts):
        polys[p, : len(pts)] = pts
    return _mask(polys, nv, float(grow), int(half), int(step))


def footprint_masks(
    gripper: Gripper,
    orientations: int,
    opening: float,
    grow: float,
    half: int,
    step: int = 1,
    sweep: float | None = None,
) -> np.ndarray:
    """:func:`footprint_mask` at each orientation ``2 pi k / K`` of the bitmap.

    With ``K`` even, the mask at ``theta + pi`` is the one at ``theta`` turned half a
    turn (the footprint turned by pi is its point reflection through the pose):
    :func:`omplgrasp.navigation.free_cells` reads both off one kernel transform.
    ``sweep``: as for :func:`footprint_mask`.

    Returns
    -------
    (K, 2 half + 1, 2 half + 1) bool array
    """
    k = int(orientations)
    n = 2 * int(half) + 1
    out = np.zeros((k, n, n), bool)
    first = k // 2 if k % 2 == 0 else k
    for kk in range(first):
        out[kk] = footprint_mask(gripper, lattice_angle(kk, k), opening, grow, half, step, sweep)
    if first < k:
        out[first:] = out[:first, ::-1, ::-1]
    return out


def padded_blocks(occupied: np.ndarray, b: int, hb: int) -> np.ndarray:
    """``occupied`` as blocks of ``b x b`` cells, ``hb`` blocks of off-grid (occupied)
    border around: block ``(J, I)`` of the grid holds rows ``J * b - b // 2 ...`` (its
    centre ``(I * b, J * b)`` lies in it) and is occupied when one of its cells is.

    Returns
    -------
    (rows + 2 hb, cols + 2 hb) uint8 array
        ``rows, cols = (H - 1) // b + 1, (W - 1) // b + 1``; block ``(J, I)`` at ``(J + hb, I + hb)``.
    """
    h, w = occupied.shape
    rows, cols = (h - 1) // b + 1, (w - 1) // b + 1
    top = hb * b + b // 2
    bottom = (rows + 2 * hb) * b - h - top
    right = (cols + 2 * hb) * b - w - top
    padded = cv2.copyMakeBorder(
        occupied.astype(np.uint8), top, max(0, bottom), top, max(0, right), cv2.BORDER_CONSTANT, value=1
    )
    padded = padded[: (rows + 2 * hb) * b, : (cols + 2 * hb) * b]
    return padded.reshape(rows + 2 * hb, b, cols + 2 * hb, b).max(axis=(1, 3))


@numba.njit(cache=True, nogil=True)
def _tiles(mask, half, tile):
    """Tiles of one mask: ``(cy, cx, r, rin, runs (dy, x0, x1), run counts)``."""
    n = 2 * half + 1
    nt = ((n + tile - 1) // tile) ** 2
    cys = np.empty(nt, np.int64)
    cxs = np.empty(nt, np.int64)
    rs = np.empty(nt)
    rins = np.empty(nt)
    counts = np.empty(nt, np.int64)
    dys = np.empty(n * n, np.int64)
    x0s = np.empty(n * n, np.int64)
    x1s = np.empty(n * n, np.int64)
    t = 0
    q = 0
    for ty in range(0, n, tile):
        for tx in range(0, n, tile):
            sy = 0.0
            sx = 0.0
            m = 0
            for r in range(ty, min(n, ty + tile)):
                for c in range(tx, min(n, tx + tile)):
                    if mask[r, c]:
                        sy += r
                        sx += c
                        m += 1
            if m == 0:
                continue
            cy = int(math.floor(sy / m + 0.5))
            cx = int(math.floor(sx / m + 0.5))
            rad = 0.0
            runs = 0
            for r in range(ty, min(n, ty + tile)):
                c = tx
                while c < min(n, tx + tile):
                    if mask[r, c]:
                        c0 = c
                        while c < min(n, tx + tile) and mask[r, c]:
                            rad = max(rad, math.hypot(r - cy, c - cx))
                            c += 1
                        dys[q] = r - half
                        x0s[q] = c0 - half
                        x1s[q] = c - 1 - half
                        q += 1
                        runs += 1
                    else:
                        c += 1
            # rin: every grid point nearer than it to the centre is in the mask
            reach = int(math.ceil(rad)) + 1
            rin = float(min(cy + 1, cx + 1, n - cy, n - cx, reach))
            for r in range(max(0, cy - reach), min(n, cy + reach + 1)):
                for c in range(max(0, cx - reach), min(n, cx + reach + 1)):
                    if not mask[r, c]:
                        rin = min(rin, math.hypot(r - cy, c - cx))
            cys[t] = cy - half
            cxs[t] = cx - half
            rs[t] = rad
            rins[t] = rin
            counts[t] = runs
            t += 1
    return cys[:t], cxs[:t], rs[:t], rins[:t], dys[:q], x0s[:q], x1s[:q], counts[:t]


class CellTables(NamedTuple):
    """What the compiled cell test reads (grid units: blocks of ``b`` cells)."""

    #: per-row prefix sums of the padded grid: ``rows[y, x]`` occupied points left of ``x``
    rows: np.ndarray
    #: the padded grid's clearance: distance to the nearest occupied point
    edt: np.ndarray
    #: grid point of cell ``(j, i)``: ``(pad + j * sub, pad + i * sub)``
    pad: int
    sub: int
    #: the bitmap's shape
    kk: int
    hh: int
    ww: int
    #: per orientation: the mask's radius and its tiles ``tile_ptr[k] ... tile_ptr[k + 1]``,
    #: by ``tile_far`` (the distance of a tile's centre from the pose plus its radius)
    radius: np.ndarray
    tile_ptr: np.ndarray
    tile_cy: np.ndarray
    tile_cx: np.ndarray
    tile_r: np.ndarray
    tile_rin: np.ndarray
    tile_far: np.ndarray
    #: per tile: its rows ``run_ptr[t] ... run_ptr[t + 1]`` (offset ``dy``, columns ``x0 ... x1``)
    run_ptr: np.ndarray
    run_dy: np.ndarray
    run_x0: np.ndarray
    run_x1: np.ndarray


def cell_tables(
    occupied: np.ndarray,
    gripper: Gripper,
    *,
    orientations: int,
    cell: int,
    opening: float,
    grow: float,
    whole_cells: bool,
) -> tuple[CellTables, float]:
    """The tables of the cell test, and the growth of the footprint (cells), for the
    bitmap :func:`omplgrasp.navigation.free_cells` defines with the same arguments
    (``grow``: the growth without the blocks' share)."""
    occupied = np.asarray(occupied, bool)
    h, w = occupied.shape
    b = cell if whole_cells else 1
    sub = cell // b
    hb = int(math.ceil((float(gripper.radius) + grow) / b)) + 2
    blocks = padded_blocks(occupied, b, hb)
    reach = grow + (b // 2) * math.sqrt(2.0)
    rows = np.zeros((blocks.shape[0], blocks.shape[1] + 1), np.int32)
    np.cumsum(blocks, axis=1, out=rows[:, 1:])
    edt = cv2.distanceTransform((blocks == 0).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    parts = [[] for _ in range(8)]
    radius = np.zeros(orientations)
    ptr = [0]
    for k, mask in enumerate(footprint_masks(gripper, orientations, opening, reach, hb, b)):
        yy, xx = np.nonzero(mask)
        radius[k] = float(np.hypot(yy - hb, xx - hb).max()) if len(yy) else 0.0
        cy, cx, r, rin, dy, x0, x1, counts = _tiles(mask, hb, TILE)
        # nearest first: the tiles nearer than the clearance at the pose are free unread
        order = np.argsort(np.hypot(cy, cx) + r, kind="stable")
        first = np.cumsum(counts) - counts
        runs = np.concatenate([np.arange(first[t], first[t] + counts[t]) for t in order])
        sorted_ = (cy[order], cx[order], r[order], rin[order], dy[runs], x0[runs], x1[runs], counts[order])
        for store, arr in zip(parts, sorted_):
            store.append(arr)
        ptr.append(ptr[-1] + len(parts[0][-1]))
    cy, cx, r, rin, dy, x0, x1, counts = (np.concatenate(p) for p in parts)
    tables = CellTables(
        np.ascontiguousarray(rows),
        np.ascontiguousarray(edt, np.float32),
        hb,
        sub,
        int(orientations),
        (h - 1) // cell + 1,
        (w - 1) // cell + 1,
        radius,
        np.array(ptr, np.int64),
        cy,
        cx,
        r,
        rin,
        np.hypot(cy, cx) + r,
        np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
        dy,
        x0,
        x1,
    )
    return tables, reach


@numba.njit(cache=True, nogil=True, inline="always")
def _cell_free(tb, k, j, i):
    gy = tb.pad + j * tb.sub
    gx = tb.pad + i * tb.sub
    edt, rows = tb.edt, tb.rows
    e0 = edt[gy, gx] - EDT_EPS
    if e0 > tb.radius[k]:
        return True
    t0 = tb.tile_ptr[k]
    while t0 < tb.tile_ptr[k + 1] and tb.tile_far[t0] < e0:
        t0 += 1  # the clearance is 1-Lipschitz: free
    for t in range(t0, tb.tile_ptr[k + 1]):
        e = edt[gy + tb.tile_cy[t], gx + tb.tile_cx[t]]
        if e > tb.tile_r[t] + EDT_EPS:
            continue
        if e < tb.tile_rin[t] - EDT_EPS:
            return False
        for q in range(tb.run_ptr[t], tb.run_ptr[t + 1]):
            y = gy + tb.run_dy[q]
            if rows[y, gx + tb.run_x1[q] + 1] - rows[y, gx + tb.run_x0[q]] > 0:
                return False
    return True


@numba.njit(cache=True, nogil=True, inline="always")
def _is_free(tb, free, tested, c):
    if not tested[c]:
        plane = tb.hh * tb.ww
        k = c // plane
        r = c - k * plane
        j = r // tb.ww
        tested[c] = True
        free[c] = _cell_free(tb, k, j, r - j * tb.ww)
    return free[c]


@numba.njit(cache=True, nogil=True, inline="always")
def _known_free(tb, free, tested, c):
    if tb is None or tested[c]:
        return free[c]
    return _is_free(tb, free, tested, c)


@numba.njit(cache=True, nogil=True)
def _test_cells(tb, free, tested, cells):
    out = np.empty(cells.shape[0], np.bool_)
    for n in range(cells.shape[0]):
        out[n] = _is_free(tb, free, tested, cells[n])
    return out


@numba.njit(cache=True, nogil=True)
def _near_free(tb, free, tested, kk, hh, ww, k, j, i):
    # kk: the orientations of a layer (k[n] // kk is the layer: theta wraps within it)
    out = np.zeros(k.shape[0], np.bool_)
    for n in range(k.shape[0]):
        base = k[n] - k[n] % kk
        for ring in range(2):  # its own cell first
            for dk in range(-ring, ring + 1):
                for dj in range(-ring, ring + 1):
                    for di in range(-ring, ring + 1):
                        j2, i2 = j[n] + dj, i[n] + di
                        if out[n] or j2 < 0 or j2 >= hh or i2 < 0 or i2 >= ww:
                            continue
                        if _known_free(tb, free, tested, ((base + (k[n] + dk) % kk) * hh + j2) * ww + i2):
                            out[n] = True
            if out[n]:
                break
    return out


def near_any(
    mask: np.ndarray, k: np.ndarray, j: np.ndarray, i: np.ndarray, orientations: int = 0
) -> np.ndarray:
    """Whether each cell ``(k, j, i)`` of a ``(K, H, W)`` mask (``j``, ``i`` on the mask),
    or one next to it in x, y and theta (theta wrapping), is set: the mask grown by one
    cell, read at those cells only.  With ``orientations`` (0: ``K``) the mask is layered,
    theta wrapping within each layer of that many orientations."""
    kk, hh, ww = mask.shape
    flat = np.ascontiguousarray(mask, np.bool_).reshape(-1)
    k, j, i = (np.ascontiguousarray(a, np.int64) for a in (k, j, i))
    return _near_free(None, flat, flat, int(orientations) or kk, hh, ww, k, j, i)


def _new_wave(shape: tuple[int, int, int]) -> tuple[np.ndarray, np.ndarray]:
    return zeroed(shape, np.int32), zeroed(shape, np.int32)


@numba.njit(cache=True, nogil=True)
def _dense_wavefront(free, goals, levels, stop, slack, dist, level, nk):
    kk, hh, ww = free.shape
    return _wave(None, free.ravel(), free.ravel(), (kk, hh, ww, nk), goals, levels, stop, slack, dist, level)


def dense_wavefront(free, goals, levels, stop: int = -1, slack: int = 0, orientations: int = 0) -> Wave:
    """The wave of :func:`omplgrasp.navigation.wavefront` on a ``(K, H, W)`` bitmap whose
    cells are all known (goals sorted by level); with ``orientations`` (0: ``K``), on a
    layered one (:func:`~omplgrasp.navwave.layer_neighbour`)."""
    dist, level = _new_wave(free.shape)
    nk = int(orientations) or free.shape[0]
    span, reached = _dense_wavefront(
        free, goals, levels, int(stop), int(slack), dist.reshape(-1), level.reshape(-1), nk
    )
    return Wave(dist, level, int(span), int(reached))


@numba.njit(cache=True, nogil=True)
def _lazy_wavefront(tb, free, tested, goals, levels, stop, slack, dist, level):
    return _wave(tb, free, tested, (tb.kk, tb.hh, tb.ww, tb.kk), goals, levels, stop, slack, dist, level)


@numba.njit(cache=True, nogil=True)
def _wave(tb, free, tested, dims, goals, levels, stop, slack, dist, level):
    # dist and level (zeroed) get distance + 1 and level + 1; returns (span, reached);
    # dims (kk, hh, ww, nk): nk the orientations of a layer (kk // nk layers, joined by
    # layer_neighbour's moves 6 and 7)
    kk, hh, ww, nk = dims
    nl = kk // nk
    moves = 6 if nl == 1 else 8
    plane = hh * ww
    n = kk * plane
    queue = np.empty(n, np.int64)
    g = 0
    tail = 0
    top = 0  # the largest distance + 1
    settled = -1  # the distance + 1 at which the wave reached ``stop``
    while g < goals.shape[0]:
        lv = levels[g] + 1
        head = tail
        while g < goals.shape[0] and levels[g] + 1 == lv:
            c = goals[g]
            g += 1
            if dist[c] == 0 and _known_free(tb, free, tested, c):
                dist[c] = 1
                level[c] = lv
                queue[tail] = c
                tail += 1
                top = max(top, 1)
                if c == stop:
                    settled = 1
        while head < tail:
            c = queue[head]
            head += 1
            if settled > 0 and dist[c] >= settled + slack:
                return top, tail
            k, layer, j, i = layer_cell(c, plane, ww, nk, nl)
            nd = dist[c] + 1
            for m in range(moves):
                c2 = layer_neighbour(c, m, k, layer, j, i, nk, nl, hh, ww)
                # free first: a blocked cell's distance is never read (nor its page made)
                if c2 >= 0 and _known_free(tb, free, tested, c2) and dist[c2] == 0:
                    dist[c2] = nd
                    level[c2] = lv
                    queue[tail] = c2
                    tail += 1
                    top = max(top, nd)
                    if c2 == stop and settled < 0:
                        settled = nd
        if settled > 0:
            break  # the later levels lie in other components
    return max(top, 1), tail


@numba.njit(cache=True, nogil=True)
def _all_cells(tb):
    out = np.empty((tb.kk, tb.hh, tb.ww), np.bool_)
    for k in range(tb.kk):
        for j in range(tb.hh):
            for i in range(tb.ww):
                out[k, j, i] = _cell_free(tb, k, j, i)
    return out


def every_cell(tables: CellTables) -> np.ndarray:
    """Every cell tested: the whole ``(K, H', W')`` bitmap (as the FFT correlation gives it)."""
    return _all_cells(tables)


class LazyCells:
    """A bitmap whose cells are tested when first asked for.

    ``free`` and ``tested`` are flat views shared with the compiled tests: a cell
    not tested yet counts as not free in ``free``.

    Parameters
    ----------
    tables : CellTables
    """

    def __init__(self, tables: CellTables):
        self.tables = tables
        shape = (tables.kk, tables.hh, tables.ww)
        self.free = np.zeros(shape, bool)
        self.tested = np.zeros(shape, bool)

    def test(self, cells: np.ndarray) -> np.ndarray:
        """Whether each flat cell index is free (testing the cells not tested yet)."""
        cells = np.ascontiguousarray(cells, np.int64)
        return _test_cells(self.tables, self.free.reshape(-1), self.tested.reshape(-1), cells)

    def near_free(self, k: np.ndarray, j: np.ndarray, i: np.ndarray) -> np.ndarray:
        """Whether each cell ``(k, j, i)`` (``j``, ``i`` may lie off the bitmap), or one
        next to it in x, y and theta, is free (testing them as needed)."""
        k, j, i = (np.ascontiguousarray(a, np.int64) for a in (k, j, i))
        tb = self.tables
        return _near_free(tb, self.free.reshape(-1), self.tested.reshape(-1), tb.kk, tb.hh, tb.ww, k, j, i)

    def wavefront(self, goals: np.ndarray, levels: np.ndarray, stop: int = -1, slack: int = 0) -> Wave:
        """:func:`omplgrasp.navigation.wavefront` of the goals (flat cells, sorted by level),
        testing the cells the wave reaches.

        With a ``stop`` cell (flat index), the wave ends once it has settled every
        cell within ``slack`` of ``stop``'s distance (of ``stop``'s level, the best
        one joined to it; no later level): the cells farther than that, and the
        worse levels' components, stay unreached.
        """
        dist, level = _new_wave(self.free.shape)
        span, reached = _lazy_wavefront(
            self.tables,
            self.free.reshape(-1),
            self.tested.reshape(-1),
            np.ascontiguousarray(goals, np.int64),
            np.ascontiguousarray(levels, np.int64),
            int(stop),
            int(slack),
            dist.reshape(-1),
            level.reshape(-1),
        )
        return Wave(dist, level, int(span), int(reached))
