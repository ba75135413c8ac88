"""Contact and stability of a parallel grasp, frictionless or with friction.

A grasp configuration has both inner faces touching the target: target cells
lie in the one-cell band in front of each face, and nothing of the gripper
overlaps the target or an obstacle.  Each finger's *contact segment* runs
between its extreme contact points.  The grasp is **stable** (no friction
needed) when the two contact segments, projected on a line parallel to the
fingers (the ``v`` axis), overlap by at least ``min_overlap`` cells: the two
opposed normal forces are then collinear and exert no torque.  A contact cell
counts as one cell of length along ``v``.

A finger pressed on the target only where the target widens past its tip
(a corner or a wedge wider than the gap) touches it with the tip's edge, not
its face: the force is not along the closing axis and the target slips out.
So when target cells lie just past a fingertip, outside the gap, the contacts
within 1.5 cells of that fingertip do not count (``Reason.TIP_CONTACT`` when none
are left).  This is what keeps a target wider than ``max_opening`` in every
direction from being "grasped" at a corner.

**Friction** (Coulomb coefficient ``mu`` of the pads, ``gripper.friction``)
widens both rules.  The grasp is stable when ``overlap + mu * d >=
min_overlap``, ``overlap`` being negative (minus the gap) when the contact
intervals miss each other: the line between the nearest contact points then
lies inside both friction cones (Nguyen's two-contact force closure).  And
the contacts at a fingertip's edge hold when the target's surface there
(its normal fitted to the contour, :func:`surface_normals`) lies within
``atan(mu)`` of the closing axis.  ``mu = 0`` is the paper's test, bit for
bit.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numba
import numpy as np

from . import raster
from .collision import Footprint, GridCollider
from .gripper import Configuration, Gripper, Templates
from .scene import Scene

__all__ = [
    "Reason",
    "GraspCheck",
    "GraspChecker",
    "StabilityTest",
    "check_grasp",
    "close_fingers",
    "surface_normals",
]


class Reason(enum.Enum):
    """Why a configuration is not a stable grasp."""

    NO_CONTACT_FINGER_1 = "NO_CONTACT_FINGER_1"
    NO_CONTACT_FINGER_2 = "NO_CONTACT_FINGER_2"
    COLLISION_TARGET = "COLLISION_TARGET"
    COLLISION_OBSTACLE = "COLLISION_OBSTACLE"
    NO_OVERLAP = "NO_OVERLAP"
    OUT_OF_BOUNDS = "OUT_OF_BOUNDS"
    TIP_CONTACT = "TIP_CONTACT"


# Integer codes of the compiled kernels (0 = stable grasp).
_STABLE, _NC1, _NC2, _CT, _CO, _NOV, _OOB, _TIP = range(8)
_REASONS = {
    _NC1: Reason.NO_CONTACT_FINGER_1,
    _NC2: Reason.NO_CONTACT_FINGER_2,
    _CT: Reason.COLLISION_TARGET,
    _CO: Reason.COLLISION_OBSTACLE,
    _NOV: Reason.NO_OVERLAP,
    _OOB: Reason.OUT_OF_BOUNDS,
    _TIP: Reason.TIP_CONTACT,
}
#: Contacts this close to a fingertip (cells) are the tip's, not the face's.
TIP_ZONE = 1.5
#: Contour points on each side of a point in the line fit of its normal.
NORMAL_WINDOW = 6

#: The placeholder of the normals where friction is 0 (no cell has one).
_NO_NORMALS = np.full((1, 1, 2), np.nan)

_FOOTPRINT_REASON = {
    Footprint.OUT_OF_BOUNDS: _OOB,
    Footprint.HITS_OBSTACLE: _CO,
    Footprint.HITS_TARGET: _CT,
}


@numba.njit(cache=True, nogil=True)
def _band_scan(u0, sg, v, nv, x, y, theta, d, target, v_lo, v_hi, normals):
    """The target cells of one band with centres at ``v_lo < v <= v_hi``:
    ``(count, v_min, v_max, mean |n . u|)``, the last over the cells that have a
    contour normal (NaN without one, or when ``normals`` is the 1 x 1 placeholder)."""
    h, w = target.shape
    pts = np.empty((u0.shape[0], 2))
    raster.place(u0, sg, v, nv, x, y, theta, d, pts)
    r0, r1 = raster.row_span(pts, nv)
    c = math.cos(theta)
    s = math.sin(theta)
    with_normals = normals.shape[0] == h and normals.shape[1] == w
    n = 0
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
                vmin = min(vmin, vv)
                vmax = max(vmax, vv)
                if with_normals and not math.isnan(normals[r, col, 0]):
                    acc += abs(normals[r, col, 0] * c + normals[r, col, 1] * s)
                    n_acc += 1
    return n, vmin, vmax, (acc / n_acc if n_acc else np.nan)


@numba.njit(cache=True, nogil=True)
def _band_contact(u0, sg, v, nv, x, y, theta, d, target, v_cap=np.inf):
    """Target cells in one band (centres at ``v <= v_cap``): ``(count, v_min, v_max)``."""
    n, vmin, vmax, _ = _band_scan(u0, sg, v, nv, x, y, theta, d, target, -np.inf, v_cap, _NO_NORMALS)
    return n, vmin, vmax


@numba.njit(cache=True, nogil=True)
def _tip_holds(u0, sg, v, nv, x, y, theta, d, target, normals, v_min, friction):
    """The target cells of one face band past ``v_min`` (the tip zone) lie on a
    surface whose mean normal is within ``atan(friction)`` of the closing axis."""
    if friction <= 0.0:
        return False
    cos = _band_scan(u0, sg, v, nv, x, y, theta, d, target, v_min, np.inf, normals)[3]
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
    """For each cell, the column of the first set cell at or right of it in its
    row and of the last one at or left of it (``W`` and ``-1`` where none).

    With them the finger closing finds the extreme cells of a row of the gap
    in two reads instead of a scan of the row.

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
    n1, a1, b1 = _band_contact(bu0[0], bsg[0], bv[0], bnv[0], x, y, theta, d, target)
    n2, a2, b2 = _band_contact(bu0[1], bsg[1], bv[1], bnv[1], x, y, theta, d, target)
    if n1 == 0:
        return _NC1
    if n2 == 0:
        return _NC2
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


@dataclass(frozen=True)
class GraspCheck:
    """The grasp test of one configuration.

    Attributes
    ----------
    q : tuple of 4 floats
        The configuration tested, ``(x, y, theta, d)`` (cells, radians).
    reason : Reason or None
        Why it is not a stable grasp; None when it is one.
    overlap : float
        The projected overlap of the two contact segments (cells); NaN when
        the fingers do not both touch.
    contacts : ((p1a, p1b), (p2a, p2b)) or None
        Per finger, the two end points ``(x, y)`` of its contact segment on
        the inner face (image coordinates), when both touch.
    """

    q: tuple[float, float, float, float]
    reason: Reason | None
    overlap: float = float("nan")
    contacts: tuple[tuple[tuple[float, float], tuple[float, float]], ...] | None = None

    @property
    def stable(self) -> bool:
        """Whether the configuration is a stable grasp (``reason`` is None)."""
        return self.reason is None

    @property
    def touching(self) -> bool:
        """Both fingers touch the target without collision (stable or not)."""
        return self.reason in (None, Reason.NO_OVERLAP)


class GraspChecker:
    """Contact, stability and finger closing for one gripper on one scene.

    Every planner, the goal, the grasp enumeration and the re-check of a
    result use the one checker of a problem, so they all apply the same test.

    Parameters
    ----------
    scene : Scene
    gripper : Gripper
    min_overlap : float
        Cells by which the projected contact segments must overlap (see the
        module docstring).
    friction : float
        The pads' Coulomb coefficient ``mu`` (finite, >= 0); 0 is the
        frictionless test.
    collider : GridCollider, optional
        The footprint tests to use; by default a new one of ``scene`` and
        ``gripper``.

    Raises
    ------
    ValueError
        If ``friction`` is negative or not finite.
    """

    def __init__(
        self,
        scene: Scene,
        gripper: Gripper,
        *,
        min_overlap: float = 1.0,
        friction: float = 0.0,
        collider: GridCollider | None = None,
    ) -> None:
        friction = float(friction)
        if not (math.isfinite(friction) and friction >= 0):
            raise ValueError(f"friction: {friction!r} must be a finite number >= 0")
        self.scene = scene
        self.gripper = gripper
        self.min_overlap = float(min_overlap)
        self.friction = friction
        self.collider = collider or GridCollider(scene, gripper)
        self._target = np.ascontiguousarray(scene.target)
        self._obstacles = np.ascontiguousarray(scene.obstacles)
        # the contour's normals matter only to fingertip contacts with friction
        normals = surface_normals(scene.target) if friction > 0 else _NO_NORMALS
        lo, hi = gripper.face_extent
        #: what the compiled test reads: the gripper, the grid and the stability settings
        self.kernel = StabilityTest(
            gripper.templates,
            gripper.contact_bands,
            gripper.gap,
            float(lo),
            float(hi),
            float(gripper.min_opening),
            self._target,
            self.collider.grid,
            self.min_overlap,
            self.friction,
            normals,
            *row_runs(self._target),
            *row_runs(self._obstacles & ~self._target),
        )

    def _result(self, q, code, info) -> GraspCheck:
        q = tuple(float(v) for v in q)
        if code in (_CT, _CO, _OOB, _NC1, _NC2, _TIP):
            return GraspCheck(q, _REASONS[code])
        lo1, hi1, lo2, hi2, overlap = info
        x, y, theta, d = q
        c, s = math.cos(theta), math.sin(theta)

        def at(u, v):
            return (x + u * c - v * s, y + u * s + v * c)

        contacts = ((at(-d / 2, lo1), at(-d / 2, hi1)), (at(d / 2, lo2), at(d / 2, hi2)))
        return GraspCheck(q, _REASONS.get(code), float(overlap), contacts)

    def check(self, q: Configuration) -> GraspCheck:
        """The grasp test at ``q = (x, y, theta, d)`` as it is (fingers not moved).

        Parameters
        ----------
        q : Configuration
            ``(x, y, theta, d)`` (cells, radians).

        Returns
        -------
        GraspCheck
        """
        x, y, theta, d = map(float, q)
        info = np.full(5, np.nan)
        code = _evaluate(self.kernel, x, y, theta, d, info)
        return self._result((x, y, theta, d), code, info)

    def close(self, q: Configuration, *, recenter: bool = True) -> GraspCheck:
        """Close the fingers from an open ``q`` until contact; test the grasp there.

        Parameters
        ----------
        q : Configuration
            The open configuration ``(x, y, theta, d)`` (cells, radians).
        recenter : bool
            With ``recenter`` (default) the hand follows the first finger to
            touch, as a compliant parallel gripper does, so both fingers end
            in contact; otherwise the fingers close symmetrically about a
            fixed centre.

        Returns
        -------
        GraspCheck
            The test at the closed configuration (at ``q`` itself when the
            closing fails: a finger meets an obstacle first, nothing of the
            target lies between the faces, or the opening would end below
            ``min_opening``).
        """
        codes, closed, info = self.close_many(np.asarray([q], float), recenter=recenter)
        return self._result(closed[0], int(codes[0]), info[0])

    def close_many(
        self, qs: np.ndarray, *, recenter: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Batch :meth:`close`: close the fingers from every row of ``qs``.

        Parameters
        ----------
        qs : (N, 4) array_like
            Open configurations ``(x, y, theta, d)``.
        recenter : bool
            As for :meth:`close`.

        Returns
        -------
        codes : (N,) int8 array
            The kernels' result codes, 0 = stable grasp.
        closed_qs : (N, 4) float array
            The closed configurations (a row of ``qs`` where the closing failed).
        info : (N, 5) float array
            The contact intervals and overlap of each row, for :meth:`result`.
        """
        qs = np.ascontiguousarray(qs, np.float64).reshape(-1, 4)
        return _close_and_evaluate_batch(qs, self.kernel, bool(recenter))

    def result(self, q: Configuration, code: int, info: np.ndarray) -> GraspCheck:
        """A :class:`GraspCheck` from one row of :meth:`close_many`.

        Parameters
        ----------
        q : Configuration
            A row of its ``closed_qs``.
        code : int
            The row's code.
        info : (5,) float array
            The row of its ``info``.

        Returns
        -------
        GraspCheck
        """
        return self._result(q, int(code), info)


def check_grasp(
    scene: Scene, gripper: Gripper, q: Configuration, *, min_overlap: float = 1.0, friction: float = 0.0
) -> GraspCheck:
    """The grasp test at ``q`` as it is (see :meth:`GraspChecker.check`).

    Parameters
    ----------
    scene : Scene
    gripper : Gripper
    q : Configuration
        ``(x, y, theta, d)`` (cells, radians).
    min_overlap, friction : float
        The stability test's settings (see :class:`GraspChecker`).

    Returns
    -------
    GraspCheck
        ``reason`` None for a stable grasp, else why not.
    """
    return GraspChecker(scene, gripper, min_overlap=min_overlap, friction=friction).check(q)


def close_fingers(
    scene: Scene,
    gripper: Gripper,
    q: Configuration,
    *,
    recenter: bool = True,
    min_overlap: float = 1.0,
    friction: float = 0.0,
) -> GraspCheck:
    """Close the fingers from ``q`` and test the grasp (see :meth:`GraspChecker.close`).

    Parameters
    ----------
    scene : Scene
    gripper : Gripper
    q : Configuration
        The open configuration ``(x, y, theta, d)`` (cells, radians).
    recenter : bool
        The hand follows the first finger to touch (default), else the
        fingers close about a fixed centre.
    min_overlap, friction : float
        The stability test's settings (see :class:`GraspChecker`).

    Returns
    -------
    GraspCheck
        The test at the closed configuration.
    """
    checker = GraspChecker(scene, gripper, min_overlap=min_overlap, friction=friction)
    return checker.close(q, recenter=recenter)


def surface_normals(target: np.ndarray, window: int = NORMAL_WINDOW) -> np.ndarray:
    """Unit normals of the target's contour cells, ``(H, W, 2)`` as ``(nx, ny)``; NaN elsewhere.

    Each contour point's normal is perpendicular to the line fitted (least
    squares) to the ``2 * window + 1`` contour points around it
    (``cv2.findContours``, outer borders and holes), so it is sub-cell
    accurate on straight and gently curved faces.  Its sign is not fixed: the
    tests use ``|n . u|``.  Contours of fewer than 3 points give no normal.

    Parameters
    ----------
    target : (H, W) bool array
        The target's cells.
    window : int
        Contour points on each side of a point in its line fit (fewer on a
        short contour).

    Returns
    -------
    (H, W, 2) float array
        ``(nx, ny)`` on the contour cells, NaN elsewhere.
    """
    h, w = target.shape
    out = np.full((h, w, 2), np.nan)
    mask = np.ascontiguousarray(target, np.uint8)
    contours, _ = cv2.findContours(mask, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    for contour in contours:
        pts = contour[:, 0, :].astype(np.float64)  # (x, y)
        n = len(pts)
        if n < 3:
            continue
        k = min(window, (n - 1) // 2)
        idx = (np.arange(n)[:, None] + np.arange(-k, k + 1)[None, :]) % n
        win = pts[idx]  # (n, 2k+1, 2)
        dev = win - win.mean(axis=1, keepdims=True)
        sxx = (dev[..., 0] ** 2).sum(axis=1)
        syy = (dev[..., 1] ** 2).sum(axis=1)
        sxy = (dev[..., 0] * dev[..., 1]).sum(axis=1)
        along = 0.5 * np.arctan2(2 * sxy, sxx - syy)  # direction of the fitted line
        out[pts[:, 1].astype(int), pts[:, 0].astype(int)] = np.column_stack([-np.sin(along), np.cos(along)])
    return out
