"""Antipodal grasp sampling on the target's contour, the two-phase baseline's other generator.

This is the candidate generator that practitioners use in place of a lattice
(Dex-Net / GQ-CNN's ``AntipodalDepthImageGraspSampler``, GPD's friction-cone
antipodal test), on the grid:

1. **Contour points.** The target's contour cells (``cv2.findContours``,
   outer borders and holes) with the sub-cell normal of
   :func:`omplgrasp.grasp.surface_normals`, turned to point into the target
   (the side of the normal line that holds more target cells).
2. **Pairs.** Each of ``samples`` first contacts ``p1`` is drawn uniformly
   from the contour points, and its partner ``p2`` uniformly from the
   contour points that make an *antipodal* pair with it
   (:func:`antipodal`): the line between them lies inside both friction
   cones, of half-angle ``atan(mu)`` around the inward normals (``mu`` =
   ``gripper.friction``; :data:`MIN_HALF_ANGLE` when ``mu = 0``), and the
   width ``|p2 - p1| + 1`` (cell extents, as the fingers measure it: the
   inner faces touch the cells' outer edges) lies in ``min_opening ..
   max_opening``.  A first contact without such a partner gives no pair.
3. **Grasps.** Each distinct pair gives open poses ``q = (x, y, theta, d)``
   with the closing axis ``u`` along ``p1 -> p2``, approached from either
   side (``theta`` and ``theta + pi``), the contacts at :data:`DEPTHS` along
   the inner faces, and the widest collision-free opening among
   ``max_opening`` and ``width +`` :data:`omplgrasp.approach.OPENINGS` (the
   hand approaches wide open where it can).  The fingers are
   closed there with :meth:`omplgrasp.grasp.GraspChecker.close_many`, the
   stability test of every planner of the package; the stable grasps are
   deduplicated and ranked by focus distance, as the lattice's are
   (:func:`omplgrasp.candidates.enumerate_lattice`).

Sampling is deterministic for a seed.  It is finite and proves nothing: a
target without a sampled stable grasp may have one between the samples
(:meth:`Sampling.describe` says what was sampled).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .angles import wrap
from .approach import OPENINGS
from .candidates import BATCH_POSES, Candidate, focus_distance
from .grasp import GraspChecker, surface_normals

__all__ = [
    "DEFAULT_SAMPLES",
    "DEPTHS",
    "MIN_HALF_ANGLE",
    "ContactPairs",
    "Sampling",
    "antipodal",
    "contour_points",
    "cone_half_angle",
    "pair_poses",
    "sample_antipodal",
    "sample_pairs",
]

#: First contacts drawn by default (``planner.samples``).
DEFAULT_SAMPLES = 2000
#: Half-angle (rad) of the friction cones of the pair test when ``mu = 0`` (or
#: ``atan(mu)`` is smaller): the error of the fitted contour normals on the grid
#: (on the straight faces of a box at 19 orientations: 99 % within 0.029 rad, all
#: within 0.054).  The grasps themselves are checked frictionless.
MIN_HALF_ANGLE = 0.05
#: Where the contact line lies along the inner faces, in half face lengths from the
#: middle of the face (negative: towards the palm): from near the palm to near the
#: fingertips, as GPD's hand search tries depths (a palm in the plane clears a long
#: target only when the contacts lie near the fingertips).
DEPTHS = (-0.9, -0.6, -0.3, 0.0, 0.3, 0.6, 0.9)
#: Grasps whose centres round to the same cell and orientations to the same
#: multiple of this angle (rad) count once (the one of larger overlap is kept).
DEDUPE_THETA = 0.02
#: First contacts x contour points tested at once (bounds the memory of :func:`sample_pairs`).
_CHUNK_PAIRS = 1 << 20


def cone_half_angle(friction: float) -> float:
    """The half-angle (rad) of the friction cones of the pair test:
    ``atan(mu)``, and :data:`MIN_HALF_ANGLE` when that is smaller."""
    return max(math.atan(float(friction)), MIN_HALF_ANGLE)


def contour_points(target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The target's contour cells and their inward unit normals.

    Parameters
    ----------
    target : (H, W) bool array

    Returns
    -------
    points, normals : (N, 2) float arrays
        Cell centres ``(x, y)`` of the contour cells that have a normal
        (:func:`omplgrasp.grasp.surface_normals`), each cell once, in raster
        order; the normals point into the target: of the cells at one and two
        cells along the normal line, more are target cells on its side.
        Cells where both sides hold as many (a part one cell thin) are left out.
    """
    normals = surface_normals(target)
    rows, cols = np.nonzero(~np.isnan(normals[..., 0]))
    pts = np.column_stack([cols, rows]).astype(np.float64)
    n = normals[rows, cols]
    h, w = target.shape

    def inside(q: np.ndarray) -> np.ndarray:
        c = np.floor(q[:, 0] + 0.5).astype(np.int64)
        r = np.floor(q[:, 1] + 0.5).astype(np.int64)
        ok = (c >= 0) & (c < w) & (r >= 0) & (r < h)
        out = np.zeros(len(q), bool)
        out[ok] = target[r[ok], c[ok]]
        return out

    score = sum(inside(pts + t * n).astype(int) - inside(pts - t * n) for t in (1.0, 2.0))
    keep = score != 0
    return pts[keep], n[keep] * np.sign(score[keep])[:, None]


def antipodal(p1, n1, p2, n2, half_angle: float) -> np.ndarray:
    """Whether contact pairs are antipodal: the line between the contacts lies
    inside both friction cones.

    Parameters
    ----------
    p1, n1, p2, n2 : (..., 2) array_like
        Contact points ``(x, y)`` and their inward unit normals.
    half_angle : float
        Half-angle (rad) of the friction cones.

    Returns
    -------
    bool array
        ``n1 . (p2 - p1) >= cos(half_angle) |p2 - p1|`` and
        ``n2 . (p1 - p2) >= cos(half_angle) |p2 - p1|``, with ``p1 != p2``.
    """
    axis = np.asarray(p2, float) - np.asarray(p1, float)
    length = np.hypot(axis[..., 0], axis[..., 1])
    c = math.cos(half_angle)
    a1 = (np.asarray(n1, float) * axis).sum(axis=-1)
    a2 = -(np.asarray(n2, float) * axis).sum(axis=-1)
    return (length > 0) & (a1 >= c * length - 1e-12) & (a2 >= c * length - 1e-12)


@dataclass(frozen=True)
class ContactPairs:
    """The distinct antipodal pairs of :func:`sample_pairs`, and what was sampled.

    ``p1``, ``p2`` are the contact points ``(x, y)`` and ``n1``, ``n2`` their
    inward normals, ``(K, 2)`` each; ``samples`` first contacts were drawn
    (of ``points`` contour points) with cones of ``half_angle`` radians.
    """

    p1: np.ndarray = field(repr=False)
    p2: np.ndarray = field(repr=False)
    n1: np.ndarray = field(repr=False)
    n2: np.ndarray = field(repr=False)
    samples: int
    points: int
    half_angle: float
    complete: bool = True

    def __len__(self) -> int:
        return len(self.p1)

    @property
    def width(self) -> np.ndarray:
        """The widths of the pairs as the fingers measure them: ``|p2 - p1| + 1``."""
        return np.hypot(*(self.p2 - self.p1).T) + 1.0


def sample_pairs(
    target: np.ndarray,
    *,
    half_angle: float,
    min_width: float,
    max_width: float,
    samples: int = DEFAULT_SAMPLES,
    seed: int | None = 0,
    stop: Callable[[], bool] | None = None,
) -> ContactPairs:
    """Antipodal contact pairs on the target's contour (steps 1 and 2 of the module docstring).

    Parameters
    ----------
    target : (H, W) bool array
    half_angle : float
        Half-angle (rad) of the friction cones (:func:`cone_half_angle`).
    min_width, max_width : float
        The pair's width ``|p2 - p1| + 1`` must lie in this range (cells).
    samples : int
        First contacts drawn.
    seed : int or None
        Seed of ``numpy.random.default_rng``: the same seed, the same pairs.
    stop : callable, optional
        Asked between chunks of first contacts; when it says True the pairs
        found so far are returned, ``complete`` False.

    Returns
    -------
    ContactPairs
        Each unordered pair once (the pair ``(p2, p1)`` is the same grasps as ``(p1, p2)``).
    """
    pts, nrm = contour_points(target)
    rng = np.random.default_rng(seed)
    first = rng.integers(0, len(pts), size=samples) if len(pts) else np.zeros(0, np.int64)
    pick = rng.random(len(first))
    cos = math.cos(half_angle)
    found = []
    drawn = 0
    chunk = max(1, _CHUNK_PAIRS // max(1, len(pts)))
    for s in range(0, len(first), chunk):
        if stop is not None and stop():
            break
        i = first[s : s + chunk]
        axis = pts[None, :, :] - pts[i, None, :]  # (c, N, 2)
        length = np.hypot(axis[..., 0], axis[..., 1])
        ok = (length + 1.0 >= min_width) & (length + 1.0 <= max_width) & (length > 0)
        ok &= (axis * nrm[i, None, :]).sum(axis=-1) >= cos * length - 1e-12
        ok &= -(axis * nrm[None, :, :]).sum(axis=-1) >= cos * length - 1e-12
        count = ok.sum(axis=1)
        has = np.flatnonzero(count)
        # the partner: the k-th antipodal point of the row, k uniform in 0 .. count - 1
        k = np.floor(pick[s : s + chunk][has] * count[has]).astype(np.int64)
        rank = np.cumsum(ok[has], axis=1) - 1
        j = np.argmax(ok[has] & (rank == k[:, None]), axis=1)
        found.append(np.column_stack([i[has], j]))
        drawn += len(i)
    ij = np.concatenate(found) if found else np.zeros((0, 2), np.int64)
    ij = np.unique(np.sort(ij, axis=1), axis=0)  # unordered pairs, each once, in a fixed order
    a, b = ij[:, 0], ij[:, 1]
    return ContactPairs(
        pts[a], pts[b], nrm[a], nrm[b], drawn, len(pts), float(half_angle), drawn == len(first)
    )


def pair_poses(pairs: ContactPairs, gripper) -> np.ndarray:
    """The open poses of each pair (step 3 of the module docstring), before the collision test.

    Returns
    -------
    (K, 2 * len(DEPTHS), len(OPENINGS) + 1, 4) array
        For pair ``k``, approach side and depth ``g`` and opening ``o``
        (``max_opening``, then ``width +`` :data:`~omplgrasp.approach.OPENINGS`
        from the widest), the pose ``(x, y, theta, d)``; ``theta`` in ``[-pi, pi)``.
    """
    mid = 0.5 * (pairs.p1 + pairs.p2)
    axis = pairs.p2 - pairs.p1
    theta = np.arctan2(axis[:, 1], axis[:, 0])
    lo, hi = gripper.face_extent
    depths = 0.5 * (lo + hi) + 0.5 * (hi - lo) * np.asarray(DEPTHS)
    top = float(gripper.max_opening)
    extra = np.asarray([math.inf, *sorted(OPENINGS, reverse=True)])
    openings = np.minimum(top, pairs.width[:, None] + extra[None, :])
    out = []
    for side in (theta, theta + math.pi):  # finger 1 at p1, or at p2 (the other approach side)
        side = wrap(side)
        v = np.column_stack([-np.sin(side), np.cos(side)])
        for depth in depths:  # the contacts at v = depth in the gripper frame
            centre = mid - depth * v
            q = np.empty((len(mid), openings.shape[1], 4))
            q[..., 0] = centre[:, None, 0]
            q[..., 1] = centre[:, None, 1]
            q[..., 2] = side[:, None]
            q[..., 3] = openings
            out.append(q)
    if not out or len(mid) == 0:
        return np.zeros((0, 2 * len(DEPTHS), len(OPENINGS) + 1, 4))
    return np.stack(out, axis=1)


@dataclass(frozen=True)
class Sampling:
    """What :func:`sample_antipodal` sampled, and the grasps it found.

    ``candidates`` are ranked by focus distance (then by the overlap, larger
    first); of the ``poses`` open poses tried, ``closed`` (the widest free
    opening of each pair, side and depth) were closed; ``complete`` when the
    ``stop`` condition did not cut the sampling short.
    """

    candidates: list[Candidate] = field(repr=False)
    pairs: ContactPairs
    samples: int
    poses: int
    closed: int
    complete: bool

    def describe(self) -> str:
        """What was sampled, e.g. ``2000 first contacts sampled on 212 contour points, 64
        antipodal pairs (friction cone half-angle 0.05 rad, width within the opening), 1536
        open poses tried, 310 free ones closed``."""
        p = self.pairs
        drawn = f"{p.samples} of {self.samples}" if not self.complete else f"{p.samples}"
        return (
            f"{drawn} first contacts sampled on {p.points} contour points, {len(p)} antipodal pairs "
            f"(friction cone half-angle {p.half_angle:.3g} rad, width within the opening), "
            f"{self.poses} open poses tried, {self.closed} free ones closed"
        )


def sample_antipodal(
    checker: GraspChecker,
    focus: np.ndarray,
    *,
    samples: int = DEFAULT_SAMPLES,
    seed: int | None = 0,
    dedupe_cells: float = 1.0,
    stop: Callable[[], bool] | None = None,
) -> Sampling:
    """Stable grasps from antipodal contact pairs on the target's contour (the module docstring).

    Parameters
    ----------
    checker : GraspChecker
        Its scene, gripper and stability test (``min_overlap``, ``friction``:
        the cones' ``mu`` too).
    focus : (H, W) int32 array
        The focus field ``Vf`` that ranks the grasps.
    samples : int
        First contacts drawn (:data:`DEFAULT_SAMPLES`); each gives at most one pair.
    seed : int or None
        The same seed, the same grasps.
    dedupe_cells : float
        Grasps whose centres round to the same ``dedupe_cells`` cell, with
        orientations in the same :data:`DEDUPE_THETA` bin, count once.
    stop : callable, optional
        Asked between chunks of samples and batches of at most
        :data:`~omplgrasp.candidates.BATCH_POSES` poses (an
        ``ob.PlannerTerminationCondition`` is such a function); when it says
        True the grasps found so far are returned, ``complete`` False.

    Returns
    -------
    Sampling
    """
    g = checker.gripper
    pairs = sample_pairs(
        checker.scene.target,
        half_angle=cone_half_angle(checker.friction),
        min_width=float(g.min_opening),
        max_width=float(g.max_opening),
        samples=int(samples),
        seed=seed,
        stop=stop,
    )
    stopped = not pairs.complete
    poses = pair_poses(pairs, g)
    groups = poses.reshape(-1, poses.shape[-2], 4)  # (pair, side, depth) x openings
    found: dict[tuple, Candidate] = {}
    tried = closed_poses = 0
    per_batch = max(1, BATCH_POSES // groups.shape[1]) if len(groups) else 1
    for s in range(0, len(groups), per_batch):
        if stopped or (stop is not None and stop()):
            stopped = True
            break
        block = groups[s : s + per_batch]
        tried += block.shape[0] * block.shape[1]
        free = (checker.collider.codes(block.reshape(-1, 4), early=True) == 0).reshape(block.shape[:2])
        has = free.any(axis=1)
        pre = block[has, np.argmax(free[has], axis=1)]  # the widest free opening of each group
        closed_poses += len(pre)
        if len(pre) == 0:
            continue
        codes, closed, info = checker.close_many(pre)
        for i in np.flatnonzero(codes == 0):
            q = closed[i]
            key = (round(q[0] / dedupe_cells), round(q[1] / dedupe_cells), round(q[2] / DEDUPE_THETA))
            cand = Candidate(
                checker.result(q, 0, info[i]), tuple(float(v) for v in pre[i]), focus_distance(focus, q)
            )
            old = found.get(key)
            if old is None or cand.grasp.overlap > old.grasp.overlap:
                found[key] = cand
    ranked = sorted(found.values(), key=lambda c: (c.focus_distance, -c.grasp.overlap, c.q))
    return Sampling(ranked, pairs, int(samples), tried, closed_poses, not stopped)
