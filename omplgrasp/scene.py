"""The scene: a labelled occupancy grid of the workspace.

Cells are pixels: ``x`` = column, ``y`` = row, origin at the top-left pixel's
centre.  A scene holds the target, the obstacles, the excluded (fragile)
contour cells, the focus points and the grid resolution in metres per cell.
It is built from a camera image (segmented: :mod:`omplgrasp.segment`), from
bitmaps, or from polygons; images are read by :mod:`omplgrasp.imageio`.
Coordinates (polygons, focus points, contour boxes, the target point) must be
finite and at most :data:`MAX_CELLS` cells.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from .errors import SceneError
from .fields import border_cells
from .imageio import DEFAULT_MAX_PIXELS, HEADER_FORMATS, read_image, to_gray8
from .raster import cells_of
from .segment import segment
from .settings.limits import CELL_DECIMALS, MAX_CELLS
from .settings.units import shown_point, shown_size

if TYPE_CHECKING:
    from .rectify import Rectification

__all__ = ["Scene", "read_image", "segment", "DEFAULT_MAX_PIXELS", "HEADER_FORMATS"]


def _check_points(points: np.ndarray, key: str, what: str) -> None:
    """Every coordinate finite and at most :data:`MAX_CELLS` cells, else a :class:`SceneError`."""
    bad = ~(np.abs(points) <= MAX_CELLS)  # NaN compares False
    if bad.any():
        i = int(np.flatnonzero(bad.reshape(len(points), -1).any(axis=1))[0]) if points.ndim > 1 else 0
        shown = ", ".join(f"{v:g}" for v in np.atleast_1d(points[i]))
        raise SceneError(
            f"{key}: {what} [{shown}] is not finite or beyond {MAX_CELLS:g} cells; give finite coordinates"
        )


@dataclass(frozen=True, eq=False)
class Scene:
    """A labelled occupancy grid.

    Attributes
    ----------
    target, obstacles : (H, W) bool arrays
        Cells of the object to grasp and of everything else in the way.
    excluded : (H, W) bool array
        Contour cells of the target not to grasp (not seeds of the border field).
    focus_points : tuple of (x, y)
        Points on the target the grasp should be close to (cells).
    resolution_m : float
        Metres per cell.
    image : (H, W) uint8 array, optional
        The gray image the scene came from (for pictures).
    labels : (H, W) int32 array, optional
        Connected components of a segmented image (0 = background).
    rectification : omplgrasp.rectify.Rectification, optional
        Of a scene rectified by a camera's homography: its grid on the table
        plane and the maps between it and the image; None for a scene on the
        camera's own grid.
    """

    target: np.ndarray
    obstacles: np.ndarray
    excluded: np.ndarray
    focus_points: tuple[tuple[float, float], ...]
    resolution_m: float = 0.001
    image: np.ndarray | None = field(default=None, repr=False)
    labels: np.ndarray | None = field(default=None, repr=False)
    rectification: Rectification | None = field(default=None, repr=False)

    def __post_init__(self):
        if self.target.shape != self.obstacles.shape or self.target.shape != self.excluded.shape:
            raise SceneError(
                f"scene: target {self.target.shape}, obstacles {self.obstacles.shape} and excluded "
                f"{self.excluded.shape} masks must have one shape"
            )
        if not self.target.any():
            raise SceneError("scene.target: the target is empty; check the mask or the target selection")
        if not self.focus_points:
            raise SceneError("scene.focus: needs at least one focus point")
        h, w = self.shape
        _check_points(np.asarray(self.focus_points, float).reshape(-1, 2), "scene.focus", "point")
        for x, y in self.focus_points:
            c, r = int(round(x)), int(round(y))
            if not (0 <= r < h and 0 <= c < w) or not self.target[r, c]:
                raise SceneError(
                    f"scene.focus: point {shown_point(x, y)} is not on the target; "
                    "give a point inside the target's outline"
                )
        if not (math.isfinite(self.resolution_m) and self.resolution_m > 0):
            raise SceneError(f"scene.resolution_m: {self.resolution_m!r} must be > 0 (metres per cell)")

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)`` in cells."""
        return self.target.shape

    @property
    def grid_transform(self) -> tuple[tuple[float, float, float], ...] | None:
        """Of a rectified scene, the affine map of its cells to the camera's frame (metres); else None."""
        return None if self.rectification is None else self.rectification.grid_transform

    @property
    def target_area(self) -> int:
        """The number of target cells."""
        return int(self.target.sum())

    @property
    def centroid(self) -> tuple[float, float]:
        """``(x, y)``: the mean of the target's cell centres (cells)."""
        rows, cols = cells_of(self.target)
        return float(cols.mean()), float(rows.mean())

    def summary(self) -> dict[str, Any]:
        """The ``scene`` record of a result.

        Returns
        -------
        dict
            ``shape`` ``[H, W]``, ``resolution_m``, ``focus_points``,
            ``target_area_px`` and, of a rectified scene, ``grid_transform``.
        """
        out: dict[str, Any] = {
            "shape": list(self.shape),
            "resolution_m": self.resolution_m,
            "focus_points": [[float(x), float(y)] for x, y in self.focus_points],
            "target_area_px": self.target_area,
        }
        if self.grid_transform is not None:
            out["grid_transform"] = [list(row) for row in self.grid_transform]
        return out

    # -- constructors -------------------------------------------------------
    @classmethod
    def from_masks(
        cls,
        target_mask: np.ndarray | str | os.PathLike,
        obstacle_mask: np.ndarray | str | os.PathLike | None = None,
        *,
        focus: str | Sequence[Sequence[float]] = "centroid",
        exclude_contour: Iterable[Sequence[float]] = (),
        resolution_m: float = 0.001,
        image: np.ndarray | None = None,
        labels: np.ndarray | None = None,
    ) -> Scene:
        """Scene from bitmaps: non-zero = occupied.  Target cells win over obstacle cells.

        Parameters
        ----------
        target_mask : (H, W) or (H, W, C) array, or path
            The target's bitmap, or an image file of it.  Of a 4-channel bitmap
            whose alpha varies, the alpha is the mask; else any non-zero
            channel is.
        obstacle_mask : array or path, optional
            The obstacles' bitmap, of the target's size; none by default.
        focus : "centroid" or sequence of (x, y)
            The focus points: the target's centre of mass (the nearest target
            cell if it falls off the target), or points on the target (cells).
        exclude_contour : iterable of (x0, y0, x1, y1)
            Boxes (cells) of contour not to grasp: the target's border cells in
            them are :attr:`excluded`.
        resolution_m : float
            Metres per cell.
        image : (H, W) uint8 array, optional
            The gray image, kept for pictures.
        labels : (H, W) int32 array, optional
            The segmentation's components, kept for :func:`omplgrasp.pick.plan_all`.

        Returns
        -------
        Scene

        Raises
        ------
        SceneError
            An unreadable or empty bitmap, masks of different sizes, a focus
            point off the target, a bad box or resolution.
        """
        target = as_mask(target_mask, "scene.target_mask")
        if obstacle_mask is None:
            obstacles = np.zeros_like(target)
        else:
            obstacles = as_mask(obstacle_mask, "scene.obstacle_mask")
            if obstacles.shape != target.shape:
                raise SceneError(
                    f"scene.obstacle_mask: shape {obstacles.shape[1]}x{obstacles.shape[0]} differs "
                    f"from scene.target_mask {target.shape[1]}x{target.shape[0]}; give masks of one size"
                )
            obstacles = obstacles & ~target
        if not target.any():
            raise SceneError("scene.target_mask: has no non-zero cell; the target is empty")
        excluded = _excluded_cells(target, exclude_contour)
        return cls(
            target=target,
            obstacles=obstacles,
            excluded=excluded,
            focus_points=_focus_points(target, focus),
            resolution_m=float(resolution_m),
            image=image,
            labels=labels,
        )

    @classmethod
    def from_image(
        cls,
        image: np.ndarray | str | os.PathLike,
        *,
        select: str | dict = "center",
        polarity: str = "auto",
        threshold: str | float = "otsu",
        background: str = "none",
        kernel: int = 3,
        min_area: int = 20,
        fill_holes: bool = True,
        focus: str | Sequence[Sequence[float]] = "centroid",
        exclude_contour: Iterable[Sequence[float]] = (),
        resolution_m: float = 0.001,
        max_pixels: int = DEFAULT_MAX_PIXELS,
    ) -> Scene:
        """Scene from a camera image: segment it, pick the target, the rest are obstacles.

        See :func:`segment` for ``polarity``, ``threshold``, ``background``,
        ``kernel``, ``min_area``, ``fill_holes``.

        Parameters
        ----------
        image : (H, W) or (H, W, 3 | 4) array, or path
            A gray, BGR or BGRA image (8 or 16 bit, or floats), or an image
            file (:func:`read_image`).
        select : str or dict
            The target component: ``"center"`` (nearest the image centre),
            ``"largest"``, ``{"label": N}`` or ``{"point": [x, y]}``
            (containing, else nearest to, that pixel).
        polarity, threshold, background, kernel, min_area, fill_holes
            The segmentation (:func:`segment`).
        focus : "centroid" or sequence of (x, y)
            The focus points: the target's centre of mass (the nearest target
            cell if it falls off the target), or points on the target (cells).
        exclude_contour : iterable of (x0, y0, x1, y1)
            Boxes (cells) of contour not to grasp: the target's border cells in
            them are :attr:`excluded`.
        resolution_m : float
            Metres per cell.
        max_pixels : int
            A larger image file is refused before it is decoded.

        Returns
        -------
        Scene
            Every other component is an obstacle; ``image`` is the gray image
            and ``labels`` the components.

        Raises
        ------
        SceneError
            An unreadable image, no object found, a bad selection or setting.
        """
        if not isinstance(image, np.ndarray):
            image = read_image(image, max_pixels=max_pixels)
        gray = to_gray8(image)
        labels = segment(
            gray,
            polarity=polarity,
            threshold=threshold,
            background=background,
            kernel=kernel,
            min_area=min_area,
            fill_holes=fill_holes,
        )
        n = int(labels.max())
        if n == 0:
            raise SceneError(
                "scene.image: segmentation found no object; try scene.segmentation.polarity "
                "dark/bright, another threshold or a smaller min_area"
            )
        chosen = select_component(labels, select)
        return cls.from_masks(
            labels == chosen,
            (labels > 0) & (labels != chosen),
            focus=focus,
            exclude_contour=exclude_contour,
            resolution_m=resolution_m,
            image=gray,
            labels=labels,
        )

    @classmethod
    def from_polygons(
        cls,
        target: BaseGeometry | str | Sequence[Sequence[float]],
        obstacles: Iterable[BaseGeometry | str | Sequence[Sequence[float]]] = (),
        *,
        shape: tuple[int, int],
        units: str = "px",
        focus: str | Sequence[Sequence[float]] = "centroid",
        exclude_contour: Iterable[Sequence[float]] = (),
        resolution_m: float = 0.001,
    ) -> Scene:
        """Scene from polygons, rasterised on an ``shape = (H, W)`` grid.

        A cell is occupied when its centre lies in the closed polygon.

        Parameters
        ----------
        target : shapely geometry, WKT text or sequence of (x, y)
            The target's polygon.
        obstacles : iterable of polygons
            The obstacles' polygons, of the same kinds.
        shape : (H, W)
            The grid's size (cells).
        units : {"px", "m"}
            With ``"m"`` coordinates are metres and are divided by
            ``resolution_m``.
        focus : "centroid" or sequence of (x, y)
            The focus points: the target's centre of mass (the nearest target
            cell if it falls off the target), or points on the target (cells).
        exclude_contour : iterable of (x0, y0, x1, y1)
            Boxes (cells) of contour not to grasp: the target's border cells in
            them are :attr:`excluded`.
        resolution_m : float
            Metres per cell.

        Returns
        -------
        Scene

        Raises
        ------
        SceneError
            A bad polygon, unit or shape, or a target that covers no cell centre.
        """
        if units not in ("px", "m"):
            raise SceneError(f"scene.polygons.units: {units!r} must be 'px' or 'm'")
        scale = 1.0 / resolution_m if units == "m" else 1.0
        h, w = int(shape[0]), int(shape[1])
        if h <= 0 or w <= 0:
            raise SceneError(f"scene.polygons.shape: {list(shape)} must be two positive sizes [H, W]")
        t = rasterize(as_geometry(target, "scene.polygons.target", scale), (h, w))
        o = np.zeros((h, w), bool)
        for i, g in enumerate(obstacles):
            rasterize_into(as_geometry(g, f"scene.polygons.obstacles[{i}]", scale), o)
        if not t.any():
            raise SceneError(
                "scene.polygons.target: covers no cell centre of the grid; check units and shape"
            )
        return cls.from_masks(t, o, focus=focus, exclude_contour=exclude_contour, resolution_m=resolution_m)


# -- helpers ---------------------------------------------------------------
def as_mask(mask: np.ndarray, key: str) -> np.ndarray:
    """A bitmap as a bool mask: non-zero = occupied.

    Of a 4-channel bitmap whose alpha varies, the alpha is the mask (a
    transparent cell is free); else the colour channels are.

    Parameters
    ----------
    mask : (H, W) or (H, W, C) array
        The bitmap, as read from a file or given.
    key : str
        The config key it came from, for messages.

    Returns
    -------
    (H, W) bool array
    """
    if not isinstance(mask, np.ndarray):
        mask = read_image(mask, key=key)
    if mask.ndim == 3 and mask.shape[2] == 4:
        alpha = mask[:, :, 3]
        mask = alpha if alpha.min() != alpha.max() else mask[:, :, :3]
    if mask.ndim == 3:
        mask = mask.any(axis=2)
    if mask.ndim != 2 or mask.size == 0:
        raise SceneError(f"{key}: must be a non-empty 2-D bitmap, got shape {mask.shape}")
    return mask != 0


def as_geometry(
    g: BaseGeometry | str | Sequence[Sequence[float]], key: str, scale: float = 1.0
) -> BaseGeometry:
    """A shapely geometry from a geometry, WKT text or a list of [x, y] points.

    Every coordinate must be finite and, after ``scale``, at most
    :data:`MAX_CELLS` cells (a NaN vertex would otherwise be planned on).

    Parameters
    ----------
    g : shapely geometry, str or sequence of (x, y)
        The polygon.
    key : str
        The config key it came from, named in a message.
    scale : float
        Factor of every coordinate (cells per unit).

    Returns
    -------
    BaseGeometry
        The valid geometry, scaled about the origin.

    Raises
    ------
    SceneError
        Not a polygon, a coordinate not finite or too large, a self-intersecting
        outline, or no area.
    """
    try:
        with warnings.catch_warnings():  # shapely warns (on stderr) of NaN coordinates: refused below
            warnings.simplefilter("ignore", RuntimeWarning)
            if isinstance(g, BaseGeometry):
                geom = g
            elif isinstance(g, str):
                geom = shapely.from_wkt(g)
            else:
                geom = shapely.Polygon(np.asarray(g, float))
    except Exception as exc:  # shapely raises several types for bad input
        reason = " ".join(str(exc).split())[:120]
        raise SceneError(f"{key}: not a polygon ({reason}); give [[x, y], ...] or WKT") from None
    _check_points(shapely.get_coordinates(geom) * scale, key, "vertex")
    if not geom.is_empty and not geom.is_valid:
        reason = shapely.is_valid_reason(geom)
        if reason.startswith("Self-intersection"):
            where = reason.partition("[")[2].rstrip("]").split()
            at = f" at ({', '.join(f'{float(a):g}' for a in where)})" if len(where) == 2 else ""
            raise SceneError(
                f"{key}: not a simple polygon: its edges cross{at} (self-intersecting); list the "
                "vertices in order around the outline, e.g. [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]"
            )
    if geom.is_empty or geom.area <= 0:
        raise SceneError(f"{key}: the polygon is empty or has no area")
    if scale != 1.0:  # as config.to_cells converts every other length and point
        geom = shapely.transform(geom, lambda xy: np.round(xy * scale, CELL_DECIMALS))
    return geom


def rasterize(geom: BaseGeometry, shape: tuple[int, int]) -> np.ndarray:
    """Cells of an ``(H, W)`` grid whose centres lie in the closed geometry.

    Parameters
    ----------
    geom : BaseGeometry
        In cells (image coordinates).
    shape : (H, W)
        The grid's size.

    Returns
    -------
    (H, W) bool array
    """
    out = np.zeros(shape, bool)
    rasterize_into(geom, out)
    return out


def rasterize_into(geom: BaseGeometry, out: np.ndarray) -> None:
    """:func:`rasterize` of ``geom`` added (or) into ``out``, in its bounding box only.

    Parameters
    ----------
    geom : BaseGeometry
        In cells (image coordinates).
    out : (H, W) bool array
        The grid, changed in place: the cells whose centres lie in the closed
        geometry are set.
    """
    h, w = out.shape
    x0, y0, x1, y1 = geom.bounds
    c0, c1 = max(0, math.ceil(x0)), min(w - 1, math.floor(x1))
    r0, r1 = max(0, math.ceil(y0)), min(h - 1, math.floor(y1))
    if c0 > c1 or r0 > r1:
        return
    xs, ys = np.meshgrid(np.arange(c0, c1 + 1), np.arange(r0, r1 + 1))
    out[r0 : r1 + 1, c0 : c1 + 1] |= shapely.intersects_xy(geom, xs, ys)


def _excluded_cells(target: np.ndarray, boxes: Iterable[Sequence[float]]) -> np.ndarray:
    excluded = np.zeros_like(target)
    border = None
    for i, box in enumerate(boxes):
        if len(box) != 4:
            raise SceneError(f"scene.exclude_contour[{i}]: {list(box)} must be a box [x0, y0, x1, y1]")
        _check_points(np.asarray(box, float), f"scene.exclude_contour[{i}]", "box")
        if border is None:
            border = border_cells(target)
        x0, y0, x1, y1 = box
        r0, r1 = max(0, math.ceil(min(y0, y1))), math.floor(max(y0, y1))
        c0, c1 = max(0, math.ceil(min(x0, x1))), math.floor(max(x0, x1))
        excluded[r0 : r1 + 1, c0 : c1 + 1] |= border[r0 : r1 + 1, c0 : c1 + 1]
    return excluded


def _focus_points(target: np.ndarray, focus) -> tuple[tuple[float, float], ...]:
    if isinstance(focus, str):
        if focus != "centroid":
            raise SceneError(f"scene.focus: {focus!r} must be 'centroid' or a list of [x, y] points")
        rows, cols = cells_of(target)
        cx, cy = float(cols.mean()), float(rows.mean())
        r, c = int(round(cy)), int(round(cx))
        if not target[r, c]:
            # A non-convex target's centre of mass may lie off it: use the
            # nearest target cell, as a focus point must lie on the target.
            k = int(np.argmin((cols - cx) ** 2 + (rows - cy) ** 2))
            cx, cy = float(cols[k]), float(rows[k])
        return ((cx, cy),)
    try:
        pts = np.asarray(focus, float).reshape(-1, 2)
    except (TypeError, ValueError, OverflowError):
        raise SceneError(f"scene.focus: {focus!r} must be 'centroid' or a list of [x, y] points") from None
    _check_points(pts, "scene.focus", "point")
    return tuple((float(x), float(y)) for x, y in pts)


def select_component(labels: np.ndarray, select: str | dict[str, Any]) -> int:
    """Label of the target component: see :meth:`Scene.from_image`.

    Parameters
    ----------
    labels : (H, W) int array
        The components (:func:`segment`), at least one.
    select : str or dict
        ``"center"``, ``"largest"``, ``{"label": N}`` or ``{"point": [x, y]}``.

    Returns
    -------
    int
        A label in ``1 .. labels.max()``.

    Raises
    ------
    SceneError
        A selection of another form, a label that matches no component or a
        point off the image.
    """
    n = int(labels.max())
    h, w = labels.shape
    if select == "largest":
        return 1  # components are numbered by decreasing area
    if select == "center":
        return _nearest_component(labels, (w - 1) / 2, (h - 1) / 2)
    if isinstance(select, dict) and len(select) == 1:
        ((key, value),) = select.items()
        if key == "label":
            if not isinstance(value, int) or not 1 <= value <= n:
                raise SceneError(
                    f"scene.target.label: {value!r} matches no component; "
                    f"the segmentation found labels 1..{n}"
                )
            return value
        if key == "point":
            try:
                x, y = (float(v) for v in value)
            except (TypeError, ValueError, OverflowError):
                raise SceneError(f"scene.target.point: {value!r} must be [x, y]") from None
            _check_points(np.array([x, y]), "scene.target.point", "point")
            if not (0 <= round(x) < w and 0 <= round(y) < h):
                size = f"{w}x{h} image{shown_size(w, h)}"
                raise SceneError(f"scene.target.point: {shown_point(x, y)} lies outside the {size}")
            return _nearest_component(labels, x, y)
    raise SceneError(
        f"scene.target: {select!r} must be select: center | largest, or label: N, or point: [x, y]"
    )


def _nearest_component(labels: np.ndarray, x: float, y: float) -> int:
    r, c = int(round(y)), int(round(x))
    h, w = labels.shape
    if 0 <= r < h and 0 <= c < w and labels[r, c] > 0:
        return int(labels[r, c])
    rows, cols = np.nonzero(labels)
    k = int(np.argmin((cols - x) ** 2 + (rows - y) ** 2))
    return int(labels[rows[k], cols[k]])
