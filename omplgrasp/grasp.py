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

**Excluded contour** (``scene.exclude_contour``, fragile parts:
:attr:`omplgrasp.scene.Scene.excluded`): a configuration whose face band
holds an excluded cell is no grasp (``Reason.EXCLUDED_CONTACT``), in every
planner, since they all test grasps with this one test.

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

import copy
import enum
import math
from dataclasses import dataclass

import cv2
import numpy as np

from .collision import Changes, Footprint, GridCollider, changes
from .contact import (
    N_INFO,
    NO_NORMALS,
    NONE_EXCLUDED,
    Code,
    StabilityTest,
    close_and_evaluate,
    evaluate,
    row_runs,
)
from .gripper import Configuration, Gripper
from .raster import bound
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
    EXCLUDED_CONTACT = "EXCLUDED_CONTACT"  #: a face touches an excluded (fragile) contour cell


_REASONS = {
    Code.NO_CONTACT_1: Reason.NO_CONTACT_FINGER_1,
    Code.NO_CONTACT_2: Reason.NO_CONTACT_FINGER_2,
    Code.HITS_TARGET: Reason.COLLISION_TARGET,
    Code.HITS_OBSTACLE: Reason.COLLISION_OBSTACLE,
    Code.NO_OVERLAP: Reason.NO_OVERLAP,
    Code.OUT_OF_BOUNDS: Reason.OUT_OF_BOUNDS,
    Code.TIP_CONTACT: Reason.TIP_CONTACT,
    Code.EXCLUDED: Reason.EXCLUDED_CONTACT,
}
#: the codes without contact data (all but a stable grasp and too little overlap)
_NO_CONTACTS = frozenset(_REASONS) - {Code.NO_OVERLAP}

#: Contour points on each side of a point in the line fit of its normal.
NORMAL_WINDOW = 6

_FOOTPRINT_REASON = {
    Footprint.OUT_OF_BOUNDS: Code.OUT_OF_BOUNDS,
    Footprint.HITS_OBSTACLE: Code.HITS_OBSTACLE,
    Footprint.HITS_TARGET: Code.HITS_TARGET,
}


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


def _excluded(scene: Scene) -> np.ndarray:
    """The excluded contour cells as the compiled test reads them (a 1 x 1 placeholder for none)."""
    return np.ascontiguousarray(scene.excluded, np.bool_) if scene.excluded.any() else NONE_EXCLUDED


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
        normals = surface_normals(scene.target) if friction > 0 else NO_NORMALS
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
            _excluded(scene),
            *row_runs(self._target),
            *row_runs(self._obstacles & ~self._target),
        )
        self._evaluate = None  # the test's entry point, bound on first use

    def updated(self, scene: Scene, changed: Changes | None = None) -> GraspChecker:
        """The checker of ``scene`` (of this one's size, gripper and settings), made from this one's.

        Its collider is :meth:`~omplgrasp.collision.GridCollider.updated`, its row
        runs are recomputed on the rows whose cells changed.  With friction
        (contour normals) a new checker is built whole.

        Parameters
        ----------
        scene : Scene
            The new grid, of this one's shape.
        changed : Changes, optional
            What changed from :attr:`scene` to ``scene`` (default:
            :func:`omplgrasp.collision.changes` of the two).

        Returns
        -------
        GraspChecker
        """
        changed = changes(self.scene, scene) if changed is None else changed
        collider = self.collider.updated(scene, changed)
        if self.friction > 0:
            return GraspChecker(
                scene, self.gripper, min_overlap=self.min_overlap, friction=self.friction, collider=collider
            )
        k = self.kernel
        target, obstacles = np.ascontiguousarray(scene.target), np.ascontiguousarray(scene.obstacles)
        runs = {}
        for name, rows, mask in (
            ("target", changed.target_rows, target),
            ("obstacle", np.union1d(changed.target_rows, changed.obstacle_rows), obstacles),
        ):
            nxt, prv = getattr(k, f"{name}_next"), getattr(k, f"{name}_prev")
            if len(rows):
                part = mask[rows] if name == "target" else mask[rows] & ~target[rows]
                nxt, prv = nxt.copy(), prv.copy()
                nxt[rows], prv[rows] = row_runs(part)
            runs[f"{name}_next"], runs[f"{name}_prev"] = nxt, prv
        out = copy.copy(self)  # the same settings and bound entry point
        out.scene, out.collider = scene, collider
        out._target, out._obstacles = target, obstacles
        out.kernel = k._replace(
            target=target,
            grid=collider.grid,
            excluded=_excluded(scene),
            **runs,
        )
        return out

    def _result(self, q, code, info) -> GraspCheck:
        q = tuple(float(v) for v in q)
        if code in _NO_CONTACTS:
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
        info = np.full(N_INFO, np.nan)
        if self._evaluate is None:  # the entry point: numba's dispatch would type the named tuple each call
            self._evaluate = bound(evaluate, self.kernel, x, y, theta, d, info)
        code = self._evaluate(self.kernel, x, y, theta, d, info)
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
        return close_and_evaluate(qs, self.kernel, bool(recenter))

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
