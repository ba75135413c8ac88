"""The footprint's convex parts, and the parts as the grid tests them.

The grid covers the cells whose centres a part holds (:mod:`omplgrasp.raster`).  A
part thinner than a cell, or a tip sharper than a right angle, can pass between the
centres into an object: a unit square turned 45 degrees holds none.  A square
:data:`MIN_PART_WIDTH` wide holds a disk of radius 0.75, more than half a cell's
diagonal, so it holds a cell centre wherever it lies.

:func:`grid_part` widens a convex part, first across its narrowest direction to that
width, then until each of its vertices is a corner of such a square inside it.  Then
every point of the part lies in one: a convex combination of the vertices lies in the
same combination of their squares (turned alike), a square of that size inside the
part.  A part that holds no cell of an object therefore enters it less than a square's
diagonal.  Parts that already have the squares (a rectangle at least that wide) are
left as they are.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import shapely
from shapely.geometry import Polygon

__all__ = ["MIN_PART_WIDTH", "convex_parts", "grid_part", "narrowest"]

#: The side (cells) of the square each vertex of a part the grid tests is a corner of.
MIN_PART_WIDTH = 1.5


def convex_parts(poly: Polygon) -> list[np.ndarray]:
    """Convex parts of a simple polygon, as (n, 2) vertex arrays.

    The polygon itself when convex; otherwise its constrained Delaunay triangles,
    neighbours merged while their union stays convex (fewer and wider parts, each
    vertex less often a sharp one).
    """
    poly = poly.simplify(1e-9)  # no vertex on a line through its neighbours: GEOS splits the rest
    if poly.equals(poly.convex_hull):
        return [np.asarray(poly.exterior.coords)[:-1]]
    pieces = [t for t in shapely.constrained_delaunay_triangles(poly).geoms if t.area > 1e-12]
    merged = True
    while merged:
        merged = False
        for i in range(len(pieces)):
            for j in range(i + 1, len(pieces)):
                union = pieces[i].union(pieces[j])
                if union.geom_type == "Polygon" and union.convex_hull.area - union.area < 1e-9:
                    pieces[i] = union.convex_hull.simplify(0)
                    del pieces[j]
                    merged = True
                    break
            if merged:
                break
    return [np.asarray(p.exterior.coords)[:-1] for p in pieces]


def narrowest(ring: np.ndarray) -> tuple[float, np.ndarray]:
    """``(width, unit normal)`` of a convex polygon's narrowest direction.

    Parameters
    ----------
    ring : (n, 2) float array
        The vertices, in order (either way round).

    Returns
    -------
    width : float
        The least distance between two parallel lines holding the polygon; it is
        reached across an edge, whose unit normal is returned.
    """
    best, normal = math.inf, np.zeros(2)
    for a, b in zip(ring, np.roll(ring, -1, axis=0)):
        length = math.hypot(*(b - a))
        if length > 1e-12:
            m = np.array([a[1] - b[1], b[0] - a[0]]) / length
            width = float(np.ptp((ring - a) @ m))
            if width < best:
                best, normal = width, m
    return best, normal


def _inside(ring: np.ndarray, pts: np.ndarray) -> bool:
    """Whether every point lies in the convex polygon (to rounding)."""
    edges = np.roll(ring, -1, axis=0) - ring
    cross = edges[:, 0] * (pts[:, None, 1] - ring[:, 1]) - edges[:, 1] * (pts[:, None, 0] - ring[:, 0])
    turn = np.sign(np.sum(ring[:, 0] * np.roll(ring[:, 1], -1) - np.roll(ring[:, 0], -1) * ring[:, 1]))
    return bool(np.all(turn * cross >= -1e-9 * np.hypot(edges[:, 0], edges[:, 1])))


def grid_part(ring: np.ndarray, allowed: Callable[[np.ndarray], np.ndarray], outline: Polygon) -> np.ndarray:
    """A convex part as the grid tests it (see the module docstring).

    Parameters
    ----------
    ring : (n, 2) float array
        The part's vertices.
    allowed : callable
        Whether each of an (k, 2) array of points may be covered (a bool array):
        the part never grows where it says no (into the gap between the fingers).
    outline : Polygon
        The whole shape the part belongs to: of the squares a vertex may take, the
        one that shares most of it is added.

    Returns
    -------
    (m, 2) float array
        ``ring`` itself when it is :data:`MIN_PART_WIDTH` wide and each vertex is a
        corner of a square that wide inside it (the squares turned as the part's
        narrowest direction); otherwise the convex hull of the part swept across its
        narrowest direction to that width and of the added squares.
    """
    w = MIN_PART_WIDTH
    for _ in range(4):  # first as wide as the squares, swept across its narrowest direction
        width, m = narrowest(ring)
        if width >= w - 1e-9:
            break
        sweeps = [ring + (w - width) * sign * m for sign in (1.0, -1.0)]
        ring = _hull(np.concatenate([ring, _most_of(outline, sweeps, allowed)]))
    _, m = narrowest(ring)
    axes = [(a * m, b * np.array([-m[1], m[0]])) for a in (1.0, -1.0) for b in (1.0, -1.0)]
    added = []
    for v in ring:
        squares = [np.array([v, v + w * e, v + w * (e + f), v + w * f]) for e, f in axes]
        if any(_inside(ring, s) for s in squares):
            continue
        added.append(_most_of(outline, squares, allowed))
    return _hull(np.concatenate([ring, *added])) if added else ring


def _most_of(outline: Polygon, shapes: list[np.ndarray], allowed: Callable) -> np.ndarray:
    """Of the ``shapes`` (vertex arrays) whose every vertex is ``allowed``, the one that
    shares most of ``outline``."""
    return max((s for s in shapes if np.all(allowed(s))), key=lambda s: Polygon(s).intersection(outline).area)


def _hull(pts: np.ndarray) -> np.ndarray:
    return np.asarray(shapely.MultiPoint(pts).convex_hull.exterior.coords)[:-1]
