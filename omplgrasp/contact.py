"""The compiled contact test and finger closing of a parallel grasp.

The kernels behind :class:`omplgrasp.grasp.GraspChecker` (whose module
docstring gives the rules) and the paper's planner's compiled loop: they
take their data as one :class:`StabilityTest`, return a :class:`Code` and
fill the :class:`Info` slots of a row.
"""

from __future__ import annotations

import enum
import math
from typing import NamedTuple

import numba
import numpy as np

from . import raster
from .gripper import Templates

__all__ = ["Code", "Info", "StabilityTest", "row_runs"]

# The kernels' result codes (0 = stable grasp), as the compiled code returns them;
# :class:`Code` names the same ints (tests/test_grasp.py checks that they agree).
STABLE, NO_CONTACT_1, NO_CONTACT_2, HITS_TARGET, HITS_OBSTACLE = range(5)
NO_OVERLAP, OUT_OF_BOUNDS, TIP_CONTACT, EXCLUDED = range(5, 9)


class Code(enum.IntEnum):
    """What the compiled grasp test and finger closing return (:func:`evaluate`, :func:`close`)."""

    STABLE = STABLE
    NO_CONTACT_1 = NO_CONTACT_1  #: finger 1 touches nothing (also: closing on nothing)
    NO_CONTACT_2 = NO_CONTACT_2
    HITS_TARGET = HITS_TARGET  #: the footprint overlaps the target
    HITS_OBSTACLE = HITS_OBSTACLE  #: ... an obstacle (also: a finger closes onto one first)
    NO_OVERLAP = NO_OVERLAP  #: the contact intervals overlap too little
    OUT_OF_BOUNDS = OUT_OF_BOUNDS
    TIP_CONTACT = TIP_CONTACT  #: only fingertip-edge contacts on a finger
    EXCLUDED = EXCLUDED  #: a face touches an excluded contour cell


# The slots of the grasp test's ``info`` (the contact intervals along v and their overlap).
LO1, HI1, LO2, HI2, OVERLAP = range(5)
N_INFO = 5


class Info(enum.IntEnum):
    """Slots of the ``info`` rows the grasp test fills (cells along ``v``)."""

    LO1 = LO1  #: finger 1's contact interval
    HI1 = HI1
    LO2 = LO2  #: finger 2's
    HI2 = HI2
    OVERLAP = OVERLAP  #: ``min(hi1, hi2) - max(lo1, lo2)``


# The bands of :attr:`omplgrasp.gripper.Gripper.contact_bands`: in front of each
# face, then past each fingertip (typed ints: a literal would compile once more).
FACE1, FACE2, TIP1, TIP2 = (np.int64(i) for i in range(4))

#: Contacts this close to a fingertip (cells) are the tip's, not the face's.
TIP_ZONE = 1.5

#: The placeholder of the normals where friction is 0 (no cell has one).
NO_NORMALS = np.full((1, 1, 2), np.nan)
#: The placeholder of the excluded cells where none is excluded.
NONE_EXCLUDED = np.zeros((1, 1), np.bool_)


@numba.njit(cache=True, nogil=True)
def _band_scan(bands, p, q, target, normals, excluded, v_range, with_normals, with_excluded):
    """The target cells of band ``p`` at ``q = (x, y, theta, d)`` with centres at
    ``v_lo < v <= v_hi`` (``v_range``): ``(count, v_min, v_max, mean |n . u|,
    excluded count)``, the mean over the cells that have a contour normal (NaN
    without one, or unless ``with_normals``), the last the cells set in
    ``excluded`` (0 unless ``with_excluded``).  The grids are the
    :class:`StabilityTest`'s (whose placeholders count as none)."""
    x, y, theta, d = q
    v_lo, v_hi = v_range
    h, w = target.shape
    pts = np.empty((bands.u0.shape[1], 2))
    nv = raster.place(bands, p, x, y, theta, d, pts)
    r0, r1 = raster.row_span(pts, nv)
    c = math.cos(theta)
    s = math.sin(theta)
    with_normals = with_normals and normals.shape[0] == h and normals.shape[1] == w
    with_excluded = with_excluded and excluded.shape[0] == h and excluded.shape[1] == w
    n = 0
    n_excluded = 0
    vmin = np.inf
    vmax = -np.inf
    acc = 0.0
    n_acc = 0
    for r in range(max(r0, 0), min(r1, h - 1) + 1):
        lo, hi = raster.row_interval(pts, nv, r)
        if lo > hi:
            continue
        for col in range(max(math.ceil(lo - 1e-9), 0), min(math.floor(hi + 1e-9), w - 1) + 1):
            if target[r, col]:
                vv = -(col - x) * s + (r - y) * c
                if vv <= v_lo or vv > v_hi:
                    continue
                n += 1
                if with_excluded and excluded[r, col]:
                    n_excluded += 1
                vmin = min(vmin, vv)
                vmax = max(vmax, vv)
                if with_normals and not math.isnan(normals[r, col, 0]):
                    acc += abs(normals[r, col, 0] * c + normals[r, col, 1] * s)
                    n_acc += 1
    return n, vmin, vmax, (acc / n_acc if n_acc else np.nan), n_excluded


@numba.njit(cache=True, nogil=True, inline="always")
def _band_contact(st, p, q, v_cap):
    """Target cells in band ``p`` (centres at ``v <= v_cap``): ``(count, v_min, v_max)``."""
    n, vmin, vmax, _, _ = _band_scan(
        st.bands, p, q, st.target, st.normals, st.excluded, (-np.inf, v_cap), raster.NO, raster.NO
    )
    return n, vmin, vmax


@numba.njit(cache=True, nogil=True, inline="always")
def _band_touches(st, p, q):
    """Target cells in face band ``p``: ``(count, v_min, v_max, excluded count)``."""
    n, vmin, vmax, _, n_excluded = _band_scan(
        st.bands, p, q, st.target, st.normals, st.excluded, (-np.inf, np.inf), raster.NO, raster.YES
    )
    return n, vmin, vmax, n_excluded


@numba.njit(cache=True, nogil=True, inline="always")
def _tip_holds(st, p, q, v_min):
    """The target cells of face band ``p`` past ``v_min`` (the tip zone) lie on a
    surface whose mean normal is within ``atan(friction)`` of the closing axis."""
    if st.friction <= 0.0:
        return False
    cos = _band_scan(
        st.bands, p, q, st.target, st.normals, st.excluded, (v_min, np.inf), raster.YES, raster.NO
    )[3]
    friction = st.friction
    return cos >= 1.0 / math.sqrt(1.0 + friction * friction) - 1e-12  # False for NaN


class StabilityTest(NamedTuple):
    """What the compiled grasp test and finger closing read (:attr:`GraspChecker.kernel`)."""

    #: the footprint, the contact bands and the gap of the gripper (:class:`~omplgrasp.gripper.Templates`)
    foot: Templates
    bands: Templates
    gap: Templates
    #: ``(v_min, v_max)`` of the inner faces (cells)
    face_lo: float
    face_hi: float
    min_opening: float
    target: np.ndarray
    #: the footprint test's grid (:attr:`omplgrasp.collision.GridCollider.grid`)
    grid: raster.Grid
    #: the stability settings: ``overlap + friction * d >= min_overlap``
    min_overlap: float
    friction: float
    #: the contour's normals (H, W, 2), or the 1 x 1 placeholder without friction
    normals: np.ndarray
    #: the excluded (fragile) contour cells (H, W) that no face may touch
    #: (``scene.excluded``), or the 1 x 1 placeholder when none is
    excluded: np.ndarray
    #: per row, the column of the first target cell at or right of each cell and
    #: of the last at or left of it (``W``, ``-1`` where there is none):
    #: :func:`row_runs` of the target
    target_next: np.ndarray
    target_prev: np.ndarray
    #: the same of the obstacle cells that are not target cells
    obstacle_next: np.ndarray
    obstacle_prev: np.ndarray


@numba.njit(cache=True, nogil=True)
def _row_runs(mask, nxt, prv):
    h, w = mask.shape
    for r in range(h):
        n = w
        for c in range(w - 1, -1, -1):
            if mask[r, c]:
                n = c
            nxt[r, c] = n
        p = -1
        for c in range(w):
            if mask[r, c]:
                p = c
            prv[r, c] = p


def row_runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per cell, the column of the first set cell at or right of it in its row, and of the last at or left.

    ``W`` and ``-1`` where there is none.  With them the finger closing finds
    the extreme cells of a row of the gap in two reads instead of a scan of the
    row.

    Parameters
    ----------
    mask : (H, W) bool array

    Returns
    -------
    next, prev : (H, W) int16 arrays (int32 when ``W`` > 32766)
    """
    mask = np.ascontiguousarray(mask, bool)
    dtype = np.int16 if mask.shape[1] <= 32766 else np.int32
    nxt, prv = np.empty(mask.shape, dtype), np.empty(mask.shape, dtype)
    _row_runs(mask, nxt, prv)
    return nxt, prv


@numba.njit(cache=True, nogil=True)
def evaluate(st, x, y, theta, d, out):
    """Grasp test at one q; fills ``out`` (the :class:`Info` slots), returns a :class:`Code`."""
    face_lo, face_hi, friction = st.face_lo, st.face_hi, st.friction
    code = raster.footprint_code(st.foot, x, y, theta, d, st.grid, raster.NO)
    if code == raster.OUT_OF_BOUNDS:
        return OUT_OF_BOUNDS
    if code == raster.HITS_OBSTACLE:
        return HITS_OBSTACLE
    if code == raster.HITS_TARGET:
        return HITS_TARGET
    q = (x, y, theta, d)
    n1, a1, b1, e1 = _band_touches(st, FACE1, q)
    n2, a2, b2, e2 = _band_touches(st, FACE2, q)
    if n1 == 0:
        return NO_CONTACT_1
    if n2 == 0:
        return NO_CONTACT_2
    if e1 > 0 or e2 > 0:  # a face on a fragile part of the contour
        return EXCLUDED
    if st.bands.nv.shape[0] > 2:  # the bands past the fingertips (none for fingers thinner than 1 cell)
        cap = face_hi - TIP_ZONE
        if b1 > cap and _band_contact(st, TIP1, q, np.inf)[0] > 0 and not _tip_holds(st, FACE1, q, cap):
            n1, a1, b1 = _band_contact(st, FACE1, q, cap)
        if b2 > cap and _band_contact(st, TIP2, q, np.inf)[0] > 0 and not _tip_holds(st, FACE2, q, cap):
            n2, a2, b2 = _band_contact(st, FACE2, q, cap)
        if n1 == 0 or n2 == 0:
            return TIP_CONTACT
    lo1 = max(a1 - 0.5, face_lo)
    hi1 = min(b1 + 0.5, face_hi)
    lo2 = max(a2 - 0.5, face_lo)
    hi2 = min(b2 + 0.5, face_hi)
    overlap = min(hi1, hi2) - max(lo1, lo2)
    out[LO1] = lo1
    out[HI1] = hi1
    out[LO2] = lo2
    out[HI2] = hi2
    out[OVERLAP] = overlap
    if overlap + friction * d < st.min_overlap - 1e-9:
        return NO_OVERLAP
    return STABLE


@numba.njit(cache=True, nogil=True)
def close(st, x, y, theta, d, recenter, out):
    """Close the fingers from ``q``; fills ``out`` = closed (x, y, theta, d), returns a code.

    Finger 2 meets the occupied cell of largest ``u`` between the faces, finger
    1 the one of smallest ``u``.  With ``recenter`` the hand follows (as a
    compliant parallel gripper does): the finger that touches first stays and
    the other closes on; otherwise both close symmetrically and stop at the
    first contact.  Returns 0, or the reason code when the finger meets an
    obstacle first or closes on nothing.
    """
    target = st.target
    h, w = target.shape
    pts = np.empty((st.gap.u0.shape[1], 2))
    gnv = raster.place(st.gap, 0, x, y, theta, d, pts)
    r0, r1 = raster.row_span(pts, gnv)
    c = math.cos(theta)
    s = math.sin(theta)
    t_max = -np.inf
    t_min = np.inf
    o_max = -np.inf
    o_min = np.inf
    # u = (col - x) c + (r - y) s is monotonic along a row: its extremes over a
    # row's cells are at the row's first and last cell of each kind
    t_next, t_prev, o_next, o_prev = st.target_next, st.target_prev, st.obstacle_next, st.obstacle_prev
    for r in range(max(r0, 0), min(r1, h - 1) + 1):
        lo, hi = raster.row_interval(pts, gnv, r)
        if lo > hi:
            continue
        a = max(math.ceil(lo - 1e-9), 0)
        b = min(math.floor(hi + 1e-9), w - 1)
        if a > b:
            continue
        first = t_next[r, a]
        if first <= b:
            u1 = (first - x) * c + (r - y) * s
            u2 = (t_prev[r, b] - x) * c + (r - y) * s
            t_max = max(t_max, u1, u2)
            t_min = min(t_min, u1, u2)
        first = o_next[r, a]
        if first <= b:
            u1 = (first - x) * c + (r - y) * s
            u2 = (o_prev[r, b] - x) * c + (r - y) * s
            o_max = max(o_max, u1, u2)
            o_min = min(o_min, u1, u2)
    # An obstacle level with the target's extreme cell is touched, not hit.
    max_is_obstacle = o_max > t_max + 1e-9
    min_is_obstacle = o_min < t_min - 1e-9
    umax = max(t_max, o_max)
    umin = min(t_min, o_min)
    half = 0.5 * d
    if t_max == -np.inf:
        return NO_CONTACT_1
    f2 = min(half, umax + 0.5)
    f1 = max(-half, umin - 0.5)
    if recenter:
        if max_is_obstacle:
            return HITS_OBSTACLE
        if min_is_obstacle:
            return HITS_OBSTACLE
    else:
        shut = min(half - f2, f1 + half)
        if (half - f2 <= f1 + half and max_is_obstacle) or (f1 + half <= half - f2 and min_is_obstacle):
            return HITS_OBSTACLE
        f2 = half - shut
        f1 = -half + shut
    nd = f2 - f1
    if nd < st.min_opening:
        return NO_CONTACT_1
    mid = 0.5 * (f1 + f2)
    out[0] = x + mid * c
    out[1] = y + mid * s
    out[2] = theta
    out[3] = nd
    return STABLE


@numba.njit(cache=True, nogil=True)
def close_and_evaluate(Q, st, recenter):
    """:func:`close` then :func:`evaluate` from every row of ``Q``: ``(codes, closed, info)``
    (``closed`` the row itself where the closing failed, ``info`` NaN there)."""
    n = Q.shape[0]
    codes = np.empty(n, np.int8)
    closed = np.empty((n, 4))
    info = np.full((n, N_INFO), np.nan)
    q = np.empty(4)
    for i in range(n):
        code = close(st, Q[i, 0], Q[i, 1], Q[i, 2], Q[i, 3], recenter, q)
        src = Q[i] if code != STABLE else q
        for j in range(4):  # a loop, not a row assignment: no shape check to compile
            closed[i, j] = src[j]
        if code != STABLE:
            codes[i] = code
            continue
        codes[i] = evaluate(st, q[0], q[1], q[2], q[3], info[i])
    return codes, closed, info
