"""Proofs that a problem has no solution, checked before any search.

Two cheap tests turn what would be a search until the time limit into an
``infeasible`` result with a reason that says what is wrong:

- **Unreachable**: every part of the gripper stays inside the free region
  (8-connected free cells) its footprint starts in, since no motion can pass
  through an obstacle cell (the motion resolution is finer than the thinnest
  part of the gripper).  A grasp touches the target, so if none of those
  regions comes within :data:`REACH` cells of the target, no grasp is
  reachable: the target (or the start) is enclosed.
- **Too wide**: if a nearly convex target is wider than ``max_opening`` in
  every direction, only a corner or a gently tapering part could be held.
  The exhaustive lattice enumeration looks for such a grasp; when it finds
  none, there is none to plan to.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from . import raster
from .candidates import enumerate_grasps, lattice_size

__all__ = ["MAX_POSES", "MIN_SOLIDITY", "REACH", "diagnose", "narrowest_width", "solidity", "start_regions"]

#: A finger's cells lie at most this many cells from the target cells it touches.
REACH = 3

#: The "too wide" proof enumerates the grasp lattice only for targets this
#: close to convex (area / convex hull area; a T or a wrench has narrower
#: parts worth searching for) and lattices of at most this many poses
#: (about 2 s of work).
MIN_SOLIDITY = 0.85
MAX_POSES = 1_000_000


def start_regions(problem) -> tuple[np.ndarray, np.ndarray]:
    """``(labels, ids)``: the 8-connected labels of the free cells and the ids
    of the regions that the start's footprint lies in."""
    scene = problem.scene
    free = ~(scene.target | scene.obstacles)
    _, labels = cv2.connectedComponents(free.astype(np.uint8), connectivity=8, ltype=cv2.CV_32S)
    ids = set()
    for pts in problem.gripper.templates.place(problem.start):
        cells = raster.polygon_cells(np.ascontiguousarray(pts), len(pts))
        cols, rows = cells[:, 0], cells[:, 1]
        ids.update(np.unique(labels[rows, cols]).tolist())
    ids.discard(0)
    return labels, np.array(sorted(ids), np.int32)


def narrowest_width(target: np.ndarray) -> float:
    """Smallest width (cells) of the target over all directions, as the
    fingers measure it: the extent of the cell centres plus one cell."""
    rows, cols = np.nonzero(target)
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
    """Area of the target over the area of its convex hull (of cell squares)."""
    rows, cols = np.nonzero(target)
    corners = np.concatenate(
        [np.stack([cols + dx, rows + dy], axis=1) for dx in (-0.5, 0.5) for dy in (-0.5, 0.5)]
    )
    hull = cv2.convexHull(corners.astype(np.float32))
    return float(len(rows) / max(cv2.contourArea(hull), 1.0))


def diagnose(problem) -> str | None:
    """Why the problem cannot be solved, or None when these tests find no reason."""
    scene, gripper = problem.scene, problem.gripper
    labels, ids = start_regions(problem)
    near = cv2.dilate(scene.target.astype(np.uint8), np.ones((2 * REACH + 1,) * 2, np.uint8)) > 0
    if not np.isin(labels[near], ids).any():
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
    width = narrowest_width(scene.target)
    if width <= gripper.max_opening or solidity(scene.target) < MIN_SOLIDITY:
        return None  # it fits somewhere, or it has parts that may (the search decides)
    if lattice_size(problem.checker, orientations=36, spacing=1.0, openings=3) > MAX_POSES:
        return None  # too large a target to prove it here: the search decides
    if not enumerate_grasps(problem.checker, problem.fields.focus):
        return (
            f"too wide: the target is wider than gripper.max_opening ({gripper.max_opening:g} cells) in "
            f"every direction (narrowest width {width:.1f} cells) and has no narrower part to grasp"
        )
    return None
