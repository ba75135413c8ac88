"""Exhaustive enumeration of stable grasps on a lattice of poses.

The ground truth of grasp quality, and the candidate generator of the
classical two-phase baseline: for every orientation of a lattice and every
grasp-centre position near the target, open the gripper (pre-grasp), and if
that pose is collision-free close the fingers there and test the grasp.
Stable grasps are deduplicated and ranked by closeness to the focus point.

Besides the regular orientations, the enumeration can try orientations
normal to the target's dominant faces
(:func:`omplgrasp.coverage.face_orientations`: a regular step misses a face
a fraction of a step off its lattice) and pre-grasps centred on the target's
extent between the fingers (tight fits: a part nearly as wide as the opening
fits at one centre only, which a line of centres a quarter opening apart
passes by), and pass by the poses with no target between the fingers;
:func:`regular_orientations` is a regular step that follows the target's and
the gripper's sizes.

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

import numpy as np

from .angles import wrap
from .coverage import Slabs, face_orientations
from .grasp import GraspCheck, GraspChecker
from .raster import cells_of

if TYPE_CHECKING:
    from .gripper import Configuration

__all__ = [
    "Candidate",
    "Enumeration",
    "enumerate_grasps",
    "enumerate_lattice",
    "focus_distance",
    "lattice_size",
    "regular_orientations",
]

#: Poses tested per batch of :func:`enumerate_lattice`; ``stop`` is asked before each batch.
BATCH_POSES = 20_000
#: The slab arrays of at most this many cells are made at once (:class:`~omplgrasp.coverage.Slabs`).
SLAB_CELLS = 2_000_000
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
        (:func:`~omplgrasp.coverage.face_orientations`).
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
    """The target's centroid ``(cx, cy)`` and the radius the lattice is laid within: the
    largest distance of a cell centre from the centroid plus a cell of margin (a cell's
    own extent, and the "within a cell" of ``prune``).  The margin is the radius of a
    target of a few cells (1.5 for two cells 0.5 from their centroid, 3x); on larger
    targets it adds a cell.  The paper's lattice is laid from it (its poses' offsets
    along each line follow the radius), as :func:`regular_orientations`' step is."""
    cx, cy, cols, rows = _target_cells(checker)
    return cx, cy, float(np.sqrt((cols - cx) ** 2 + (rows - cy) ** 2).max()) + 1.0


def _target_cells(checker: GraspChecker) -> tuple[float, float, np.ndarray, np.ndarray]:
    """The target's centroid ``(cx, cy)`` and its cells' columns and rows."""
    rows, cols = cells_of(checker.scene.target)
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
    checker: GraspChecker,
    thetas: np.ndarray,
    *,
    spacing: float,
    openings: int,
    tight: bool,
    prune: bool = False,
) -> Iterator[tuple[np.ndarray, int]]:
    """The poses of :func:`lattice` at each of ``thetas`` (with ``prune``, those whose gap may
    hold a target cell), one (N, 4) array per orientation, and how many of them (its last
    rows) are tight fits (``tight``)."""
    g = checker.gripper
    cx, cy, cols, rows = _target_cells(checker)
    radius = _extent(checker)[2]
    lo, hi = g.face_extent
    ds = _openings(g, openings)
    vs = np.arange(-radius - hi, radius - lo + spacing, spacing)
    du, dv = cols - cx, rows - cy
    chunk = max(1, SLAB_CELLS // (len(vs) * (int(2 * radius / max(1.0, g.finger_thickness)) + 2)))
    slabs = fits = None
    for n, theta in enumerate(thetas):
        c, s = math.cos(theta), math.sin(theta)
        o = n % chunk
        if (tight or prune) and o == 0:
            cs, ss = np.cos(thetas[n : n + chunk])[:, None], np.sin(thetas[n : n + chunk])[:, None]
            slabs = Slabs(du * cs + dv * ss, dv * cs - du * ss, vs, lo, hi, spacing, g.finger_thickness)
            fits = slabs.clusters() if tight else None
        out = []
        for d in ds:
            us = np.arange(-radius - d / 2, radius + d / 2 + 1e-9, max(1.0, d / 4))
            uu, vv = np.meshgrid(us, vs)
            if prune:
                holds = slabs.holds(o, us, d)
                out.append((uu[holds], vv[holds], d))
            else:
                out.append((uu.ravel(), vv.ravel(), d))
        n_tight = 0
        if tight:
            mine = fits[0] == o
            k, umin, umax = fits[1][mine], fits[2][mine], fits[3][mine]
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
    prune: bool = False,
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
        Also the orientations of :func:`~omplgrasp.coverage.face_orientations` (after the regular
        ones; those that turn a finger by less than a quarter cell from a
        regular one are left out), with the same lines of centres.
    tight : bool
        Also, on each line and for each opening, a pre-grasp centred on each
        extent of the target between the fingers that fits the opening with a
        margin (each side) under half the line's spacing of centres: the line's
        own centres may pass it by.
    prune : bool
        Pass by the lattice's poses whose gap holds no target cell (none within a
        cell of it: their closing meets nothing), not counted in ``poses``.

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
        checker, np.concatenate([thetas, extra]), spacing=spacing, openings=openings, tight=tight, prune=prune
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
