"""Grasp poses in a robot's frame (DESIGN, "Robot frame").

A planar grasp ``q = (x, y, theta, d)`` in image cells becomes a 6-D pose in
the frame the ``camera`` section names: the pixel ``(x, y)`` maps to the
frame's ``(X, Y)`` (metres) by the affine ``transform`` ``[[a, b, tx], [c, e,
ty]]`` or by a homography of the table plane (three rows), and the gripper
frame's origin sits at height ``z``.  With ``A`` the linear part (the map's
Jacobian at the grasp centre, for a homography), the approach axis is ``A v`` and the closing axis ``A u``
(normalised; ``u = (cos theta, sin theta)`` from finger 1 to finger 2, ``v =
(-sin theta, cos theta)`` towards the fingertips), and the orientation is the
rotation whose columns are the approach axis, the closing axis and their
cross product: right-handed whatever the sign of ``det A`` (a camera that
mirrors the table flips the third axis, not the handedness).  A transform
that shears or scales the axes unequally makes ``A u`` and ``A v`` oblique;
the rotation then keeps the approach axis and takes the closing axis'
component perpendicular to it (Gram-Schmidt).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .config import CameraConfig
    from .gripper import Configuration

__all__ = ["RobotFrame", "rotation_quaternion"]


@dataclass(frozen=True)
class RobotFrame:
    """The pixel-to-frame map of a scene: ``frame`` name, ``transform`` and ``z``.

    ``transform`` is the config's matrix: two rows ``[[a, b, tx], [c, e, ty]]``
    (affine) or three (a homography of the table plane, ``(X w, Y w, w) = H
    (x, y, 1)``).  Directions and lengths at a pixel use the map's Jacobian
    there (:meth:`jacobian`), the same everywhere for an affine map.

    Attributes
    ----------
    frame : str
        The frame's name, copied into every pose.
    transform : tuple of 2 or 3 rows of 3 floats
        Pixel ``(x, y)`` to the frame's ``(X, Y)`` in metres.
    z : float
        ``Z`` (metres) of the gripper frame's origin in the frame.
    """

    frame: str
    transform: tuple[tuple[float, float, float], ...]
    z: float = 0.0

    @classmethod
    def default(cls, resolution_m: float) -> RobotFrame:
        """The image frame: ``[[r, 0, 0], [0, r, 0]]`` with ``r`` metres per cell.

        Parameters
        ----------
        resolution_m : float
            ``r``, metres per cell.

        Returns
        -------
        RobotFrame
            Named ``image``, at ``z = 0``.
        """
        r = float(resolution_m)
        return cls("image", ((r, 0.0, 0.0), (0.0, r, 0.0)), 0.0)

    @classmethod
    def of(cls, camera: CameraConfig | None, resolution_m: float) -> RobotFrame:
        """The frame of a config's ``camera`` section.

        Parameters
        ----------
        camera : omplgrasp.config.CameraConfig or None
            The section; None is the image frame (:meth:`default`).
        resolution_m : float
            Metres per cell, for a section without ``transform``.

        Returns
        -------
        RobotFrame
        """
        if camera is None or camera.transform is None:
            base = cls.default(resolution_m)
            name = "image" if camera is None else camera.frame
            return cls(name, base.transform, 0.0 if camera is None else float(camera.z))
        return cls(camera.frame, camera.transform, float(camera.z))

    @property
    def matrix(self) -> np.ndarray:
        """The 3 x 3 homogeneous matrix (last row ``[0, 0, 1]`` for an affine map)."""
        rows = [list(r) for r in self.transform]
        if len(rows) == 2:
            rows.append([0.0, 0.0, 1.0])
        return np.array(rows, float)

    @property
    def is_affine(self) -> bool:
        """Whether the map is affine: two rows, or a third row ``[0, 0, 1]``."""
        return len(self.transform) == 2 or tuple(self.transform[2]) == (0.0, 0.0, 1.0)

    def horizon_problem(self, shape: tuple[int, int]) -> str | None:
        """Why the map is not one of the table plane seen in an image of ``shape``.

        Parameters
        ----------
        shape : (H, W)
            The image's size in cells.

        Returns
        -------
        str or None
            The problem (the homography's horizon, ``w = 0``, crosses the
            image), to follow the ``camera.transform`` key in a message; None
            when the map is fine.
        """
        h, w = shape
        corners = np.array([[-0.5, -0.5, 1], [w - 0.5, -0.5, 1], [-0.5, h - 0.5, 1], [w - 0.5, h - 0.5, 1]])
        ws = corners @ self.matrix[2]
        if not (np.all(ws > 0) or np.all(ws < 0)):
            return "puts the horizon (w = 0) inside the image; give the homography of the table plane"
        return None

    def point(self, x: float, y: float) -> tuple[float, float]:
        """The frame's ``(X, Y)`` (metres) of the pixel ``(x, y)``.

        Parameters
        ----------
        x, y : float
            Image coordinates (cells).

        Returns
        -------
        (X, Y) : tuple of float
        """
        X, Y, w = self.matrix @ np.array([x, y, 1.0])
        return float(X / w), float(Y / w)

    def jacobian(self, x: float, y: float) -> np.ndarray:
        """The 2 x 2 derivative of :meth:`point` at the pixel ``(x, y)`` (metres per cell).

        Parameters
        ----------
        x, y : float
            Image coordinates (cells).

        Returns
        -------
        (2, 2) float array
            ``d(X, Y) / d(x, y)``.
        """
        H = self.matrix
        X, Y, w = H @ np.array([x, y, 1.0])
        return (H[:2, :2] - np.outer([X / w, Y / w], H[2, :2])) / w

    def pose(self, q: Configuration) -> dict[str, Any]:
        """The ``pose`` record of a grasp at ``q = (x, y, theta, d)``.

        Parameters
        ----------
        q : Configuration
            ``(x, y, theta, d)`` (cells, radians).

        Returns
        -------
        dict
            ``frame``, ``position`` ``[X, Y, z]`` (metres), ``orientation``
            (:func:`rotation_quaternion`), and the unit ``approach`` and
            ``closing`` directions ``[X, Y, 0]``.
        """
        x, y, theta, _ = (float(v) for v in q)
        A = self.jacobian(x, y)
        u = np.array([math.cos(theta), math.sin(theta)])
        v = np.array([-math.sin(theta), math.cos(theta)])
        approach = _unit(A @ v)
        closing = _unit(A @ u)
        X, Y = self.point(x, y)
        return {
            "frame": self.frame,
            "position": [X, Y, float(self.z)],
            "orientation": rotation_quaternion(approach, closing),
            "approach": [float(approach[0]) + 0.0, float(approach[1]) + 0.0, 0.0],
            "closing": [float(closing[0]) + 0.0, float(closing[1]) + 0.0, 0.0],
        }

    def width_m(self, q: Configuration) -> float:
        """The opening ``d`` in metres of the frame.

        Parameters
        ----------
        q : Configuration
            ``(x, y, theta, d)`` (cells, radians).

        Returns
        -------
        float
            The distance between the images of the two finger faces' centres
            (``d |A u|`` for an affine map).
        """
        x, y, theta, d = (float(v) for v in q)
        half = 0.5 * d * np.array([math.cos(theta), math.sin(theta)])
        a = np.array(self.point(x - half[0], y - half[1]))
        b = np.array(self.point(x + half[0], y + half[1]))
        return float(np.linalg.norm(b - a))


def _unit(w: np.ndarray) -> np.ndarray:
    return w / np.linalg.norm(w)


def rotation_quaternion(
    approach: Sequence[float] | np.ndarray, closing: Sequence[float] | np.ndarray
) -> list[float]:
    """The unit quaternion of the rotation with columns ``approach``, ``closing`` and their cross product.

    Parameters
    ----------
    approach : (2,) array_like
        The approach direction ``(X, Y)`` (planar, ``Z = 0``; any length).
    closing : (2,) array_like
        The closing direction ``(X, Y)``, made perpendicular to ``approach``.

    Returns
    -------
    list of 4 floats
        ``[qx, qy, qz, qw]`` with ``qw >= 0``.
    """
    from scipy.spatial.transform import Rotation  # scipy.spatial: when a pose is written

    x = np.array([approach[0], approach[1], 0.0], float)
    x /= np.linalg.norm(x)
    y = np.array([closing[0], closing[1], 0.0], float)
    y -= (y @ x) * x
    y /= np.linalg.norm(y)
    z = np.cross(x, y)
    q = Rotation.from_matrix(np.column_stack([x, y, z])).as_quat()  # (x, y, z, w)
    if q[3] < 0:
        q = -q
    return [float(v) + 0.0 for v in q]  # no -0.0
