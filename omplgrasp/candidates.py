"""Exhaustive enumeration of stable grasps on a lattice of poses.

The ground truth of grasp quality, and the candidate generator of the
classical two-phase baseline: for every orientation of a lattice and every
grasp-centre position near the target, open the gripper (pre-grasp), and if
that pose is collision-free close the fingers there and test the grasp.
Stable grasps are deduplicated and ranked by closeness to the focus point.

Besides the regular orientations, the enumeration can try orientations
normal to the target's dominant faces (:func:`face_orientations`: a regular
step misses a face a fraction of a step off its lattice) and pre-grasps
centred on the target's extent between the fingers (tight fits: a part
nearly as wide as the opening fits at one centre only, which a line of
centres a quarter opening apart passes by); :func:`regular_orientations` is
a regular step that follows the target's and the gripper's sizes.

The lattice is finite: a lattice without a stable grasp proves nothing about
the poses between its orientations and lines (:class:`Enumeration` says what
was covered).  The enumeration runs in batches and asks a ``stop`` condition
(an OMPL termination condition, or any function) between them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import cv2
import numpy as np

from .angles import wrap
from .grasp import GraspCheck, GraspChecker

if TYPE_CHECKING:
    from .gripper import Configuration

__all__ = [
    "Candidate",
    "Enumeration",
    "enumerate_grasps",
    "enumerate_lattice",
    "face_orientations",
    "focus_distance",
    "lattice_size",
    "regular_orientations",
]

#: Poses tested per batch of :func:`enumerate_lattice`; ``stop`` is asked before each batch.
BATCH_POSES = 20_000
#: A face (a straight run of the target's contour) is at least this long (cells), and
#: longer than a round contour's runs (:func:`face_orientations`).
FACE_LENGTH = 3.0
#: A dominant face direction holds at least this share of the contour's length.
FACE_SHARE = 0.1
#: Neighbouring straight runs of a contour this near in direction (radians) are one face.
FACE_MERGE = math.radians(8.0)
#: At most this many dominant face directions (each gives two orientations).
FACE_AXES = 4
#: :func:`regular_orientations`' bounds: the fewest a complete lattice has (36, as the
#: best-grasp phase counts one), and the paper's 72 (a finer step costs the navigation
#: guide's first grasp in proportion: ``planner.params.nav_goal_orientations``).
REGULAR_ORIENTATIONS = (36, 72)


@dataclass(frozen=True)
class Candidate:
    """A stable grasp and the open pre-grasp it was closed from.

    Attributes
    ----------
    grasp : GraspCheck
        The stable grasp's test.
    pregrasp : tuple of 4 floats
        The open configuration ``(x, y, theta, d)`` the fingers closed from.
    focus_distance : float
        :func:`focus_distance` of the grasp (cells).
    """

    grasp: GraspCheck
    pregrasp: tuple[float, float, float, float]
    focus_distance: float

    @property
    def q(self) -> tuple[float, float, float, float]:
        """The grasp's configuration ``(x, y, theta, d)``."""
        return self.grasp.q


def focus_distance(focus: np.ndarray, q: Configuration) -> float:
    """``Vf`` at the grasp centre's cell (cells); ``inf`` where unreached.

    Parameters
    ----------
    focus : (H, W) int array
        The focus field ``Vf`` (-1 unreached).
    q : Configuration
        The grasp; its centre ``(x, y)`` is rounded to the nearest cell.

    Returns
    -------
    float
        ``inf`` also when the centre lies off the grid.
    """
    h, w = focus.shape
    c, r = int(math.floor(q[0] + 0.5)), int(math.floor(q[1] + 0.5))
    if not (0 <= r < h and 0 <= c < w) or focus[r, c] < 0:
        return math.inf
    return float(focus[r, c])


@dataclass(frozen=True)
class Enumeration:
    """What :func:`enumerate_lattice` searched, and the grasps it found.

    ``covered`` orientations (the first ones: ``theta = 2 pi k / orientations``
    for ``k < covered``, then the face-aligned ones) were searched in full,
    ``poses`` pre-grasp poses in all; ``complete`` when the ``stop`` condition
    did not cut the enumeration short.  An empty complete lattice is *not* a
    proof that no stable grasp exists: the grasps between its orientations and
    lines are not tried.

    Attributes
    ----------
    candidates : list of Candidate
        The grasps found, ranked by focus distance (then by the overlap,
        larger first).
    orientations : int
        The lattice's regular orientations.
    spacing : float
        Distance (cells) between its lines of grasp centres.
    openings : int
        The pre-grasp openings per grasp centre.
    covered : int
        The orientations (regular and face-aligned) searched in full.
    poses : int
        The pre-grasp poses tried.
    complete : bool
        Whether the whole lattice was searched.
    faces : int
        The face-aligned orientations besides the regular ones
        (:func:`face_orientations`).
    tight : int or None
        The tight-fit pre-grasps (centred on the target's extent between the
        fingers) among ``poses``; None: not tried.
    """

    candidates: list[Candidate] = field(repr=False)
    orientations: int
    spacing: float
    openings: int
    covered: int
    poses: int
    complete: bool
    faces: int = 0
    tight: int | None = None

    def describe(self) -> str:
        """What was covered, e.g. ``36 orientations, spacing 1 cell, 3 openings, 81234 poses tried``.

        With face-aligned orientations and tight fits, e.g. ``76 orientations (72 regular,
        4 face-aligned), spacing 1 cell, 1 openings, 12 tight-fit centres, 81234 poses tried``.

        Returns
        -------
        str
            It begins ``<covered> of <orientations> orientations`` when incomplete.
        """
        total = self.orientations + self.faces
        orient = f"{total} orientations"
        if not self.complete:
            orient = f"{self.covered} of {total} orientations"
        if self.faces:
            orient += f" ({self.orientations} regular, {self.faces} face-aligned)"
        cells = "cell" if self.spacing == 1 else "cells"
        parts = [orient, f"spacing {self.spacing:g} {cells}", f"{self.openings} openings"]
        if self.tight is not None:
            parts.append(f"{self.tight} tight-fit centres")
        return ", ".join([*parts, f"{self.poses} poses tried"])


def _extent(checker: GraspChecker) -> tuple[float, float, float]:
    cx, cy, cols, rows = _target_cells(checker)
    return cx, cy, float(np.sqrt((cols - cx) ** 2 + (rows - cy) ** 2).max()) + 1.0


def _target_cells(checker: GraspChecker) -> tuple[float, float, np.ndarray, np.ndarray]:
    """The target's centroid ``(cx, cy)`` and its cells' columns and rows."""
    target = checker.scene.target
    r0 = int(np.argmax(target.any(axis=1)))  # crop to the rows holding the target (large grids)
    r1 = len(target) - int(np.argmax(target[::-1].any(axis=1)))
    rows, cols = np.nonzero(target[r0:r1])
    rows = rows + r0
    return float(cols.mean()), float(rows.mean()), cols, rows


def _openings(g, openings: int) -> np.ndarray:
    return np.linspace(g.max_opening, max(g.min_opening, g.max_opening / 3), openings)


def regular_orientations(checker: GraspChecker, *, bounds: tuple[int, int] = REGULAR_ORIENTATIONS) -> int:
    """Regular orientations whose step turns a finger by at most a cell over the target.

    A finger touches the target within the target's radius of its centre (and
    within the gripper's :attr:`~omplgrasp.gripper.Gripper.radius` of the grasp
    centre): the step ``1 / min(the two radii)`` (radians) moves its contact by
    at most a cell.

    Parameters
    ----------
    checker : GraspChecker
        The gripper and the target.
    bounds : (int, int)
        The fewest and the most orientations (:data:`REGULAR_ORIENTATIONS`).

    Returns
    -------
    int
    """
    _, _, radius = _extent(checker)
    reach = min(radius, checker.gripper.radius)
    return int(min(bounds[1], max(bounds[0], math.ceil(2 * math.pi * reach))))


def face_orientations(target: np.ndarray, *, axes: int = FACE_AXES, share: float = FACE_SHARE) -> np.ndarray:
    """Orientations whose closing axis is normal to the target's dominant faces.

    The target's contours (holes included) are cut into straight runs
    (``cv2.approxPolyDP``, 1 cell; neighbouring runs within :data:`FACE_MERGE`
    that stay within a cell of one line are one), each run's direction fitted
    to its contour cells (least squares: a staircase edge gives its true
    slope).  A face is a run at least :data:`FACE_LENGTH` long and 1.25 times
    the longest chord within a cell of a circle of the target's radius (a
    round contour has none); the faces vote, by length, for their normal's
    direction (modulo a half turn, 1-degree bins, smoothed over 3); each peak
    holding at least ``share`` of the voted length is a face direction
    ``alpha`` (the length-weighted mean of its faces' normals), the strongest
    ``axes`` of them giving ``alpha`` and ``alpha + pi`` (the palm on either
    side).

    Parameters
    ----------
    target : (H, W) bool array
        The target's cells.
    axes : int
        The most face directions.
    share : float
        The least share of the voted length a face direction holds.

    Returns
    -------
    (M,) float array
        Orientations ``theta`` (radians, wrapped to ``[-pi, pi)``, sorted), ``M`` even.
    """
    rows, cols = np.nonzero(target)
    if len(rows) == 0 or axes < 1:
        return np.zeros(0)
    radius = float(np.hypot(cols - cols.mean(), rows - rows.mean()).max()) + 1.0
    normals, lengths = _face_runs(target, max(FACE_LENGTH, 2.5 * math.sqrt(2 * radius)))
    if len(normals) == 0:
        return np.zeros(0)
    bins = np.floor(normals / math.pi * 180).astype(int) % 180
    votes = np.bincount(bins, lengths, minlength=180)
    smooth = votes + np.roll(votes, 1) + np.roll(votes, -1)
    peaks = np.flatnonzero((smooth >= np.roll(smooth, 1)) & (smooth > np.roll(smooth, -1)))
    peaks = peaks[smooth[peaks] >= share * lengths.sum()]
    out: list[float] = []
    for b in peaks[np.argsort(-smooth[peaks], kind="stable")][:axes]:
        near = np.abs((bins - b + 90) % 180 - 90) <= 1  # the runs of the peak's 3 bins
        doubled = 2 * normals[near]  # directions modulo a half turn: a mean of doubled angles
        alpha = 0.5 * math.atan2(
            float(np.sum(lengths[near] * np.sin(doubled))), float(np.sum(lengths[near] * np.cos(doubled)))
        )
        out += [float(wrap(alpha)), float(wrap(alpha + math.pi))]
    return np.sort(np.asarray(out))


def _face_runs(target: np.ndarray, shortest: float) -> tuple[np.ndarray, np.ndarray]:
    """The normal directions (radians, modulo a half turn) and lengths of the straight runs
    of the target's contours at least ``shortest`` long."""
    img = np.ascontiguousarray(target, dtype=np.uint8)
    contours, _ = cv2.findContours(img, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    normals, lengths = [], []
    for contour in contours:
        pts = contour[:, 0, :].astype(float)
        if len(pts) < 4:
            continue
        cut = _indices_on(pts, cv2.approxPolyDP(contour, 1.0, True)[:, 0, :])
        runs = [_run(pts, a, b) for a, b in zip(cut, cut[1:] + cut[:1])]
        i = 0
        while len(runs) > 1 and i < len(runs):
            j = (i + 1) % len(runs)
            merged = _run(pts, runs[i][0], runs[j][1])
            apart = 0.5 * abs(float(wrap(2 * (runs[i][2] - runs[j][2]))))  # directions: modulo pi
            if apart < FACE_MERGE and merged[4] <= 1.0:
                runs[i] = merged  # one straight edge cut in two: fit it whole
                del runs[j]
                i = max(0, i - 1) if j > i else i - 1
            else:
                i += 1
        for _, _, direction, length, _ in runs:
            if length >= shortest:
                normals.append((direction + math.pi / 2) % math.pi)
                lengths.append(length)
    return np.asarray(normals, float), np.asarray(lengths, float)


def _run(pts: np.ndarray, a: int, b: int) -> tuple[int, int, float, float, float]:
    """``(a, b, direction, length, deviation)`` of the run of the closed contour ``pts`` from
    index ``a`` to ``b``: its direction fitted (least squares) to its cells but the corner
    ones, and their largest distance from that line."""
    run = pts[a : b + 1] if b > a else np.vstack([pts[a:], pts[: b + 1]])
    length = float(np.hypot(*(run[-1] - run[0])))
    inner = run[1:-1] if len(run) >= 6 else run
    dx, dy = (inner - inner.mean(axis=0)).T
    direction = 0.5 * math.atan2(2 * float(dx @ dy), float(dx @ dx - dy @ dy))
    deviation = float(np.abs(dy * math.cos(direction) - dx * math.sin(direction)).max())
    return a, b, direction, length, deviation


def _indices_on(pts: np.ndarray, corners: np.ndarray) -> list[int]:
    """The indices in the closed contour ``pts`` of ``corners`` (points of it, in its order)."""
    out: list[int] = []
    at = 0
    for c in corners:
        hits = np.flatnonzero((pts == c).all(axis=1))
        after = hits[hits >= at]
        i = int(after[0] if len(after) else hits[0])
        out.append(i)
        at = i
    return out


def lattice_size(checker: GraspChecker, *, orientations: int, spacing: float, openings: int) -> int:
    """The number of poses :func:`lattice` makes, without making them.

    Parameters
    ----------
    checker : GraspChecker
        The gripper and the target the lattice is laid around.
    orientations : int
        Orientations ``theta = 2 pi k / orientations`` (radians).
    spacing : float
        Distance (cells) between the lattice lines of grasp centres.
    openings : int
        Pre-grasp openings, from ``max_opening`` down to a third of it (at
        least ``min_opening``).

    Returns
    -------
    int
    """
    g = checker.gripper
    _, _, radius = _extent(checker)
    lo, hi = g.face_extent
    nv = len(np.arange(-radius - hi, radius - lo + spacing, spacing))
    nu = sum(math.ceil((2 * radius + d + 1e-9) / max(1.0, d / 4)) for d in _openings(g, openings))
    return orientations * nv * nu


def lattice(checker: GraspChecker, *, orientations: int, spacing: float, openings: int) -> np.ndarray:
    """Pre-grasp poses ``(x, y, theta, d)`` around the target, as an (N, 4) array.

    For each orientation, grasp centres lie on lines parallel to the closing
    axis ``spacing`` cells apart (a quarter opening apart along each line),
    covering every pose whose gap can hold a target cell.

    Parameters
    ----------
    checker : GraspChecker
        The gripper and the target the lattice is laid around.
    orientations : int
        Orientations ``theta = 2 pi k / orientations`` (radians).
    spacing : float
        Distance (cells) between the lattice lines of grasp centres.
    openings : int
        Pre-grasp openings, from ``max_opening`` down to a third of it (at
        least ``min_opening``).

    Returns
    -------
    (N, 4) float array
        Orientation by orientation, ``N`` = :func:`lattice_size`.
    """
    thetas = _regular(orientations)
    blocks = _orientation_poses(checker, thetas, spacing=spacing, openings=openings, tight=False)
    return np.concatenate([poses for poses, _ in blocks])


def _regular(orientations: int) -> np.ndarray:
    return np.array([float(wrap(2 * math.pi * k / orientations)) for k in range(orientations)])


def _orientation_poses(
    checker: GraspChecker, thetas: np.ndarray, *, spacing: float, openings: int, tight: bool
) -> Iterator[tuple[np.ndarray, int]]:
    """The poses of :func:`lattice` at each of ``thetas``, one (N, 4) array per
    orientation, and how many of them (its last rows) are tight fits (``tight``)."""
    g = checker.gripper
    cx, cy, cols, rows = _target_cells(checker)
    radius = _extent(checker)[2]
    lo, hi = g.face_extent
    ds = _openings(g, openings)
    vs = np.arange(-radius - hi, radius - lo + spacing, spacing)
    for theta in thetas:
        c, s = math.cos(theta), math.sin(theta)
        out = []
        for d in ds:
            us = np.arange(-radius - d / 2, radius + d / 2 + 1e-9, max(1.0, d / 4))
            uu, vv = np.meshgrid(us, vs)
            out.append((uu.ravel(), vv.ravel(), d))
        n_tight = 0
        if tight:
            du, dv = cols - cx, rows - cy
            k, umin, umax = _clusters(du * c + dv * s, dv * c - du * s, vs, lo, hi, spacing, g.finger_thickness)
            for d in ds:
                width, margin = umax - umin, 0.5 * (d - (umax - umin))
                fit = (width < d) & (margin < 0.5 * max(1.0, d / 4))  # the lattice's line may miss it
                out.append((0.5 * (umin + umax)[fit], vs[k[fit]], d))
                n_tight += int(fit.sum())
        poses = []
        for u, v, d in out:
            x, y = cx + u * c - v * s, cy + u * s + v * c
            poses.append(np.stack([x, y, np.full_like(x, theta), np.full_like(x, d)], axis=1))
        yield np.concatenate(poses), n_tight


def _clusters(
    u: np.ndarray, v: np.ndarray, vs: np.ndarray, lo: float, hi: float, spacing: float, gap: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The target's extents between the fingers: ``(line, u_min, u_max)`` of each cluster of
    target cells (``(u, v)`` along and across the closing axis) in the slab ``v in
    [vs[line] + lo, vs[line] + hi]`` of each line, its cells' gaps along ``u`` at most
    ``gap`` (a finger does not fit between them).  The slabs are whole ``spacing``-wide bins
    of ``v`` (the slab's ends rounded out), the extents exact."""
    m = max(1, math.ceil((hi - lo) / spacing - 1e-9))  # the bins of a slab
    jb = np.floor((v - (vs[0] + lo)) / spacing + 1e-9).astype(np.int64)
    u0 = math.floor(float(u.min()))
    ib = np.floor(u - u0).astype(np.int64)
    from scipy import ndimage  # scipy.ndimage: when tight fits are enumerated

    shape = (len(vs), int(ib.max()) + 1)
    low, high = np.full(shape, np.inf), np.full(shape, -np.inf)
    inside = jb < len(vs)
    np.minimum.at(low, (jb[inside], ib[inside]), u[inside])
    np.maximum.at(high, (jb[inside], ib[inside]), u[inside])
    # slab k: the bins k .. k + m - 1 (exact per-bin extremes, their extremes over the window)
    low = ndimage.minimum_filter1d(low, m, axis=0, mode="constant", cval=np.inf, origin=-(m // 2))
    high = ndimage.maximum_filter1d(high, m, axis=0, mode="constant", cval=-np.inf, origin=-(m // 2))
    line, col = np.nonzero(np.isfinite(low))  # row-major: by line, then along u
    a, b = low[line, col], high[line, col]
    new = np.ones(len(line), bool)
    new[1:] = (line[1:] != line[:-1]) | (a[1:] - b[:-1] > gap)
    first = np.flatnonzero(new)
    last = np.append(first[1:] - 1, len(line) - 1)
    return line[first], a[first], b[last]


def enumerate_grasps(
    checker: GraspChecker, focus: np.ndarray, **lattice: int | float | bool | Callable[[], bool] | None
) -> list[Candidate]:
    """Every stable grasp of the lattice: ``enumerate_lattice(checker, focus, **lattice).candidates``.

    Parameters
    ----------
    checker : GraspChecker
    focus : (H, W) int32 array
        The focus field ``Vf`` that ranks the grasps.
    **lattice
        The keywords of :func:`enumerate_lattice` (``orientations``,
        ``spacing``, ``openings``, ``dedupe_cells``, ``stop``, ``faces``, ``tight``).

    Returns
    -------
    list of Candidate
        Every stable, collision-free grasp closed from a collision-free
        pre-grasp of the lattice, ranked by focus distance (then by the
        overlap, larger first).
    """
    return enumerate_lattice(checker, focus, **lattice).candidates


def enumerate_lattice(
    checker: GraspChecker,
    focus: np.ndarray,
    *,
    orientations: int = 36,
    spacing: float = 1.0,
    openings: int = 3,
    dedupe_cells: float = 1.0,
    stop: Callable[[], bool] | None = None,
    keep: Callable[[np.ndarray], np.ndarray] | None = None,
    faces: bool = False,
    tight: bool = False,
) -> Enumeration:
    """Every stable grasp of the lattice, and what the lattice covered.

    Every stable, collision-free grasp closed from a collision-free pre-grasp
    of the lattice (:func:`lattice`), and with ``faces`` and ``tight`` of the
    face-aligned orientations and the tight-fit centres.

    Parameters
    ----------
    checker : GraspChecker
        The gripper, the scene and the stability test.
    focus : (H, W) int32 array
        The focus field ``Vf`` that ranks the grasps.
    orientations : int
        Orientations ``theta = 2 pi k / orientations`` (radians).
    spacing : float
        Distance (cells) between the lattice lines of grasp centres.
    openings : int
        Pre-grasp openings tried, from ``max_opening`` down to a third of it.
    dedupe_cells : float
        Grasps whose centres round to the same ``dedupe_cells`` cell, at the
        same orientation, count once.
    stop : callable, optional
        Asked before each batch of at most :data:`BATCH_POSES` poses (an
        ``ob.PlannerTerminationCondition`` is such a function); when it says
        True the enumeration ends there, ``complete`` False, with the grasps
        found so far.
    keep : callable, optional
        Given an (N, 4) batch of pre-grasp poses, the (N,) bool mask of those to
        try (say, those a navigation function can reach); the others are passed by
        and not counted in ``poses``.
    faces : bool
        Also the orientations of :func:`face_orientations` (after the regular
        ones; those that turn a finger by less than a quarter cell from a
        regular one are left out), with the same lines of centres.
    tight : bool
        Also, on each line and for each opening, a pre-grasp centred on each
        extent of the target between the fingers that fits the opening with a
        margin (each side) under half the line's spacing of centres: the line's
        own centres may pass it by.

    Returns
    -------
    Enumeration
        ``candidates`` ranked by focus distance (then by the overlap, larger first).
    """
    thetas = _regular(orientations)
    extra = np.zeros(0)
    if faces:
        _, _, radius = _extent(checker)
        extra = face_orientations(checker.scene.target)
        apart = np.abs(wrap(extra[:, None] - thetas[None, :]))
        extra = extra[apart.min(axis=1, initial=math.inf) * radius >= 0.25]
    found: dict[tuple, Candidate] = {}
    covered = poses = n_tight = 0
    stopped = False
    blocks = _orientation_poses(
        checker, np.concatenate([thetas, extra]), spacing=spacing, openings=openings, tight=tight
    )
    for block, tail in blocks:
        is_tight = np.arange(len(block)) >= len(block) - tail
        for i in range(0, len(block), BATCH_POSES):
            if stop is not None and stop():
                stopped = True
                break
            pre, fit = block[i : i + BATCH_POSES], is_tight[i : i + BATCH_POSES]
            if keep is not None:
                kept = keep(pre)
                pre, fit = pre[kept], fit[kept]
            poses += len(pre)
            n_tight += int(fit.sum())
            _close(checker, focus, pre, dedupe_cells, found)
        if stopped:
            break
        covered += 1
    ranked = sorted(found.values(), key=lambda c: (c.focus_distance, -c.grasp.overlap, c.q))
    return Enumeration(
        ranked,
        int(orientations),
        float(spacing),
        int(openings),
        covered,
        poses,
        not stopped,
        faces=len(extra),
        tight=n_tight if tight else None,
    )


def _close(checker: GraspChecker, focus: np.ndarray, pre: np.ndarray, dedupe_cells: float, found: dict):
    """Close the fingers from the free poses of ``pre``; add the stable grasps to ``found``."""
    pre = pre[checker.collider.codes(pre, early=True) == 0]
    if len(pre) == 0:
        return
    codes, closed, info = checker.close_many(pre)
    for i in np.flatnonzero(codes == 0):
        q = closed[i]
        key = (round(q[0] / dedupe_cells), round(q[1] / dedupe_cells), round(q[2], 6))
        grasp = checker.result(q, 0, info[i])
        cand = Candidate(grasp, tuple(float(v) for v in pre[i]), focus_distance(focus, q))
        old = found.get(key)
        if old is None or cand.grasp.overlap > old.grasp.overlap:
            found[key] = cand
