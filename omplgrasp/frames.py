"""Grasp poses in a robot's frame (DESIGN, "Robot frame").

A planar grasp ``q = (x, y, theta, d)`` in image cells becomes a 6-D pose in
the frame the ``camera`` section names: the pixel ``(x, y)`` maps to the
frame's ``(X, Y)`` (metres) by the affine ``transform`` ``[[a, b, tx], [c, e,
ty]]``, and the gripper frame's origin sits at height ``z``.  With ``A`` the
linear part, the approach axis is ``A v`` and the closing axis ``A u``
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
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["RobotFrame", "rotation_quaternion"]


@dataclass(frozen=True)
class RobotFrame:
    """The pixel-to-frame map of a scene: ``frame`` name, ``transform`` (2 x 3), ``z``."""

    frame: str
    transform: tuple[tuple[float, float, float], tuple[float, float, float]]
    z: float = 0.0

    @classmethod
    def default(cls, resolution_m: float) -> RobotFrame:
        """The image frame: ``[[r, 0, 0], [0, r, 0]]`` with ``r`` metres per cell."""
        r = float(resolution_m)
        return cls("image", ((r, 0.0, 0.0), (0.0, r, 0.0)), 0.0)

    @classmethod
    def of(cls, camera, resolution_m: float) -> RobotFrame:
        """The frame of a config's ``camera`` section (:class:`omplgrasp.config.CameraConfig`)."""
        if camera is None or camera.transform is None:
            base = cls.default(resolution_m)
            name = "image" if camera is None else camera.frame
            return cls(name, base.transform, 0.0 if camera is None else float(camera.z))
        return cls(camera.frame, camera.transform, float(camera.z))

    @property
    def linear(self) -> np.ndarray:
        return np.array([row[:2] for row in self.transform], float)

    @property
    def offset(self) -> np.ndarray:
        return np.array([row[2] for row in self.transform], float)

    def point(self, x: float, y: float) -> tuple[float, float]:
        """The frame's ``(X, Y)`` (metres) of the pixel ``(x, y)``."""
        X, Y = self.linear @ np.array([x, y], float) + self.offset
        return float(X), float(Y)

    def pose(self, q) -> dict:
        """The ``pose`` record of a grasp at ``q = (x, y, theta, d)``."""
        x, y, theta, _ = (float(v) for v in q)
        A = self.linear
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

    def width_m(self, q) -> float:
        """The opening ``d`` in metres of the frame: ``d |A u|``."""
        theta, d = float(q[2]), float(q[3])
        return float(d * np.linalg.norm(self.linear @ np.array([math.cos(theta), math.sin(theta)])))


def _unit(w: np.ndarray) -> np.ndarray:
    return w / np.linalg.norm(w)


def rotation_quaternion(approach, closing) -> list[float]:
    """The unit quaternion ``[qx, qy, qz, qw]`` of the rotation whose columns are
    ``approach``, ``closing`` (made perpendicular to it) and their cross product;
    both are planar (``z = 0``) directions.  ``qw >= 0``."""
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
