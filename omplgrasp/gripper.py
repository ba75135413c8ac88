"""The two-fingered parallel gripper: geometry in the gripper frame G.

Frame G sits at the grasp centre, the midpoint between the fingers' inner faces
and halfway along them.  ``u`` is the closing axis (finger 1 on -u, finger 2 on
+u), ``v`` the approach direction (palm on -v, fingertips on +v).  A point
``(u, v)`` lies in the image at::

    (x + u cos(theta) - v sin(theta),  y + u sin(theta) + v cos(theta))

All lengths are in cells (pixels); :mod:`omplgrasp.config` converts metres.
Angles are in radians.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import NamedTuple, TypeAlias

import numpy as np
import shapely
from shapely.geometry import Polygon

from . import raster
from .errors import GripperError
from .footparts import convex_parts, grid_part

__all__ = ["Configuration", "Gripper", "Templates"]

#: A gripper configuration ``q = (x, y, theta, d)``: the grasp centre (cells), the
#: orientation (radians) and the opening (cells), as any sequence of four numbers (a
#: tuple, a list, a row of an (N, 4) array).
Configuration: TypeAlias = Sequence[float] | np.ndarray

#: The band past a fingertip starts this far outside the gap (cells: jagged
#: straight edges stay within it) and reaches this far past the tip.
TIP_MARGIN = 1.0
TIP_DEPTH = 5.0


class Templates(NamedTuple):
    """Convex polygons in G as arrays for the compiled kernels (which take it whole).

    Vertex ``k`` of polygon ``p`` lies at ``u = u0[p, k] + sg[p, k] * d / 2``,
    ``v = v[p, k]``; ``nv[p]`` vertices are used.

    Attributes
    ----------
    u0, sg, v : (P, K) float arrays
        The vertices of the ``P`` polygons, padded to ``K`` columns.
    nv : (P,) int64 array
        The number of vertices of each polygon.
    """

    u0: np.ndarray
    sg: np.ndarray
    v: np.ndarray
    nv: np.ndarray

    @staticmethod
    def build(parts: list[list[tuple[float, float, float]]]) -> Templates:
        """Templates from polygons given vertex by vertex.

        Parameters
        ----------
        parts : list of list of (u0, sg, v)
            Each polygon's vertices (see the class docstring).

        Returns
        -------
        Templates
            The polygons in arrays padded to the longest polygon.
        """
        k = max(len(p) for p in parts)
        u0 = np.zeros((len(parts), k))
        sg = np.zeros((len(parts), k))
        v = np.zeros((len(parts), k))
        nv = np.zeros(len(parts), np.int64)
        for i, part in enumerate(parts):
            nv[i] = len(part)
            for j, (a, b, c) in enumerate(part):
                u0[i, j], sg[i, j], v[i, j] = a, b, c
        return Templates(u0, sg, v, nv)

    def place(self, q: Configuration) -> list[np.ndarray]:
        """Image coordinates of every polygon at ``q = (x, y, theta, d)``.

        Parameters
        ----------
        q : Configuration
            ``(x, y, theta, d)`` (cells, radians).

        Returns
        -------
        list of (nv[p], 2) float arrays
            The vertices ``(x, y)`` of each polygon, in order.
        """
        x, y, theta, d = map(float, q)
        # the operations of the compiled :func:`omplgrasp.raster.place`, in its order (the same bits)
        c, s = math.cos(theta), math.sin(theta)
        half = 0.5 * d
        out = []
        for p in range(len(self.nv)):
            n = int(self.nv[p])
            u = self.u0[p, :n] + self.sg[p, :n] * half
            v = self.v[p, :n]
            out.append(np.column_stack([x + u * c - v * s, y + u * s + v * c]))
        return out


#: Probes of each convex part of the footprint (:attr:`Gripper.probes`).
PROBES_PER_PART = 6


def _deep_points(vertices: np.ndarray) -> list[tuple[float, float]]:
    """Up to :data:`PROBES_PER_PART` points at least ``raster.PROBE_CLEARANCE``
    inside a convex polygon (its (n, 2) vertices in order), spread over it.

    In a convex polygon a point's distance to the boundary is its least
    distance to the edges' lines, negative outside: one product per edge.
    """
    a = np.asarray(vertices, float)
    edges = np.roll(a, -1, axis=0) - a
    length = np.hypot(edges[:, 0], edges[:, 1])
    a, edges, length = a[length > 1e-12], edges[length > 1e-12], length[length > 1e-12]
    normals = np.column_stack([-edges[:, 1], edges[:, 0]]) / length[:, None]
    if np.sum((a.mean(axis=0) - a) * normals) < 0:  # the vertices run clockwise
        normals = -normals
    (x0, y0), (x1, y1) = a.min(axis=0), a.max(axis=0)
    xs, ys = np.meshgrid(np.arange(x0, x1 + 0.25, 0.25), np.arange(y0, y1 + 0.25, 0.25))
    grid = np.column_stack([xs.ravel(), ys.ravel()])
    depth = np.einsum("pek,ek->pe", grid[:, None, :] - a[None], normals).min(axis=1)
    # a margin over the clearance keeps rounding off the boundary
    ok = depth >= raster.PROBE_CLEARANCE + 1e-6
    cand = grid[ok]
    if len(cand) == 0:
        return []
    chosen = [int(np.argmax(depth[ok]))]
    gap = np.hypot(*(cand - cand[chosen[0]]).T)
    while len(chosen) < PROBES_PER_PART and gap.max() > 0:
        k = int(np.argmax(gap))
        chosen.append(k)
        gap = np.minimum(gap, np.hypot(*(cand - cand[k]).T))
    return [(float(cand[k, 0]), float(cand[k, 1])) for k in chosen]


#: The derived data of each gripper geometry (templates, probes, control points, ...),
#: shared by the equal grippers of one process: each plan builds its gripper anew
#: from its config, and the probes alone cost milliseconds.  At most
#: :data:`DERIVED_GEOMETRIES` geometries are kept (the oldest goes first).
_DERIVED: dict[tuple, dict] = {}
DERIVED_GEOMETRIES = 64


def _derived(key: tuple) -> dict:
    """The derived-data dict of the gripper geometry ``key``: shared, made on first use."""
    found = _DERIVED.get(key)
    if found is None:
        if len(_DERIVED) >= DERIVED_GEOMETRIES:
            del _DERIVED[next(iter(_DERIVED))]
        found = _DERIVED[key] = {}
    return found


def _both_fingers(pieces: list[np.ndarray]) -> list[list[tuple[float, float, float]]]:
    """Template polygons ``(u0, sg, v)`` of finger 1 then finger 2 from finger 2's convex
    pieces (``(s, v)`` vertex arrays; finger 1 is their mirror image)."""
    return [[(sign * s, sign, v) for s, v in ring] for sign in (-1.0, 1.0) for ring in pieces]


@dataclass(frozen=True)
class Gripper:
    """A parallel gripper with real finger sizes (cells).

    Parameters
    ----------
    finger_length : float
        ``L``, along ``v``.
    finger_thickness : float
        ``t``, along ``u``.
    palm_thickness : float
        Along ``v``, behind the fingers; the palm spans the widest opening.
        0 means no palm in the plane (a top-down pick, the palm above the
        table): the footprint is the two fingers alone.
    min_opening, max_opening : float
        Range of ``d``, the distance between the inner faces.
    face_points : int
        Control points per inner face (plus one at each fingertip).
    finger_polygon : sequence of (s, v), optional
        Custom shape of finger 2 with ``s = u - d/2`` (``s >= 0``); its inner
        face is the straight edge on ``s = 0``.  Finger 1 is its mirror image.
    """

    finger_length: float
    finger_thickness: float
    palm_thickness: float
    min_opening: float
    max_opening: float
    face_points: int = 5
    finger_polygon: tuple[tuple[float, float], ...] | None = None
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        for name in ("finger_length", "finger_thickness", "palm_thickness"):
            value = getattr(self, name)
            may_be_0 = name == "palm_thickness"  # no palm in the plane
            if not (
                isinstance(value, (int, float))
                and math.isfinite(value)
                and (value > 0 or (may_be_0 and value == 0))
            ):
                bound = ">= 0" if may_be_0 else "> 0"
                raise GripperError(f"gripper.{name}: {value!r} must be a number of cells {bound}")
        if not (math.isfinite(self.min_opening) and self.min_opening >= 0):
            raise GripperError(f"gripper.min_opening: {self.min_opening!r} must be >= 0")
        if not (math.isfinite(self.max_opening) and self.max_opening > self.min_opening):
            raise GripperError(
                f"gripper.max_opening: {self.max_opening!r} must be > gripper.min_opening "
                f"({self.min_opening!r})"
            )
        if not (isinstance(self.face_points, int) and 2 <= self.face_points <= 1000):
            raise GripperError(f"gripper.face_points: {self.face_points!r} must be an integer 2 .. 1000")
        if self.finger_polygon is not None:
            self._check_finger_polygon()
        # every derived value is a function of the compared fields (their types too: an int
        # length and its float are not taken for one another)
        named = [getattr(self, f.name) for f in fields(self) if f.compare and f.name != "finger_polygon"]
        key = tuple((type(v), v) for v in named)
        if self.finger_polygon is not None:
            key += tuple(tuple((type(a), a) for a in point) for point in self.finger_polygon)
        try:
            object.__setattr__(self, "_cache", _derived(key))
        except TypeError:  # an unhashable number type: this gripper's own cache
            pass

    def _check_finger_polygon(self):
        pts = np.asarray(self.finger_polygon, float)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
            raise GripperError("gripper.finger_polygon: must be a list of at least 3 [s, v] points")
        poly = Polygon(pts)
        if not poly.is_valid or poly.area <= 0:
            raise GripperError("gripper.finger_polygon: must be a simple polygon of positive area")
        if pts[:, 0].min() < -1e-9:
            raise GripperError("gripper.finger_polygon: s must be >= 0 (s = 0 is the inner face)")
        on_face = pts[np.abs(pts[:, 0]) < 1e-9, 1]
        if len(on_face) < 2 or on_face.max() - on_face.min() <= 0:
            raise GripperError("gripper.finger_polygon: needs a straight inner-face edge on s = 0")

    # -- geometry in G ----------------------------------------------------
    @property
    def face_extent(self) -> tuple[float, float]:
        """``(v_min, v_max)`` of the inner faces (cells)."""
        if self.finger_polygon is None:
            half = 0.5 * self.finger_length
            return -half, half
        pts = np.asarray(self.finger_polygon, float)
        on_face = pts[np.abs(pts[:, 0]) < 1e-9, 1]
        return float(on_face.min()), float(on_face.max())

    def _finger2(self) -> Polygon:
        if self.finger_polygon is None:
            t, half = self.finger_thickness, 0.5 * self.finger_length
            return Polygon([(0, -half), (t, -half), (t, half), (0, half)])
        return Polygon(self.finger_polygon)

    @property
    def has_palm(self) -> bool:
        """Whether the palm lies in the plane (``palm_thickness > 0``)."""
        return self.palm_thickness > 0

    def _palm_box(self) -> tuple[float, float, float, float]:
        finger = self._finger2()
        reach = self.max_opening / 2 + finger.bounds[2]
        v_back = finger.bounds[1]
        return -reach, v_back - self.palm_thickness, reach, v_back

    def _palm_parts(self) -> list[list[tuple[float, float, float]]]:
        """The palm as template polygons: one rectangle, or none without a palm."""
        if not self.has_palm:
            return []
        u0, v0, u1, v1 = self._palm_box()
        return [[(u0, 0.0, v0), (u1, 0.0, v0), (u1, 0.0, v1), (u0, 0.0, v1)]]

    def _memo(self, key, make):
        if key not in self._cache:
            self._cache[key] = make()
        return self._cache[key]

    @property
    def parts(self) -> Templates:
        """The footprint's convex parts as they are: finger 1, finger 2, then the palm.

        The palm only if the gripper has one.  FCL tests these; the grid tests
        :attr:`templates`.
        """

        def make():
            return Templates.build(_both_fingers(convex_parts(self._finger2())) + self._palm_parts())

        return self._memo("parts", make)

    @property
    def templates(self) -> Templates:
        """The footprint the grid tests: :attr:`parts`, widened where thin or sharp.

        A part thinner than :data:`~omplgrasp.footparts.MIN_PART_WIDTH` or sharper
        than a right angle is widened (:func:`~omplgrasp.footparts.grid_part`), never
        into the gap between the fingers nor the palm towards them.  The default
        fingers and palm at least that thick are tested as they are.
        """

        def make():
            finger = self._finger2()

            def outward(pts):  # finger 2 never past its inner face
                return pts[:, 0] >= -1e-9

            def behind(pts):  # the palm never towards the fingers
                return pts[:, 1] <= self._palm_box()[3] + 1e-9

            parts = _both_fingers([grid_part(ring, outward, finger) for ring in convex_parts(finger)])
            for palm in self._palm_parts():
                ring = np.array([(u, v) for u, _, v in palm])
                parts.append([(u, 0.0, v) for u, v in grid_part(ring, behind, Polygon(ring))])
            return Templates.build(parts)

        return self._memo("templates", make)

    @property
    def outline_templates(self) -> Templates:
        """Whole outlines (not convex parts): finger 1, finger 2, then the palm (if any)."""

        def make():
            ring = list(shapely.geometry.polygon.orient(self._finger2()).exterior.coords)[:-1]
            fingers = [[(-s, -1.0, v) for s, v in ring], [(s, 1.0, v) for s, v in ring]]
            return Templates.build(fingers + self._palm_parts())

        return self._memo("outline", make)

    @property
    def contact_bands(self) -> Templates:
        """The contact bands: in front of the inner faces, then past the fingertips.

        The one-cell bands in front of each inner face (finger 1, finger 2),
        then the bands just past each fingertip, outside the gap.

        A target cell whose centre lies in a face band touches that finger; one
        in a tip band means the target widens past that fingertip (see
        :mod:`omplgrasp.grasp`).
        """

        def make():
            a, b = self.face_extent
            bands = [
                [(1.0, -1.0, a), (0.0, -1.0, a), (0.0, -1.0, b), (1.0, -1.0, b)],
                [(-1.0, 1.0, a), (0.0, 1.0, a), (0.0, 1.0, b), (-1.0, 1.0, b)],
            ]
            _, _, s1, tip = self._finger2().bounds
            if s1 > TIP_MARGIN:
                for sign in (-1.0, 1.0):
                    bands.append(
                        [
                            (sign * TIP_MARGIN, sign, tip),
                            (sign * s1, sign, tip),
                            (sign * s1, sign, tip + TIP_DEPTH),
                            (sign * TIP_MARGIN, sign, tip + TIP_DEPTH),
                        ]
                    )
            return Templates.build(bands)

        return self._memo("bands", make)

    @property
    def gap(self) -> Templates:
        """The region between the inner faces (swept when the fingers close)."""

        def make():
            a, b = self.face_extent
            return Templates.build([[(0.0, -1.0, a), (0.0, 1.0, a), (0.0, 1.0, b), (0.0, -1.0, b)]])

        return self._memo("gap", make)

    @property
    def control_template(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Control points as ``(u0, sg, v)`` arrays: ``u = u0 + sg * d / 2``.

        ``face_points`` on each inner face, half a cell in front of it (so at
        contact they sit on the target's border cells), then one just past
        each fingertip.
        """

        def make():
            a, b = self.face_extent
            vs = np.linspace(a, b, self.face_points)
            tip_s = 0.5 * self._finger2().bounds[2]
            tip_v = self._finger2().bounds[3] + 0.5
            u0 = np.concatenate([np.full_like(vs, 0.5), np.full_like(vs, -0.5), [-tip_s, tip_s]])
            sg = np.concatenate([-np.ones_like(vs), np.ones_like(vs), [-1.0, 1.0]])
            v = np.concatenate([vs, vs, [tip_v, tip_v]])
            return u0, sg, v

        return self._memo("control", make)

    # -- at a configuration ----------------------------------------------
    def outlines(self, q: Configuration) -> list[np.ndarray]:
        """The footprint's outlines in image coordinates at ``q``.

        Parameters
        ----------
        q : Configuration
            ``(x, y, theta, d)`` (cells, radians).

        Returns
        -------
        list of (n, 2) float arrays
            The vertices ``(x, y)`` of finger 1, finger 2, then the palm when
            the gripper has one.
        """
        return self.outline_templates.place(q)

    def polygons(self, q: Configuration) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(finger1, finger2, palm)`` outlines in image coordinates at ``q``.

        Parameters
        ----------
        q : Configuration
            ``(x, y, theta, d)`` (cells, radians).

        Returns
        -------
        finger1, finger2, palm : (n, 2) float arrays
            The outlines' vertices ``(x, y)``.  Without a palm
            (``palm_thickness`` 0) ``palm`` is an empty ``(0, 2)`` array.
        """
        f1, f2, *palm = self.outlines(q)
        return f1, f2, palm[0] if palm else np.empty((0, 2))

    def shapely_footprint(self, q: Configuration) -> shapely.Geometry:
        """The footprint at ``q`` as one shapely geometry (image coordinates).

        Parameters
        ----------
        q : Configuration
            ``(x, y, theta, d)`` (cells, radians).

        Returns
        -------
        shapely.Geometry
            The union of the outlines; without a palm, a MultiPolygon of the
            two fingers unless they touch.
        """
        return shapely.union_all([Polygon(p) for p in self.outlines(q)])

    def footprint_cells(self, q: Configuration) -> np.ndarray:
        """The cells covered at ``q`` (any grid: no bounds are applied).

        Parameters
        ----------
        q : Configuration
            ``(x, y, theta, d)`` (cells, radians).

        Returns
        -------
        (N, 2) int array
            The distinct cells ``(x, y)`` whose centres lie in a footprint part.
        """
        cells = [raster.polygon_cells(p, len(p)) for p in self.templates.place(q)]
        return np.unique(np.concatenate(cells), axis=0)

    def control_points(self, q: Configuration) -> np.ndarray:
        """Image coordinates of the control points at ``q``.

        Parameters
        ----------
        q : Configuration
            ``(x, y, theta, d)`` (cells, radians).

        Returns
        -------
        (n, 2) float array
            The points ``(x, y)`` of :attr:`control_template`, in its order.
        """
        x, y, theta, d = map(float, q)
        u0, sg, v = self.control_template
        u = u0 + sg * d / 2
        c, s = math.cos(theta), math.sin(theta)
        return np.stack([x + u * c - v * s, y + u * s + v * c], axis=1)

    def control_cells(self, q: Configuration) -> np.ndarray:
        """The cells of the control points at ``q``.

        Parameters
        ----------
        q : Configuration
            ``(x, y, theta, d)`` (cells, radians).

        Returns
        -------
        (n, 2) int64 array
            :meth:`control_points` rounded to the nearest cell ``(x, y)``.
        """
        return np.floor(self.control_points(q) + 0.5).astype(np.int64)

    @property
    def probes(self) -> np.ndarray:
        """Points deep inside the footprint, as a (3, K) array of ``(u0, sg, v)``.

        Up to :data:`PROBES_PER_PART` points of each convex part, each at least
        :data:`omplgrasp.raster.PROBE_CLEARANCE` inside it and spread along it
        (the point deepest inside first, then each farthest from those taken).
        The footprint tests of a batch look at their cells first
        (:func:`omplgrasp.raster.probe_code`).  None (K = 0) for parts too thin.
        """

        def make():
            t = self.templates
            out = []
            for p in range(len(t.nv)):
                n = int(t.nv[p])
                sg = t.sg[p, :n]
                if not np.all(sg == sg[0]):
                    continue  # a part that changes shape with the opening
                for u0, v in _deep_points(np.column_stack([t.u0[p, :n], t.v[p, :n]])):
                    out.append((u0, float(sg[0]), v))
            return np.ascontiguousarray(np.array(out, float).reshape(-1, 3).T)

        return self._memo("probes", make)

    @property
    def radius(self) -> float:
        """Largest distance (cells) from the grasp centre to a footprint vertex, any opening."""

        def make():
            t = self.templates
            u = np.abs(t.u0) + np.abs(t.sg) * self.max_opening / 2
            used = np.arange(t.u0.shape[1])[None, :] < t.nv[:, None]
            return float(np.hypot(u, t.v)[used].max())

        return self._memo("radius", make)

    @property
    def size(self) -> float:
        """A length scale of the gripper (cells): its widest span."""
        u0, v0, u1, v1 = self._palm_box()
        return max(u1 - u0, self.finger_length + self.palm_thickness)

    def as_dict(self) -> dict[str, float | list[list[float]]]:
        """The geometry as a plain mapping (the ``gripper`` record of a result).

        Returns
        -------
        dict
            ``finger_length``, ``finger_thickness``, ``palm_thickness``,
            ``min_opening``, ``max_opening`` (cells) and, for a custom finger,
            ``finger_polygon`` as a list of ``[s, v]``.
        """
        out = {
            "finger_length": self.finger_length,
            "finger_thickness": self.finger_thickness,
            "palm_thickness": self.palm_thickness,
            "min_opening": self.min_opening,
            "max_opening": self.max_opening,
        }
        if self.finger_polygon is not None:
            out["finger_polygon"] = [list(p) for p in self.finger_polygon]
        return out
