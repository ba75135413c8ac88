"""The compiled contact test and finger closing of a parallel grasp.

The kernels behind :class:`omplgrasp.grasp.GraspChecker` (whose module
docstring gives the rules) and the paper's planner's compiled loop: they
take their data as one :class:`StabilityTest`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from . import raster
from .gripper import Templates

__all__ = ["StabilityTest", "row_runs"]

# Integer codes of the compiled kernels (0 = stable grasp).
_STABLE, _NC1, _NC2, _CT, _CO, _NOV, _OOB, _TIP, _EXC = range(9)
#: Contacts this close to a fingertip (cells) are the tip's, not the face's.
TIP_ZONE = 1.5

#: The placeholder of the normals where friction is 0 (no cell has one).
_NO_NORMALS = np.full((1, 1, 2), np.nan)
#: The placeholder of the excluded cells where none is excluded.
_NONE_EXCLUDED = np.zeros((1, 1), np.bool_)


@numba.njit(cache=True, nogil=True)
def _band_scan(u0, sg, v, nv, x, y, theta, d, target, v_range, normals, excluded):
    """The target cells of one band with centres at ``v_lo < v <= v_hi`` (``v_range``):
    ``(count, v_min, v_max, mean |n . u|, excluded count)``, the mean over the
    cells that have a contour normal (NaN without one, or when ``normals`` is
    the 1 x 1 placeholder), the last the cells set in ``excluded`` (0 when it
    is the 1 x 1 placeholder)."""
    h, w = target.shape
    v_lo, v_hi = v_range
    pts = np.empty((u0.shape[0], 2))
    raster.place(u0, sg, v, nv, x, y, theta, d, pts)
    r0, r1 = raster.row_span(pts, nv)
    c = math.cos(theta)
    s = math.sin(theta)
    with_normals = normals.shape[0] == h and normals.shape[1] == w
    with_excluded = excluded.shape[0] == h and excluded.shape[1] == w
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


@numba.njit(cache=True, nogil=True)
def _band_contact(u0, sg, v, nv, x, y, theta, d, target, v_cap=np.inf):
    """Target cells in one band (centres at ``v <= v_cap``): ``(count, v_min, v_max)``."""
    n, vmin, vmax, _, _ = _band_scan(
        u0, sg, v, nv, x, y, theta, d, target, (-np.inf, v_cap), _NO_NORMALS, _NONE_EXCLUDED
    )
    return n, vmin, vmax


@numba.njit(cache=True, nogil=True)
def _band_touches(u0, sg, v, nv, x, y, theta, d, target, excluded):
    """Target cells in one band: ``(count, v_min, v_max, excluded count)``."""
    n, vmin, vmax, _, n_excluded = _band_scan(
        u0, sg, v, nv, x, y, theta, d, target, (-np.inf, np.inf), _NO_NORMALS, excluded
    )
    return n, vmin, vmax, n_excluded


@numba.njit(cache=True, nogil=True)
def _tip_holds(u0, sg, v, nv, x, y, theta, d, target, normals, v_min, friction):
    """The target cells of one face band past ``v_min`` (the tip zone) lie on a
    surface whose mean normal is within ``atan(friction)`` of the closing axis."""
    if friction <= 0.0:
        return False
    cos = _band_scan(u0, sg, v, nv, x, y, theta, d, target, (v_min, np.inf), normals, _NONE_EXCLUDED)[3]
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
    grid: tuple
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
def _evaluate(st, x, y, theta, d, out):
    """Grasp test at one q; fills ``out`` = (lo1, hi1, lo2, hi2, overlap), returns a code."""
    f, b, target, normals, friction = st.foot, st.bands, st.target, st.normals, st.friction
    bu0, bsg, bv, bnv = b.u0, b.sg, b.v, b.nv
    face_lo, face_hi = st.face_lo, st.face_hi
    code = raster.footprint_code(f.u0, f.sg, f.v, f.nv, x, y, theta, d, st.grid, False)
    if code == raster.OUT_OF_BOUNDS:
        return _OOB
    if code == raster.HITS_OBSTACLE:
        return _CO
    if code == raster.HITS_TARGET:
        return _CT
    n1, a1, b1, e1 = _band_touches(bu0[0], bsg[0], bv[0], bnv[0], x, y, theta, d, target, st.excluded)
    n2, a2, b2, e2 = _band_touches(bu0[1], bsg[1], bv[1], bnv[1], x, y, theta, d, target, st.excluded)
    if n1 == 0:
        return _NC1
    if n2 == 0:
        return _NC2
    if e1 > 0 or e2 > 0:  # a face on a fragile part of the contour
        return _EXC
    if bnv.shape[0] > 2:  # the bands past the fingertips (none for fingers thinner than 1 cell)
        cap = face_hi - TIP_ZONE
        if (
            b1 > cap
            and _band_contact(bu0[2], bsg[2], bv[2], bnv[2], x, y, theta, d, target)[0] > 0
            and not _tip_holds(bu0[0], bsg[0], bv[0], bnv[0], x, y, theta, d, target, normals, cap, friction)
        ):
            n1, a1, b1 = _band_contact(bu0[0], bsg[0], bv[0], bnv[0], x, y, theta, d, target, cap)
        if (
            b2 > cap
            and _band_contact(bu0[3], bsg[3], bv[3], bnv[3], x, y, theta, d, target)[0] > 0
            and not _tip_holds(bu0[1], bsg[1], bv[1], bnv[1], x, y, theta, d, target, normals, cap, friction)
        ):
            n2, a2, b2 = _band_contact(bu0[1], bsg[1], bv[1], bnv[1], x, y, theta, d, target, cap)
        if n1 == 0 or n2 == 0:
            return _TIP
    lo1 = max(a1 - 0.5, face_lo)
    hi1 = min(b1 + 0.5, face_hi)
    lo2 = max(a2 - 0.5, face_lo)
    hi2 = min(b2 + 0.5, face_hi)
    overlap = min(hi1, hi2) - max(lo1, lo2)
    out[0] = lo1
    out[1] = hi1
    out[2] = lo2
    out[3] = hi2
    out[4] = overlap
    if overlap + friction * d < st.min_overlap - 1e-9:
        return _NOV
    return _STABLE


@numba.njit(cache=True, nogil=True)
def _close(st, x, y, theta, d, recenter, out):
    """Close the fingers from ``q``; fills ``out`` = closed (x, y, theta, d), returns a code.

    Finger 2 meets the occupied cell of largest ``u`` between the faces, finger
    1 the one of smallest ``u``.  With ``recenter`` the hand follows (as a
    compliant parallel gripper does): the finger that touches first stays and
    the other closes on; otherwise both close symmetrically and stop at the
    first contact.  Returns 0, or the reason code when the finger meets an
    obstacle first or closes on nothing.
    """
    target = st.target
    gu0, gsg, gv, gnv = st.gap.u0[0], st.gap.sg[0], st.gap.v[0], st.gap.nv[0]
    h, w = target.shape
    pts = np.empty((gu0.shape[0], 2))
    raster.place(gu0, gsg, gv, gnv, x, y, theta, d, pts)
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
        return _NC1
    f2 = min(half, umax + 0.5)
    f1 = max(-half, umin - 0.5)
    if recenter:
        if max_is_obstacle:
            return _CO
        if min_is_obstacle:
            return _CO
    else:
        close = min(half - f2, f1 + half)
        if (half - f2 <= f1 + half and max_is_obstacle) or (f1 + half <= half - f2 and min_is_obstacle):
            return _CO
        f2 = half - close
        f1 = -half + close
    nd = f2 - f1
    if nd < st.min_opening:
        return _NC1
    mid = 0.5 * (f1 + f2)
    out[0] = x + mid * c
    out[1] = y + mid * s
    out[2] = theta
    out[3] = nd
    return 0


@numba.njit(cache=True, nogil=True)
def _close_and_evaluate_batch(Q, st, recenter):
    n = Q.shape[0]
    codes = np.empty(n, np.int8)
    closed = np.empty((n, 4))
    info = np.full((n, 5), np.nan)
    q = np.empty(4)
    for i in range(n):
        code = _close(st, Q[i, 0], Q[i, 1], Q[i, 2], Q[i, 3], recenter, q)
        if code != 0:
            closed[i] = Q[i]
            codes[i] = code
            continue
        closed[i] = q
        codes[i] = _evaluate(st, q[0], q[1], q[2], q[3], info[i])
    return codes, closed, info
