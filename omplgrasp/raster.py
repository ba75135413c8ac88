"""Exact scanline rasterisation of convex polygons on the grid (compiled).

A cell ``(c, r)`` (column, row) belongs to a polygon when its centre
``(x=c, y=r)`` lies in the closed polygon -- the same rule as
``shapely.covers(polygon, Point(c, r))``.  Row intervals come from the
polygon's edges, so the cost of a footprint test is the number of rows it
spans, not the number of cells: occupancy is counted with per-row prefix sums.

Polygons are stored as gripper-frame templates
(:class:`omplgrasp.gripper.Templates`, the kernels take one whole): vertex
``k`` of polygon ``p`` sits at ``u = u0[p, k] + sg[p, k] * d / 2`` and ``v =
v[p, k]``, so one template serves every opening ``d`` (fingers move with
``d``, the palm does not).  The grid a footprint is tested on is one
:class:`Grid`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import cv2
import numba
import numpy as np

# Footprint codes, shared by the kernels and :class:`omplgrasp.collision.Footprint`
# (tests/test_grasp.py checks that the two agree).
FREE = 0
OUT_OF_BOUNDS = 1
HITS_TARGET = 2
HITS_OBSTACLE = 3

#: A constant flag of a kernel called from a kernel: a literal ``True`` would
#: make numba compile the callee once more, for the literal.
YES = np.bool_(True)
NO = np.bool_(False)


class Grid(NamedTuple):
    """What a footprint test reads of the grid (:attr:`omplgrasp.collision.GridCollider.grid`)."""

    #: (H, W + 1) int32 row prefix sums of the target and of the obstacle cells (:func:`prefix_rows`)
    target: np.ndarray
    obstacles: np.ndarray
    #: (H, W) float32 distance of each cell to the nearest occupied cell (:func:`clearance`)
    clearance: np.ndarray
    #: the footprint's radius: cells from the grasp centre to its farthest vertex
    radius: float


_EPS = 1e-9


def bound(kernel, *args):
    """The compiled entry point of a numba ``kernel`` for the types of ``args``.

    Calling it skips numba's dispatch, which types every argument on each
    call: microseconds for a named tuple, more than a footprint test.  Only
    for arguments of exactly those types (a caller's own arrays, floats made
    with ``float``): the entry point does not check them.  The entry points
    are kept by kernel and argument kinds (:func:`_kind`, cheaper than numba's
    typing of the named tuples): each plan binds its own.
    """
    key = (kernel, tuple(_kind(a) for a in args))
    entry = _BOUND.get(key)
    if entry is None:
        entry = _BOUND[key] = kernel.compile(tuple(numba.typeof(a) for a in args))
    return entry


#: :func:`bound`'s entry points by kernel and argument kinds.
_BOUND: dict = {}


def _kind(a):
    """What numba's type of ``a`` depends on (as fine as it, or finer): of an array its
    dtype, dimensions, layout, writability and alignment; of a tuple (a named tuple)
    its class and its items' kinds; of a float, a bool or a numpy scalar its class;
    else numba's type itself."""
    if isinstance(a, np.ndarray):
        f = a.flags
        return (a.dtype, a.ndim, f.c_contiguous, f.f_contiguous, f.writeable, f.aligned)
    if isinstance(a, tuple):
        return (type(a), tuple(_kind(v) for v in a))
    if type(a) in (float, bool) or isinstance(a, np.generic):
        return type(a)
    return numba.typeof(a)


@numba.njit(cache=True, nogil=True, inline="always")
def place(t, p, x, y, theta, d, out):
    """Image coordinates of polygon ``p`` of the templates ``t`` at ``q`` into ``out``; returns the count."""
    return place_turned(t, p, x, y, math.cos(theta), math.sin(theta), 0.5 * d, out, 0)


@numba.njit(cache=True, nogil=True, inline="always")
def place_turned(t, p, x, y, c, s, half, out, row0):
    """:func:`place` with ``cos(theta)``, ``sin(theta)`` and ``d / 2`` given (the same
    bits), into the rows of ``out`` from ``row0`` on.

    Parameters
    ----------
    t : Templates
        The polygons.
    p : int
        The polygon placed.
    x, y : float
        The grasp centre.
    c, s : float
        ``cos(theta)`` and ``sin(theta)``.
    half : float
        ``d / 2``.
    out : (K, 2) float array
        Receives the vertices.
    row0 : int
        The row of ``out`` of the first vertex (no array view of the rows
        below: a view's reference count costs atomic operations).

    Returns
    -------
    int
        The polygon's vertex count.
    """
    nv = t.nv[p]
    for k in range(nv):
        u = t.u0[p, k] + t.sg[p, k] * half
        v = t.v[p, k]
        out[row0 + k, 0] = x + u * c - v * s
        out[row0 + k, 1] = y + u * s + v * c
    return nv


@numba.njit(cache=True, nogil=True, inline="always")
def row_interval(pts, nv, yr):
    """Closed x-interval of a convex polygon on the line ``y = yr``.

    Returns ``(lo, hi)``; ``lo > hi`` when the line misses the polygon.
    """
    lo = np.inf
    hi = -np.inf
    for k in range(nv):
        x1 = pts[k, 0]
        y1 = pts[k, 1]
        k2 = k + 1 if k + 1 < nv else 0
        x2 = pts[k2, 0]
        y2 = pts[k2, 1]
        if y1 == y2:
            if abs(yr - y1) <= _EPS:
                lo = min(lo, x1, x2)
                hi = max(hi, x1, x2)
            continue
        ylo = min(y1, y2)
        yhi = max(y1, y2)
        if yr < ylo - _EPS or yr > yhi + _EPS:
            continue
        t = (yr - y1) / (y2 - y1)
        t = min(max(t, 0.0), 1.0)
        xr = x1 + t * (x2 - x1)
        lo = min(lo, xr)
        hi = max(hi, xr)
    return lo, hi


@numba.njit(cache=True, nogil=True, inline="always")
def row_span(pts, nv):
    ymin = np.inf
    ymax = -np.inf
    for k in range(nv):
        ymin = min(ymin, pts[k, 1])
        ymax = max(ymax, pts[k, 1])
    return math.ceil(ymin - _EPS), math.floor(ymax + _EPS)


@numba.njit(cache=True, nogil=True, inline="always")
def clear_disc(clearance, x, y, reach):
    """Whether the disc of radius ``reach`` about ``(x, y)`` holds no occupied
    and no off-grid cell centre: it lies on the grid, and the occupied cell
    nearest to the cell of ``(x, y)`` is farther than ``reach`` + 0.71 (the
    cell-centre offset) from ``(x, y)``."""
    h, w = clearance.shape
    if reach - 1.0 < x < w - reach and reach - 1.0 < y < h - reach:
        return clearance[int(math.floor(y + 0.5)), int(math.floor(x + 0.5))] > reach + 0.75
    return False


@numba.njit(cache=True, nogil=True)
def footprint_code(foot, x, y, theta, d, grid, early):
    """Footprint test of the template polygons ``foot`` at ``q`` on the :class:`Grid`.

    Where the clearance exceeds the footprint's radius no footprint row needs
    a look.  Returns FREE, OUT_OF_BOUNDS, HITS_OBSTACLE or HITS_TARGET (in that
    order of precedence).  With ``early`` the first hit is returned at once.
    """
    tpre, opre = grid.target, grid.obstacles
    h = tpre.shape[0]
    w = tpre.shape[1] - 1
    if clear_disc(grid.clearance, x, y, grid.radius):
        return FREE
    pts = np.empty((foot.u0.shape[1], 2))
    hit_t = False
    hit_o = False
    for p in range(foot.u0.shape[0]):
        nv = place(foot, p, x, y, theta, d, pts)
        r0, r1 = row_span(pts, nv)
        for r in range(r0, r1 + 1):
            lo, hi = row_interval(pts, nv, r)
            if lo > hi:
                continue
            c0 = math.ceil(lo - _EPS)
            c1 = math.floor(hi + _EPS)
            if c0 > c1:
                continue
            if r < 0 or r >= h or c0 < 0 or c1 >= w:
                return OUT_OF_BOUNDS
            if opre[r, c1 + 1] - opre[r, c0] > 0:
                hit_o = True
                if early:
                    return HITS_OBSTACLE
            if tpre[r, c1 + 1] - tpre[r, c0] > 0:
                hit_t = True
                if early:
                    return HITS_TARGET
    if hit_o:
        return HITS_OBSTACLE
    if hit_t:
        return HITS_TARGET
    return FREE


@numba.njit(cache=True, nogil=True, inline="always")
def _band_interval(pts, nv, ymin, ymax, ya, yb):
    """Closed x-interval of a convex polygon (spanning ``ymin .. ymax``) over
    the band ``ya <= y <= yb`` (the union of its row intervals there);
    ``lo > hi`` when the band misses it."""
    a = max(ya, ymin)
    b = min(yb, ymax)
    if a > b:
        return np.inf, -np.inf
    # on a convex polygon the extremes over the band lie at its two ends or at a vertex inside
    lo, hi = row_interval(pts, nv, a)
    if b > a:
        lo2, hi2 = row_interval(pts, nv, b)
        lo = min(lo, lo2)
        hi = max(hi, hi2)
        for k in range(nv):
            if a < pts[k, 1] < b:
                lo = min(lo, pts[k, 0])
                hi = max(hi, pts[k, 0])
    return lo, hi


@numba.njit(cache=True, nogil=True, inline="always")
def _grown_code(pts, nv, r, tpre, opre):
    """Footprint code of one convex polygon grown by the square ``[-r, r]^2``
    (its Minkowski sum: every point within ``r`` of it); the first hit."""
    h = tpre.shape[0]
    w = tpre.shape[1] - 1
    ymin = np.inf
    ymax = -np.inf
    for k in range(nv):
        ymin = min(ymin, pts[k, 1])
        ymax = max(ymax, pts[k, 1])
    for row in range(math.ceil(ymin - r - _EPS), math.floor(ymax + r + _EPS) + 1):
        lo, hi = _band_interval(pts, nv, ymin, ymax, row - r, row + r)
        if lo > hi:
            continue
        c0 = math.ceil(lo - r - _EPS)
        c1 = math.floor(hi + r + _EPS)
        if c0 > c1:
            continue
        if row < 0 or row >= h or c0 < 0 or c1 >= w:
            return OUT_OF_BOUNDS
        if opre[row, c1 + 1] - opre[row, c0] > 0:
            return HITS_OBSTACLE
        if tpre[row, c1 + 1] - tpre[row, c0] > 0:
            return HITS_TARGET
    return FREE


@numba.njit(cache=True, nogil=True, inline="always")
def _hull_push(out, m, floor, px, py):
    """Append the point ``(px, py)`` to the chain ``out[:m]``, first dropping the points
    (down to ``floor``) where the chain would not turn left; the new length.  (The
    point as two floats, not a row: a row is an array view, whose reference count
    the compiled code would change twice per point.)"""
    while (
        m >= floor
        and (out[m - 1, 0] - out[m - 2, 0]) * (py - out[m - 2, 1])
        - (out[m - 1, 1] - out[m - 2, 1]) * (px - out[m - 2, 0])
        <= 0.0
    ):
        m -= 1
    out[m, 0] = px
    out[m, 1] = py
    return m + 1


@numba.njit(cache=True, nogil=True, inline="always")
def convex_hull(pts, n, out):
    """Convex hull (Andrew's monotone chain) of the first ``n`` rows of ``pts``
    into ``out`` (room for ``n + 1`` rows); returns its vertex count.  The rows
    of ``pts`` are sorted by (x, y) in place."""
    for i in range(1, n):  # insertion sort by (x, y): a few points
        j = i
        while j > 0 and (
            pts[j - 1, 0] > pts[j, 0] or (pts[j - 1, 0] == pts[j, 0] and pts[j - 1, 1] > pts[j, 1])
        ):
            pts[j - 1, 0], pts[j, 0] = pts[j, 0], pts[j - 1, 0]
            pts[j - 1, 1], pts[j, 1] = pts[j, 1], pts[j - 1, 1]
            j -= 1
    m = 0
    for idx in range(n):  # lower chain
        m = _hull_push(out, m, 2, pts[idx, 0], pts[idx, 1])
    lower = m + 1
    for idx in range(n - 2, -1, -1):  # upper chain
        m = _hull_push(out, m, lower, pts[idx, 0], pts[idx, 1])
    return max(1, m - 1)


#: At most this many discs cover a hull in :func:`_clear_pieces` (else it does not try).
_PIECES = 64


@numba.njit(cache=True, nogil=True, inline="always")
def _clear_pieces(clearance, hull, m, c, sn, s):
    """Whether every cell :func:`_grown_code` looks at for ``hull`` grown by ``s`` is
    free and on the grid, by discs of the clearance map: the hull's bounding box in
    the frame turned by ``theta`` (``c, sn`` its cosine and sine: a part's own frame,
    a finger or the palm lies along it), cut into near-square pieces along its long
    side, each in a disc grown by ``(s + 0.01) sqrt 2`` (every cell centre the grown
    test looks at is within ``s sqrt 2`` of the hull).  True proves the grown test
    FREE; False proves nothing."""
    umin = np.inf
    umax = -np.inf
    vmin = np.inf
    vmax = -np.inf
    for j in range(m):
        u = hull[j, 0] * c + hull[j, 1] * sn
        v = hull[j, 1] * c - hull[j, 0] * sn
        umin = min(umin, u)
        umax = max(umax, u)
        vmin = min(vmin, v)
        vmax = max(vmax, v)
    long_u = umax - umin >= vmax - vmin
    length = umax - umin if long_u else vmax - vmin
    width = vmax - vmin if long_u else umax - umin
    if not length <= _PIECES * max(width, 1.0):
        return False  # a long sweep (or not finite): the rows tell
    n = max(1, int(math.ceil(length / max(width, 1.0))))
    step = length / n
    r = 0.5 * math.hypot(step, width) + (s + 0.01) * 1.4143
    for i in range(n):
        if long_u:
            u, v = umin + (i + 0.5) * step, 0.5 * (vmin + vmax)
        else:
            u, v = 0.5 * (umin + umax), vmin + (i + 0.5) * step
        if not clear_disc(clearance, u * c - v * sn, u * sn + v * c, r):
            return False
    return True


@numba.njit(cache=True, nogil=True, inline="always")
def swept_code(foot, qa, qb, grid, s):
    """Whether the footprint sweeps an occupied or off-grid cell centre between
    ``qa`` and ``qb`` (x, y, theta, d arrays; theta of ``qb`` unwrapped next to
    ``qa``'s), through the hull of each part's two places grown by ``s``.

    Each part moves rigidly; a point of it runs from its place at ``qa`` to
    its place at ``qb`` along a curve that stays within ``s`` of the chord
    between them (the caller bounds ``s`` by the motion's curvature: 0 for a
    motion without rotation, where the hull *is* the swept area), and the
    chord lies in the hull of the part's two places.  Returns FREE, or the
    code of the first hit (OUT_OF_BOUNDS, HITS_OBSTACLE, HITS_TARGET).

    Inlined into its caller (the motion test, its one caller): a compiled call
    changes the reference counts of every array of its arguments (the footprint's
    and the grid's: atomic operations) on the way in and out.
    """
    tpre, opre, clearance = grid.target, grid.obstacles, grid.clearance
    # every swept point lies within radius of a centre on the segment qa-qb
    x = 0.5 * (qa[0] + qb[0])
    y = 0.5 * (qa[1] + qb[1])
    if clear_disc(clearance, x, y, grid.radius + 0.5 * math.hypot(qb[0] - qa[0], qb[1] - qa[1])):
        return FREE
    k = foot.u0.shape[1]
    both = np.empty((2 * k, 2))
    hull = np.empty((2 * k + 1, 2))
    ca, sa, cb, sb = math.cos(qa[2]), math.sin(qa[2]), math.cos(qb[2]), math.sin(qb[2])
    for p in range(foot.u0.shape[0]):
        nv = place_turned(foot, p, qa[0], qa[1], ca, sa, 0.5 * qa[3], both, 0)
        place_turned(foot, p, qb[0], qb[1], cb, sb, 0.5 * qb[3], both, nv)
        m = convex_hull(both, 2 * nv, hull)
        # far from everything a part needs no scan: its hull's bounding disc, or discs of its pieces
        hx = 0.0
        hy = 0.0
        for j in range(m):
            hx += hull[j, 0]
            hy += hull[j, 1]
        hx /= m
        hy /= m
        hr = 0.0
        for j in range(m):
            hr = max(hr, math.hypot(hull[j, 0] - hx, hull[j, 1] - hy))
        if clear_disc(clearance, hx, hy, hr + s) or _clear_pieces(clearance, hull, m, ca, sa, s):
            continue
        code = _grown_code(hull, m, s, tpre, opre)
        if code != FREE:
            return code
    return FREE


@numba.njit(cache=True, nogil=True, inline="always")
def probe_code(probes, x, y, theta, d, grid):
    """The first occupied or off-grid cell under a probe of the footprint.

    ``probes`` (3, K) are points ``(u0, sg, v)`` of the footprint (``u = u0 +
    sg * d / 2``) at least :data:`PROBE_CLEARANCE` inside it: the cell nearest
    each is then a footprint cell, so a hit there is a hit of the footprint.
    Returns FREE when no probe's cell is occupied (which proves nothing).
    """
    tpre, opre = grid.target, grid.obstacles
    h = tpre.shape[0]
    w = tpre.shape[1] - 1
    c = math.cos(theta)
    s = math.sin(theta)
    half = 0.5 * d
    for k in range(probes.shape[1]):
        u = probes[0, k] + probes[1, k] * half
        v = probes[2, k]
        col = int(math.floor(x + u * c - v * s + 0.5))
        row = int(math.floor(y + u * s + v * c + 0.5))
        if row < 0 or row >= h or col < 0 or col >= w:
            return OUT_OF_BOUNDS
        if opre[row, col + 1] - opre[row, col] > 0:
            return HITS_OBSTACLE
        if tpre[row, col + 1] - tpre[row, col] > 0:
            return HITS_TARGET
    return FREE


#: How far inside the footprint a probe lies (cells): more than the half
#: diagonal of a cell, so the centre of the cell nearest it is inside too.
PROBE_CLEARANCE = 0.75


@numba.njit(cache=True, nogil=True)
def footprint_codes(foot, Q, grid, early, probes):
    """:func:`footprint_code` for every row ``(x, y, theta, d)`` of ``Q``.

    With ``early`` the footprint's ``probes`` (:func:`probe_code`) are looked
    at first: a pose of a lattice laid over the target mostly has a finger on
    it, and one cell tells.
    """
    out = np.empty(Q.shape[0], np.int8)
    for i in range(Q.shape[0]):
        if early:
            code = probe_code(probes, Q[i, 0], Q[i, 1], Q[i, 2], Q[i, 3], grid)
            if code != FREE:
                out[i] = code
                continue
        out[i] = footprint_code(foot, Q[i, 0], Q[i, 1], Q[i, 2], Q[i, 3], grid, early)
    return out


@numba.njit(cache=True, nogil=True)
def polygon_cells(pts, nv):
    """All cells (column, row) whose centre lies in the convex polygon, any grid."""
    r0, r1 = row_span(pts, nv)
    n = 0
    cap = 64
    out = np.empty((cap, 2), np.int64)
    for r in range(r0, r1 + 1):
        lo, hi = row_interval(pts, nv, r)
        if lo > hi:
            continue
        for c in range(math.ceil(lo - _EPS), math.floor(hi + _EPS) + 1):
            if n == cap:
                cap *= 2
                grown = np.empty((cap, 2), np.int64)
                for i in range(n):  # a loop, not a slice: no shape check to compile
                    grown[i, 0] = out[i, 0]
                    grown[i, 1] = out[i, 1]
                out = grown
            out[n, 0] = c
            out[n, 1] = r
            n += 1
    return out[:n]


def clearance(occupied: np.ndarray) -> np.ndarray:
    """(H, W) float32 exact Euclidean distance (cells) of each cell centre to the
    nearest occupied cell centre (0 on occupied cells; large when none)."""
    occ = np.asarray(occupied, bool)
    if not occ.any():
        return np.full(occ.shape, np.float32(1e9))
    free = np.ascontiguousarray(~occ).view(np.uint8)  # 0 and 1, no copy
    return cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)


def bounding_box(mask: np.ndarray, rows: np.ndarray | None = None) -> tuple[int, int, int, int]:
    """The first and last rows and columns of a 2-D mask's set cells.

    The one bounding box of the package (a mask's crop, its cells, the box of a
    frame's changed cells): the rows holding a set cell, then the columns of
    that band only.

    Parameters
    ----------
    mask : (H, W) bool array
    rows : int array, optional
        ``np.flatnonzero(mask.any(axis=1))``, when the caller has it.

    Returns
    -------
    r0, r1, c0, c1 : int
        ``r0 > r1`` when no cell is set.
    """
    if rows is None:
        rows = np.flatnonzero(mask.any(axis=1))
    if not len(rows):
        return len(mask), -1, mask.shape[1], -1
    r0, r1 = int(rows[0]), int(rows[-1])
    cols = np.flatnonzero(mask[r0 : r1 + 1].any(axis=0))
    return r0, r1, int(cols[0]), int(cols[-1])


def crop(mask: np.ndarray) -> np.ndarray:
    """The :func:`bounding_box` of a 2-D mask's set cells, as a view of it (empty without one)."""
    r0, r1, c0, c1 = bounding_box(mask)
    return mask[r0 : r1 + 1, c0 : c1 + 1]


def cells_of(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.nonzero`` of a 2-D mask, looking at its bounding box only.

    Parameters
    ----------
    mask : (H, W) bool array

    Returns
    -------
    rows, cols : int arrays
        The set cells' rows and columns, as ``np.nonzero`` gives them (the same
        values in the same order).
    """
    r0, r1, c0, c1 = bounding_box(mask)
    if r0 > r1:
        return np.nonzero(mask)
    rows, cols = np.nonzero(crop(mask))
    return rows + r0, cols + c0


def prefix_rows(mask: np.ndarray) -> np.ndarray:
    """(H, W + 1) int32 row prefix sums: ``P[r, c]`` = set cells in row r before c."""
    m = np.ascontiguousarray(mask, dtype=bool)
    out = np.empty((m.shape[0], m.shape[1] + 1), np.int32)
    _prefix_rows(m, out)
    return out


@numba.njit(cache=True, nogil=True)
def _prefix_rows(mask, out):
    # one pass in memory order (numpy's cumsum into the strided columns 1.. is 10x slower)
    for r in range(mask.shape[0]):
        total = 0
        out[r, 0] = 0
        for c in range(mask.shape[1]):
            total += mask[r, c]
            out[r, c + 1] = total
