"""Up-front tests that end a run before any search, each with its reason.

Two cheap tests turn what would be a search until the time limit into a
result with a reason that says what is wrong:

- **Unreachable** (a proof: status ``infeasible``): every part of the
  gripper stays inside the free regions (8-connected free cells) its
  footprint starts in, since motions are free at every instant and a part
  cannot slip between two occupied cells (see :func:`proof_applies`; the
  test is skipped for grippers it does not hold for).  A
  grasp touches the target, so if none of those regions comes within
  :data:`REACH` cells of the target, no grasp is reachable: the target (or
  the start) is enclosed.  The labelling (seconds on a 8000 x 8000 grid)
  runs only when the problem's border field, which spreads from the
  target's border over free cells, reaches no cell of the start's
  footprint: where it reaches one, that region touches the target.
- **Too wide** (not a proof: status ``exhausted``): if a nearly convex
  target is wider than ``max_opening`` in every direction, only a corner or
  a gently tapering part could be held.  The grasp lattice enumeration
  (:func:`omplgrasp.candidates.enumerate_lattice`) looks for such a grasp;
  when it finds none, the run ends there.  That proves nothing: the grid's
  stability test takes a wedge shallower than about 20 degrees (half angle)
  for parallel sides, so such a target may have stable grasps, and they may
  lie between the lattice's orientations.  The reason says what the lattice
  covered.

Both watch the ``stop`` condition of the run (the planner's termination
condition): it is asked before the reachability labelling and between the
batches of the lattice, and a ``timeout`` diagnosis says where it came.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import cv2
import numpy as np

from . import raster
from .candidates import enumerate_lattice, lattice_size
from .fields import border_cells

if TYPE_CHECKING:
    from .grasp import GraspChecker
    from .gripper import Configuration, Gripper
    from .scene import Scene

__all__ = [
    "MAX_POSES",
    "MIN_SOLIDITY",
    "ORIENTATIONS",
    "REACH",
    "Diagnosis",
    "diagnose",
    "narrowest_width",
    "solidity",
    "start_regions",
]


class _FieldGrids(Protocol):
    border: np.ndarray  # the border field (cells, -1 unreached)
    focus: np.ndarray  # the focus field


class _Posed(Protocol):
    """What the tests read of a problem (a ``GraspProblem``): its model's scene,
    gripper, stability test and fields, and its start ``(x, y, theta, d)``."""

    @property
    def scene(self) -> Scene:
        """The target, the obstacles and the focus points on the grid."""

    @property
    def gripper(self) -> Gripper:
        """The gripper (cells)."""

    @property
    def checker(self) -> GraspChecker:
        """The stability test with the configured settings."""

    @property
    def fields(self) -> _FieldGrids:
        """The border and focus fields."""

    @property
    def start(self) -> Configuration | None:
        """The start ``(x, y, theta, d)`` (cells, radians), or None."""


#: A finger's cells lie at most this many cells from the target cells it touches.
REACH = 3

#: The "too wide" test enumerates the grasp lattice only for targets this
#: close to convex (area / convex hull area; a T or a wrench has narrower
#: parts worth searching for) and lattices of at most this many poses
#: (about 2 s of work), of :data:`ORIENTATIONS` orientations by default.
MIN_SOLIDITY = 0.85
MAX_POSES = 1_000_000
ORIENTATIONS = 36


@dataclass(frozen=True)
class Diagnosis:
    """The outcome of an up-front test that ends the run.

    ``status`` is ``infeasible`` (proved: no grasp can be reached),
    ``exhausted`` (a finite grasp lattice holds none; not a proof) or
    ``timeout`` (the stop condition came during the tests); ``reason`` says
    which test and what it covered.

    Attributes
    ----------
    status : str
        ``infeasible``, ``exhausted`` or ``timeout``.
    reason : str
        The result's reason, one line.
    code : str or None
        The result's ``reason_code`` (a :class:`omplgrasp.result.Reason`
        value) when it is not the status's usual one.
    """

    status: str
    reason: str
    code: str | None = None


def _start_cells(problem) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, cols)`` of the cells of the start's footprint."""
    rows, cols = [], []
    for pts in problem.gripper.templates.place(problem.start):
        cells = raster.polygon_cells(np.ascontiguousarray(pts), len(pts))
        cols.append(cells[:, 0])
        rows.append(cells[:, 1])
    return np.concatenate(rows), np.concatenate(cols)


def start_regions(problem: _Posed) -> tuple[np.ndarray, np.ndarray]:
    """The free regions of the grid and those that the start's footprint lies in.

    Parameters
    ----------
    problem : GraspProblem
        Its scene and its start.

    Returns
    -------
    labels : (H, W) int32 array
        The 8-connected labels of the free cells (0 on occupied cells).
    ids : int32 array
        The labels of the regions that the start's footprint lies in, sorted.
    """
    scene = problem.scene
    free = ~(scene.target | scene.obstacles)
    _, labels = cv2.connectedComponents(free.astype(np.uint8), connectivity=8, ltype=cv2.CV_32S)
    rows, cols = _start_cells(problem)
    ids = set(np.unique(labels[rows, cols]).tolist())
    ids.discard(0)
    return labels, np.array(sorted(ids), np.int32)


def narrowest_width(target: np.ndarray) -> float:
    """Smallest width (cells) of the target over all directions, as the fingers measure it.

    Parameters
    ----------
    target : (H, W) bool array
        A non-empty mask.

    Returns
    -------
    float
        The narrowest extent of the cell centres (over the directions of the
        convex hull's edges) plus one cell.
    """
    rows, cols = np.nonzero(raster.crop(target))
    pts = np.stack([cols, rows], axis=1).astype(np.float32)
    hull = cv2.convexHull(pts).reshape(-1, 2).astype(np.float64)
    if len(hull) < 3:  # a cell, or cells on a line
        return 1.0
    best = math.inf
    for i in range(len(hull)):
        a, b = hull[i], hull[(i + 1) % len(hull)]
        edge = b - a
        n = np.array([-edge[1], edge[0]]) / math.hypot(*edge)
        best = min(best, float(np.abs((hull - a) @ n).max()))
    return best + 1.0


def solidity(target: np.ndarray) -> float:
    """Area of the target over the area of its convex hull (of cell squares).

    Parameters
    ----------
    target : (H, W) bool array
        A non-empty mask.

    Returns
    -------
    float
        In ``(0, 1]``: 1 for a convex target.
    """
    rows, cols = np.nonzero(raster.crop(target))
    corners = np.concatenate(
        [np.stack([cols + dx, rows + dy], axis=1) for dx in (-0.5, 0.5) for dy in (-0.5, 0.5)]
    )
    hull = cv2.convexHull(corners.astype(np.float32))
    return float(len(rows) / max(cv2.contourArea(hull), 1.0))


def _unreachable(problem) -> str | None:
    """The reason the target is proved unreachable, or None."""
    scene = problem.scene
    labels, ids = start_regions(problem)
    near = cv2.dilate(scene.target.astype(np.uint8), np.ones((2 * REACH + 1,) * 2, np.uint8)) > 0
    if np.isin(labels[near], ids).any():
        return None
    edge = np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])
    if np.isin(edge, ids).any():
        return (
            "unreachable: the target is enclosed by obstacles; no collision-free motion from the "
            "start comes near it"
        )
    size = int(np.isin(labels, ids).sum())
    h, w = scene.shape
    return (
        f"unreachable: the start is enclosed by obstacles (its free region has {size} of the "
        f"{h * w} cells and does not reach the target); move the start"
    )


def proof_applies(gripper: Gripper) -> bool:
    """Whether the reachability proof holds for this gripper.

    It does for rectangular fingers and palm (if any) at least sqrt(2) cells
    across.  A cell centre that comes into such a part has a neighbour (of its 8) in
    the part too (a 90-degree corner reaches two of the eight directions, the
    farther at sqrt(2)), so as the gripper moves, the cells it covers grow
    only by neighbours of covered cells and never leave the free regions
    they started in.  A thinner part, or the sharp corner of a custom
    finger, could slip between two occupied cells.

    Parameters
    ----------
    gripper : Gripper

    Returns
    -------
    bool
    """
    least = math.sqrt(2.0)
    sizes = [gripper.finger_length, gripper.finger_thickness]
    if gripper.has_palm:
        sizes.append(gripper.palm_thickness)
    return gripper.finger_polygon is None and min(sizes) >= least


def diagnose(
    problem: _Posed, *, stop: Callable[[], bool] | None = None, orientations: int = ORIENTATIONS
) -> Diagnosis | None:
    """Why the problem is not worth a search, or None when these tests find no reason.

    Parameters
    ----------
    problem : GraspProblem
    stop : callable, optional
        The run's termination condition (an ``ob.PlannerTerminationCondition``
        or any function): asked before each costly step.
    orientations : int
        Orientations of the "too wide" grasp lattice (the two-phase pipeline
        passes its own, so that the test covers what its enumeration would).

    Returns
    -------
    Diagnosis or None
        The status and reason that end the run.
    """
    scene, gripper = problem.scene, problem.gripper
    stop = stop or (lambda: False)
    if scene.excluded.any() and not (border_cells(scene.target) & ~scene.excluded).any():
        return Diagnosis(
            "exhausted",
            f"excluded contour: scene.exclude_contour covers all {int(scene.excluded.sum())} contour cells "
            "of the target, and no finger may touch an excluded one; leave a part of the contour out",
            "excluded_contour",
        )
    # The border field spreads from the target's border over free cells only:
    # where it reaches a cell of the start's footprint, the start's free region
    # touches the target and the labelling below cannot prove anything.
    rows, cols = _start_cells(problem)
    if proof_applies(gripper) and not (problem.fields.border[rows, cols] >= 0).any():
        if stop():
            return Diagnosis(
                "timeout",
                "no stable grasp within the time limit: it came before the up-front test that the "
                "target is reachable",
            )
        reason = _unreachable(problem)
        if reason is not None:
            return Diagnosis("infeasible", reason)
    width = narrowest_width(scene.target)
    if width <= gripper.max_opening or solidity(scene.target) < MIN_SOLIDITY:
        return None  # it fits somewhere, or it has parts that may (the search decides)
    kw = dict(orientations=max(1, int(orientations)), spacing=1.0, openings=3)
    if lattice_size(problem.checker, **kw) > MAX_POSES:
        return None  # too large a target to search here: the search decides
    enum = enumerate_lattice(problem.checker, problem.fields.focus, stop=stop, **kw)
    if enum.candidates:
        return None
    wide = (
        f"the target is wider than gripper.max_opening ({gripper.max_opening:g} cells) in every "
        f"direction (narrowest width {width:.1f} cells)"
    )
    if not enum.complete:
        return Diagnosis(
            "timeout",
            f"no stable grasp within the time limit: it came during the up-front grasp lattice search "
            f"for a target too wide for the gripper ({enum.describe()}); {wide}",
        )
    return Diagnosis(
        "exhausted",
        f"too wide: {wide}, and the grasp lattice holds no grasp of it ({enum.describe()}); "
        "this does not prove that none exists",
    )
