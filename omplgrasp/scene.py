"""The scene: a labelled occupancy grid of the workspace.

Cells are pixels: ``x`` = column, ``y`` = row, origin at the top-left pixel's
centre.  A scene holds the target, the obstacles, the excluded (fragile)
contour cells, the focus points and the grid resolution in metres per cell.
It is built from a camera image (segmented), from bitmaps, or from polygons.

Images are read only in formats whose size Pillow reads from the header
(:data:`HEADER_FORMATS`), so that an image larger than ``max_pixels`` is
refused before it is decoded.  Coordinates (polygons, focus points, contour
boxes, the target point) must be finite and at most :data:`MAX_CELLS` cells.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from .config import CELL_DECIMALS, MAX_CELLS, file_problem, shown_point, shown_size
from .errors import SceneError
from .fields import border_cells

__all__ = ["Scene", "read_image", "segment", "DEFAULT_MAX_PIXELS", "HEADER_FORMATS"]

#: Images with more pixels than this are refused before decoding.
DEFAULT_MAX_PIXELS = 64_000_000

#: Formats (Pillow's names) read: Pillow reads their size from the header
#: and OpenCV, which decodes them, tells them by the same signature.  Others
#: (Radiance HDR, PFM, PAM, EXR, ... that only OpenCV reads) are refused
#: before decoding, as their size cannot be checked first.
HEADER_FORMATS = {
    "PNG": "PNG",
    "JPEG": "JPEG",
    "MPO": "JPEG",
    "TIFF": "TIFF",
    "BMP": "BMP",
    "DIB": "BMP",
    "PPM": "PPM/PGM",
    "WEBP": "WebP",
    "JPEG2000": "JPEG 2000",
    "SUN": "Sun raster",
    "GIF": "GIF",
    "AVIF": "AVIF",
}
_FORMAT_NAMES = ", ".join(dict.fromkeys(HEADER_FORMATS.values()))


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
    """

    target: np.ndarray
    obstacles: np.ndarray
    excluded: np.ndarray
    focus_points: tuple[tuple[float, float], ...]
    resolution_m: float = 0.001
    image: np.ndarray | None = field(default=None, repr=False)
    labels: np.ndarray | None = field(default=None, repr=False)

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
    def target_area(self) -> int:
        """The number of target cells."""
        return int(self.target.sum())

    @property
    def centroid(self) -> tuple[float, float]:
        """``(x, y)``: the mean of the target's cell centres (cells)."""
        rows, cols = np.nonzero(self.target)
        return float(cols.mean()), float(rows.mean())

    def summary(self) -> dict[str, Any]:
        """The ``scene`` record of a result.

        Returns
        -------
        dict
            ``shape`` ``[H, W]``, ``resolution_m``, ``focus_points`` and
            ``target_area_px``.
        """
        return {
            "shape": list(self.shape),
            "resolution_m": self.resolution_m,
            "focus_points": [[float(x), float(y)] for x, y in self.focus_points],
            "target_area_px": self.target_area,
        }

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
        target = _as_mask(target_mask, "scene.target_mask")
        if obstacle_mask is None:
            obstacles = np.zeros_like(target)
        else:
            obstacles = _as_mask(obstacle_mask, "scene.obstacle_mask")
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
            o |= rasterize(as_geometry(g, f"scene.polygons.obstacles[{i}]", scale), (h, w))
        if not t.any():
            raise SceneError(
                "scene.polygons.target: covers no cell centre of the grid; check units and shape"
            )
        return cls.from_masks(t, o, focus=focus, exclude_contour=exclude_contour, resolution_m=resolution_m)


# -- helpers ---------------------------------------------------------------
def _as_mask(mask, key: str) -> np.ndarray:
    """A bitmap as a bool mask: non-zero = occupied.  Of a 4-channel bitmap
    whose alpha varies, the alpha is the mask (a transparent cell is free);
    else the colour channels are."""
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
    h, w = shape
    out = np.zeros((h, w), bool)
    x0, y0, x1, y1 = geom.bounds
    c0, c1 = max(0, math.ceil(x0)), min(w - 1, math.floor(x1))
    r0, r1 = max(0, math.ceil(y0)), min(h - 1, math.floor(y1))
    if c0 > c1 or r0 > r1:
        return out
    xs, ys = np.meshgrid(np.arange(c0, c1 + 1), np.arange(r0, r1 + 1))
    out[r0 : r1 + 1, c0 : c1 + 1] = shapely.intersects_xy(geom, xs, ys)
    return out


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
        rows, cols = np.nonzero(target)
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


def header_info(path: str) -> tuple[str | None, tuple[int, int] | None]:
    """``(format, (width, height))`` from the image file's header, without decoding the pixels.

    Pillow reads headers lazily.  A PNG header Pillow refuses (zero size) is
    read here.

    Parameters
    ----------
    path : str
        The image file.

    Returns
    -------
    format : str or None
        Pillow's name of the format; None when Pillow does not know it.
    size : (width, height) or None
        None when Pillow does not know the format.

    Raises
    ------
    PIL.Image.DecompressionBombError
        Sizes beyond Pillow's own decompression bomb limit.
    """
    from PIL import Image

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(path) as im:
                return im.format, tuple(im.size)
    except Image.DecompressionBombError:
        raise
    except Exception:  # Pillow refuses the header (zero size) or does not know the format
        with open(path, "rb") as f:
            head = f.read(24)
        if head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR":
            return "PNG", (int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big"))
        return None, None


def header_size(path: str) -> tuple[int, int] | None:
    """``(width, height)`` from the image file's header (see :func:`header_info`), or None.

    Parameters
    ----------
    path : str
        The image file.

    Returns
    -------
    (width, height) or None
        None when Pillow does not know the format.
    """
    return header_info(path)[1]


@contextlib.contextmanager
def _silent_fd2():
    """File descriptor 2 points at the null device meanwhile (restored after,
    also when the body raises): the C decoders OpenCV uses (libpng "Not enough
    image data", libjpeg, libtiff) print to it directly, bypassing Python and
    OpenCV's log level.  Other threads' stderr is muted meanwhile too.  Without
    a usable fd 2 or null device, nothing is redirected."""
    try:
        sys.stderr.flush()
    except (AttributeError, OSError, ValueError):
        pass
    try:
        saved = os.dup(2)
    except OSError:
        yield
        return
    try:
        try:
            null = os.open(os.devnull, os.O_WRONLY)
        except OSError:
            yield
            return
        try:
            os.dup2(null, 2)
        finally:
            os.close(null)
        try:
            yield
        finally:
            os.dup2(saved, 2)
    finally:
        os.close(saved)


def read_image(
    path: str | os.PathLike, *, max_pixels: int = DEFAULT_MAX_PIXELS, key: str = "scene.image"
) -> np.ndarray:
    """Read a PNG/JPEG/TIFF/... image as it is stored (gray or colour, 8 or 16 bit).

    The size is read from the file's header first, so an image of more than
    ``max_pixels`` pixels is refused before it is decoded (a guard against
    decompression bombs); a format whose header Pillow does not read (not in
    :data:`HEADER_FORMATS`) is refused before decoding too.

    Parameters
    ----------
    path : str or path-like
        The image file.
    max_pixels : int
        A larger image is refused.
    key : str
        The config key the file came from, named in every error.

    Returns
    -------
    array
        ``cv2.imdecode`` with ``IMREAD_UNCHANGED``: ``(H, W)`` or
        ``(H, W, 3 | 4)`` (BGR, BGRA), uint8 or uint16.

    Raises
    ------
    SceneError
        A missing, empty, too large, unknown, truncated or damaged file.
    """
    from PIL import Image

    path = os.fspath(path)
    problem = file_problem(path)
    if problem is not None:
        raise SceneError(f"{key}: {path!r} {problem}")
    if os.path.getsize(path) == 0:
        raise SceneError(f"{key}: {path!r} is an empty file (zero size)")
    too_big = f"more than scene.max_pixels ({max_pixels}); downscale it or raise the limit"
    try:
        fmt, size = header_info(path)
    except Image.DecompressionBombError:
        limit = 2 * Image.MAX_IMAGE_PIXELS
        raise SceneError(f"{key}: {path!r} has more than {limit} pixels, {too_big}") from None
    if size is None or fmt not in HEADER_FORMATS:
        seen = f" (a {fmt} file)" if fmt else ""
        raise SceneError(
            f"{key}: cannot decode {path!r}{seen}: not an image format whose size is read before "
            f"decoding; supported: {_FORMAT_NAMES}; convert it to PNG"
        )
    w, h = size
    if w * h == 0:
        raise SceneError(f"{key}: {path!r} has zero size ({w}x{h})")
    if w * h > max_pixels:
        raise SceneError(f"{key}: {path!r} is {w}x{h} pixels, {too_big}")
    data = np.fromfile(path, np.uint8)
    log = cv2.utils.logging
    level = log.getLogLevel()
    log.setLogLevel(log.LOG_LEVEL_SILENT)  # a broken file is reported below, in one line
    try:
        with _silent_fd2():  # libpng & co. write their own errors to fd 2
            img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
    finally:
        log.setLogLevel(level)
    if img is None or img.size == 0:
        raise SceneError(
            f"{key}: cannot decode {path!r} as an image ({_FORMAT_NAMES}): the file is truncated "
            "or damaged; save or export it again"
        )
    if img.shape[0] * img.shape[1] > max_pixels:
        raise SceneError(f"{key}: {path!r} is {img.shape[1]}x{img.shape[0]} pixels, {too_big}")
    return img


def to_gray8(image: np.ndarray) -> np.ndarray:
    """Gray uint8 from a gray/BGR/BGRA image of 8 or 16 bits (or floats).

    A BGRA image whose alpha varies is first seen over a plain background
    (:func:`over_background`): transparent pixels are background, so objects
    that differ only in alpha are told apart by it.

    Parameters
    ----------
    image : (H, W) or (H, W, 1 | 3 | 4) array
        Gray, BGR or BGRA.

    Returns
    -------
    (H, W) uint8 array
        A uint8 image's gray as it is; other types are stretched from their
        minimum to 0 and their maximum to 255 (all 0 when constant).

    Raises
    ------
    SceneError
        An empty image, or one of another shape.
    """
    img = np.asarray(image)
    if img.size == 0 or img.ndim not in (2, 3):
        raise SceneError(f"scene.image: must be a non-empty 2-D gray or colour image, got shape {img.shape}")
    if img.ndim == 3 and img.shape[2] == 4:
        img = over_background(img)
    if img.ndim == 3:
        if img.shape[2] == 1:
            img = img[:, :, 0]
        elif img.shape[2] in (3, 4):
            code = cv2.COLOR_BGR2GRAY if img.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
            if img.dtype not in (np.uint8, np.uint16, np.float32):
                img = img.astype(np.float32)
            img = cv2.cvtColor(img, code)
        else:
            raise SceneError(f"scene.image: {img.shape[2]} channels; expected 1, 3 or 4")
    if img.dtype == np.uint8:
        return img
    f = img.astype(np.float64)
    lo, hi = float(f.min()), float(f.max())
    if hi <= lo:
        return np.zeros(img.shape, np.uint8)
    return np.round((f - lo) * (255.0 / (hi - lo))).astype(np.uint8)


def over_background(bgra: np.ndarray) -> np.ndarray:
    """The BGR image a BGRA image shows over a plain background.

    The background is black when the opaque parts (weighted by alpha) are
    bright on average, white when they are dark, so that what is opaque
    stands out from what is transparent.  An image of uniform alpha (opaque)
    is returned as its colour channels.  The result has the input's dtype;
    full scale is 255 for 8 bits, 65535 for 16 bits, 1 for floats up to 1.

    Parameters
    ----------
    bgra : (H, W, 4) array
        The image.

    Returns
    -------
    (H, W, 3) array
        BGR.
    """
    colour, alpha = bgra[:, :, :3], bgra[:, :, 3]
    if alpha.min() == alpha.max():
        return colour
    if np.issubdtype(bgra.dtype, np.integer):
        full = float(np.iinfo(bgra.dtype).max)
    else:
        full = max(1.0, float(np.nanmax(bgra)))
    a = np.clip(alpha.astype(np.float64) / full, 0.0, 1.0)[:, :, None]
    c = colour.astype(np.float64)
    gray = c @ np.array([0.114, 0.587, 0.299])  # BGR weights
    level = float((gray * a[:, :, 0]).sum() / a.sum())
    background = 0.0 if level >= full / 2 else full
    out = c * a + background * (1.0 - a)
    if np.issubdtype(bgra.dtype, np.integer):
        return np.clip(np.round(out), 0, full).astype(bgra.dtype)
    return out.astype(bgra.dtype)


def segment(
    gray: np.ndarray,
    *,
    polarity: str = "auto",
    threshold: str | float = "otsu",
    background: str = "none",
    kernel: int = 3,
    min_area: int = 20,
    fill_holes: bool = True,
) -> np.ndarray:
    """Connected components of the objects of a gray uint8 image.

    Parameters
    ----------
    gray : (H, W) uint8 array
        The image (:func:`to_gray8`).
    polarity : {"auto", "dark", "bright"}
        Whether objects are darker or brighter than the background; ``auto``
        takes the minority class of the threshold as the objects.
    threshold : "otsu" or float
        Global threshold on the 0..255 image; Otsu's by default.
    background : {"none", "flatten"}
        ``flatten`` first subtracts uneven lighting (a quadratic surface
        fitted to the background), for shaded camera images.
    kernel : int
        Size (cells) of the elliptic opening/closing that removes speckle;
        0 turns it off.
    min_area : int
        Components smaller than this (cells) are dropped.
    fill_holes : bool
        Fill background regions enclosed by an object.

    Returns
    -------
    (H, W) int32 array
        0 = background, 1..N = objects, numbered by decreasing area.
    """
    if polarity not in ("auto", "dark", "bright"):
        raise SceneError(f"scene.segmentation.polarity: {polarity!r} must be auto, dark or bright")
    if background not in ("none", "flatten"):
        raise SceneError(f"scene.segmentation.background: {background!r} must be none or flatten")
    g = gray
    if background == "flatten":
        g = _flatten(gray, polarity)
    if threshold == "otsu":
        _, fg = cv2.threshold(g, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    elif isinstance(threshold, (int, float)) and 0 <= threshold <= 255:
        _, fg = cv2.threshold(g, float(threshold), 255, cv2.THRESH_BINARY)
    else:
        raise SceneError(f"scene.segmentation.threshold: {threshold!r} must be 'otsu' or a number in 0..255")
    bright = fg > 0
    if polarity == "dark" or (polarity == "auto" and bright.mean() > 0.5):
        bright = ~bright
    mask = bright.astype(np.uint8)
    if kernel and kernel > 1:
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (int(kernel), int(kernel)))
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, k)
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, k)
    if fill_holes:
        mask = _fill_holes(mask)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = [i + 1 for i in np.argsort(-areas, kind="stable") if areas[i] >= min_area]
    remap = np.zeros(n, np.int32)
    remap[keep] = np.arange(1, len(keep) + 1, dtype=np.int32)
    return remap[lab]


def _flatten(gray: np.ndarray, polarity: str) -> np.ndarray:
    """Subtract a smooth (quadratic) lighting surface fitted to the background."""
    h, w = gray.shape
    step = max(1, max(h, w) // 160)
    ys, xs = np.mgrid[0:h:step, 0:w:step]
    sample = gray[::step, ::step].astype(np.float64).ravel()
    xn, yn = xs.ravel() / w - 0.5, ys.ravel() / h - 0.5

    def basis(x, y):
        return np.stack([np.ones_like(x), x, y, x * x, x * y, y * y], axis=1)

    a = basis(xn, yn)
    use = np.ones(sample.size, bool)
    for _ in range(3):
        coef, *_ = np.linalg.lstsq(a[use], sample[use], rcond=None)
        resid = sample - a @ coef
        r8 = cv2.normalize(resid, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
        t, _ = cv2.threshold(r8, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
        bright = r8.ravel() > t
        objects = ~bright if polarity == "dark" or (polarity == "auto" and bright.mean() > 0.5) else bright
        use = ~objects
    yy, xx = np.mgrid[0:h, 0:w]
    surface = (basis(xx.ravel() / w - 0.5, yy.ravel() / h - 0.5) @ coef).reshape(h, w)
    resid = gray.astype(np.float64) - surface
    return cv2.normalize(resid, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)


def _fill_holes(mask: np.ndarray) -> np.ndarray:
    h, w = mask.shape
    padded = np.zeros((h + 2, w + 2), np.uint8)
    padded[1:-1, 1:-1] = mask
    flood = padded.copy()
    ff_mask = np.zeros((h + 4, w + 4), np.uint8)
    cv2.floodFill(flood, ff_mask, (0, 0), 1)
    holes = flood[1:-1, 1:-1] == 0
    return (mask.astype(bool) | holes).astype(np.uint8)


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
