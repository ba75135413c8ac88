"""The table-plane grid of a camera that sees the table at a slant (DESIGN, "Robot frame").

A ``camera.transform`` of three rows is the homography ``H`` of the table
plane: ``(X w, Y w, w) = H (x, y, 1)`` maps the image pixel ``(x, y)`` to the
frame's ``(X, Y)`` in metres.  Its scale changes over the image, so a grid of
the image's pixels is not metric.  :class:`Rectification` lays a metric grid
on the table instead: cells of ``resolution_m`` metres, axes turned as the
image's x axis runs at its centre (and mirrored as the image is), spanning the
image's view.  The camera's image and masks are warped onto it
(``cv2.warpPerspective``) before segmentation, the points of the config
(focus points, the target's point, the start) map exactly, and cells of the
grid that the camera does not see are obstacles.  The grid's cells map to the
frame by the affine :attr:`Rectification.grid_transform`, so poses, directions
and widths are those of the table.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from .errors import SceneError

__all__ = ["Rectification"]


def _apply(M: np.ndarray, x, y) -> tuple[np.ndarray, np.ndarray]:
    """The projective map ``M`` of the points ``(x, y)`` (arrays)."""
    X, Y, w = M @ np.vstack([np.ravel(x), np.ravel(y), np.ones(np.size(x))])
    return X / w, Y / w


@dataclass(frozen=True, eq=False)
class Rectification:
    """The metric grid on the table plane of a camera image and the maps between them.

    Attributes
    ----------
    to_grid : (3, 3) float array
        The homography of image pixels to grid cells (cell centres at whole numbers).
    shape : (H, W)
        The grid's size in cells.
    grid_transform : tuple of 2 rows of 3 floats
        The affine map ``[[a, b, tx], [c, e, ty]]`` of grid cells to the frame's
        ``(X, Y)`` (metres): ``|det| = resolution_m ** 2``.
    image_shape : (H, W)
        The camera image's size in pixels.
    """

    to_grid: np.ndarray
    shape: tuple[int, int]
    grid_transform: tuple[tuple[float, float, float], ...]
    image_shape: tuple[int, int]

    @classmethod
    def of(
        cls,
        homography: Sequence[Sequence[float]] | np.ndarray,
        image_shape: tuple[int, int],
        resolution_m: float,
        max_pixels: int,
    ) -> Rectification:
        """The grid of ``resolution_m`` cells spanning the view of an image of ``image_shape``.

        Parameters
        ----------
        homography : (3, 3) array_like
            ``H``: image pixel to frame metres (its horizon outside the image).
        image_shape : (H, W)
            The image's size in pixels.
        resolution_m : float
            The grid's cell size (metres).
        max_pixels : int
            A grid of more cells is refused.

        Returns
        -------
        Rectification

        Raises
        ------
        SceneError
            When the grid would have more than ``max_pixels`` cells.
        """
        H = np.asarray(homography, float)
        h, w = image_shape
        cx, cy = (w - 1) / 2, (h - 1) / 2
        X, Y, s = H @ np.array([cx, cy, 1.0])
        J = (H[:2, :2] - np.outer([X / s, Y / s], H[2, :2])) / s  # d(X, Y) / d(x, y) at the centre
        mirror = -1.0 if np.linalg.det(J) < 0 else 1.0
        phi = math.atan2(J[1, 0], J[0, 0])  # the image's x axis on the table
        c, n = math.cos(phi), math.sin(phi)
        R = resolution_m * np.array([[c, -mirror * n], [n, mirror * c]])  # grid axes on the table
        corners = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [w - 0.5, h - 0.5], [-0.5, h - 0.5]])
        tx, ty = _apply(H, corners[:, 0], corners[:, 1])
        g = np.linalg.solve(R, np.vstack([tx, ty]))  # the corners in grid units (no offset yet)
        lo = g.min(axis=1)
        size = np.ceil(g.max(axis=1) - lo - 1e-9).astype(int)
        gw, gh = int(max(size[0], 1)), int(max(size[1], 1))
        if gw * gh > max_pixels:
            raise SceneError(
                f"camera.transform: the table-plane grid of the image would be {gw}x{gh} cells at "
                f"scene.resolution_m {resolution_m:g}, more than scene.max_pixels ({max_pixels}); "
                "raise scene.resolution_m or the limit"
            )
        offset = R @ (lo + 0.5)  # the frame's (X, Y) of cell (0, 0)'s centre
        T = np.array([[R[0, 0], R[0, 1], offset[0]], [R[1, 0], R[1, 1], offset[1]], [0.0, 0.0, 1.0]])
        to_grid = np.linalg.solve(T, H)
        (a, b, tx), (c, e, ty) = (row.tolist() for row in T[:2])
        transform = ((a + 0.0, b + 0.0, tx + 0.0), (c + 0.0, e + 0.0, ty + 0.0))
        return cls(to_grid / to_grid[2, 2], (gh, gw), transform, (int(h), int(w)))

    def points(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """The grid cells of image pixels.

        Parameters
        ----------
        x, y : array_like
            Image coordinates (pixels).

        Returns
        -------
        gx, gy : float arrays
            Grid coordinates (cells), flattened.
        """
        return _apply(self.to_grid, x, y)

    def point(self, x: float, y: float) -> tuple[float, float]:
        """The grid cell of one image pixel.

        Parameters
        ----------
        x, y : float
            Image coordinates (pixels).

        Returns
        -------
        (gx, gy) : tuple of float
        """
        gx, gy = self.points(x, y)
        return float(gx[0]), float(gy[0])

    def angle(self, x: float, y: float, theta: float) -> float:
        """The grid's angle of an image direction at a pixel.

        Parameters
        ----------
        x, y : float
            The pixel (image coordinates).
        theta : float
            The direction in the image (radians).

        Returns
        -------
        float
            Its direction on the grid (radians, ``atan2``).
        """
        M = self.to_grid
        X, Y, w = M @ np.array([x, y, 1.0])
        J = (M[:2, :2] - np.outer([X / w, Y / w], M[2, :2])) / w
        u = J @ np.array([math.cos(theta), math.sin(theta)])
        return math.atan2(u[1], u[0])

    def warp(self, image: np.ndarray, *, nearest: bool, fill: float) -> np.ndarray:
        """``image`` (pixels) resampled on the grid, ``fill`` where the camera does not see.

        Parameters
        ----------
        image : (h, w) array
            Of the camera image's size.
        nearest : bool
            Nearest-neighbour sampling (masks, labels); else bilinear.
        fill : float
            The value of the cells outside the image.

        Returns
        -------
        (H, W) array of ``image``'s dtype
        """
        flags = cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR
        src = image.astype(np.uint8) if image.dtype == bool else image
        out = cv2.warpPerspective(
            src,
            self.to_grid,
            (self.shape[1], self.shape[0]),
            flags=flags,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=fill,
        )
        return out.astype(bool) if image.dtype == bool else out

    def visible(self) -> np.ndarray:
        """The grid cells whose centres the camera sees.

        Returns
        -------
        (H, W) bool array
            True where a cell centre's image lies inside the image.
        """
        gh, gw = self.shape
        ys, xs = np.mgrid[0:gh, 0:gw]
        px, py = _apply(np.linalg.inv(self.to_grid), xs.ravel(), ys.ravel())
        h, w = self.image_shape
        inside = (px >= -0.5) & (px <= w - 0.5) & (py >= -0.5) & (py <= h - 0.5)
        return inside.reshape(gh, gw)
