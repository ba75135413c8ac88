"""Grasp poses in a robot's frame (DESIGN, "Robot frame").

A planar grasp ``q = (x, y, theta, d)`` in grid cells becomes a 6-D pose in
the frame the ``camera`` section names: the cell ``(x, y)`` maps to the
frame's ``(X, Y)`` (metres) by the affine ``transform`` ``[[a, b, tx], [c, e,
ty]]`` (or a homography of the table plane, three rows; a camera's image is
rectified by it first, :mod:`omplgrasp.rectify`), and the TCP sits at height
``z``.  With ``A`` the linear part (the map's Jacobian at the grasp centre),
``u = (cos theta, sin theta)`` from finger 1 to finger 2 and ``v = (-sin
theta, cos theta)`` towards the fingertips, the tool's closing axis is ``A u``
normalised and its approach axis ``A v`` normalised (``planar``) or ``(0, 0,
-1)``, into the table (``top_down``).  The orientation is the rotation whose
column named by ``tool_axes[0]`` is the approach axis, by ``tool_axes[1]``
the closing axis (its part perpendicular to the approach, for a transform
that shears), and the third completes a right-handed frame whatever the sign
of ``det A`` (a camera that mirrors the table flips the third axis, not the
handedness).

A parallel-jaw tool turned by pi about its approach axis holds the same
grasp with its fingers swapped: of the closing axis' two yaws (``theta`` and
``theta + pi``) the pose takes the one in ``yaw_limits`` nearest the start's
(:meth:`RobotFrame.yaw_sign`).  ``q``, the fingers and the contacts stay as
the planner checked them; a pose turned so has ``closing = -A u`` (from
finger 2 to finger 1) and its grasp record says ``yaw_flipped: true``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal, TypedDict

import numpy as np

if TYPE_CHECKING:
    from .gripper import Configuration
    from .settings.types import CameraConfig, RobotConfig

__all__ = [
    "LinkPose",
    "Pose",
    "RobotFrame",
    "Tool",
    "Translation",
    "rotation_quaternion",
]


class LinkPose(TypedDict):
    """A pose in a named frame: ``position`` (metres), ``orientation`` ``[qx, qy, qz, qw]``."""

    frame: str
    position: list[float]
    orientation: list[float]


class Pose(TypedDict):
    """The TCP's pose of a grasp: a :class:`LinkPose` with its unit ``approach`` and ``closing`` axes."""

    frame: str
    position: list[float]
    orientation: list[float]
    approach: list[float]
    closing: list[float]


class Translation(TypedDict):
    """A straight motion of the tool, as moveit_msgs/GripperTranslation has it.

    The unit ``direction`` in ``frame``, ``desired_distance`` and ``min_distance`` (metres).
    """

    direction: list[float]
    frame: str
    desired_distance: float
    min_distance: float


#: The unit vectors of the tool's axes.
_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class Tool:
    """How the robot's tool is described (the ``robot`` config section).

    Attributes
    ----------
    approach : {"planar", "top_down"}
        ``planar``: the tool approaches in the table plane along ``A v``;
        ``top_down``: from above, along ``(0, 0, -1)``.
    tool_axes : (str, str)
        The tool axes (``x``, ``y``, ``z``) along the approach and the closing directions.
    tcp_offset : float
        Metres from the end-effector link's origin to the TCP, along the approach.
    ee_link : str
        The end-effector link: the frame of the directions with ``directions = "ee_link"``.
    directions : {"ee_link", "base"}
        The frame of the approach and retreat directions (``base``: the camera's frame).
    finger_joints : (str, str)
        The finger joints of the MoveIt postures.
    yaw_limits : (float, float)
        Radians: the allowed yaw of the closing axis about the table normal.
    """

    approach: Literal["planar", "top_down"] = "planar"
    tool_axes: tuple[str, str] = ("z", "y")
    tcp_offset: float = 0.0
    ee_link: str = "tool0"
    directions: Literal["ee_link", "base"] = "ee_link"
    finger_joints: tuple[str, str] = ("finger_1_joint", "finger_2_joint")
    yaw_limits: tuple[float, float] = (-math.pi, math.pi)

    @classmethod
    def of(cls, robot: RobotConfig | None, palm_thickness: float = 1.0) -> Tool:
        """The tool of a config's ``robot`` section.

        Parameters
        ----------
        robot : omplgrasp.settings.types.RobotConfig or None
            The section; None is the defaults.
        palm_thickness : float
            The gripper's palm (cells): ``approach`` not given is ``top_down``
            when it is 0, else ``planar``.

        Returns
        -------
        Tool
        """
        if robot is None:
            return cls("top_down" if palm_thickness == 0 else "planar")
        approach = robot.approach or ("top_down" if palm_thickness == 0 else "planar")
        return cls(
            approach,  # type: ignore[arg-type]
            tuple(robot.tool_axes),  # type: ignore[arg-type]
            float(robot.tcp_offset),
            robot.ee_link,
            robot.directions,  # type: ignore[arg-type]
            tuple(robot.finger_joints),  # type: ignore[arg-type]
            (float(robot.yaw_limits[0]), float(robot.yaw_limits[1])),
        )

    @property
    def top_down(self) -> bool:
        """Whether the tool approaches from above."""
        return self.approach == "top_down"

    def as_dict(self) -> dict:
        """The result's ``robot`` record: every attribute, lists for tuples."""
        return {
            "approach": self.approach,
            "tool_axes": list(self.tool_axes),
            "tcp_offset": self.tcp_offset,
            "ee_link": self.ee_link,
            "directions": self.directions,
            "finger_joints": list(self.finger_joints),
            "yaw_limits": list(self.yaw_limits),
        }


@dataclass(frozen=True)
class GraspPoses:
    """The poses of a grasp (DESIGN, "Robot frame").

    Attributes
    ----------
    pose : Pose
        The TCP at the grasp.
    ee_pose : LinkPose
        The end-effector link at the grasp: ``pose`` moved back by ``tcp_offset``
        along the approach.
    pre_grasp : LinkPose or None
        The TCP at the pre-grasp, ``pre_grasp_m`` back along the approach (None without one).
    retreat : LinkPose or None
        The TCP at the end of the retreat, ``retreat_m`` back along the approach.
    yaw_flipped : bool
        Whether the pose is turned by pi about the approach: ``closing = -A u``.
    """

    pose: Pose
    ee_pose: LinkPose
    pre_grasp: LinkPose | None
    retreat: LinkPose | None
    yaw_flipped: bool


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
        ``Z`` (metres) of the TCP in the frame.
    tool : Tool
        The robot's tool conventions.
    """

    frame: str
    transform: tuple[tuple[float, float, float], ...]
    z: float = 0.0
    tool: Tool = field(default_factory=Tool)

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
    def of(cls, camera: CameraConfig | None, resolution_m: float, tool: Tool | None = None) -> RobotFrame:
        """The frame of a config's ``camera`` section.

        Parameters
        ----------
        camera : omplgrasp.settings.types.CameraConfig or None
            The section; None is the image frame (:meth:`default`).
        resolution_m : float
            Metres per cell, for a section without ``transform``.
        tool : Tool, optional
            The robot's tool (:meth:`Tool.of`); the defaults of a planar tool by default.

        Returns
        -------
        RobotFrame
            With the section's ``transform`` as given (a 3 x 3 homography of
            the camera image; :func:`omplgrasp.rectify.grid_frame` gives the
            frame of the rectified grid).
        """
        tool = Tool() if tool is None else tool
        if camera is None or camera.transform is None:
            base = cls.default(resolution_m)
            name = "image" if camera is None else camera.frame
            return cls(name, base.transform, 0.0 if camera is None else float(camera.z), tool)
        return cls(camera.frame, camera.transform, float(camera.z), tool)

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

    def closing_yaw(self, q: Configuration) -> float:
        """The yaw (radians, ``atan2``) of ``A u``, the closing axis from finger 1 to finger 2.

        Parameters
        ----------
        q : Configuration
            ``(x, y, theta, d)`` (cells, radians).

        Returns
        -------
        float
            In ``(-pi, pi]``.
        """
        x, y, theta = (float(v) for v in q[:3])
        cx, cy = self.jacobian(x, y) @ np.array([math.cos(theta), math.sin(theta)])
        return math.atan2(cy, cx)

    def yaw_sign(self, q: Configuration, start: Configuration | None = None) -> int:
        """``+1`` to keep the closing axis ``A u``, ``-1`` to turn the tool by pi.

        Of the closing axis' yaws ``y`` (:meth:`closing_yaw`) and ``y + pi``, the
        one that lies in ``tool.yaw_limits`` (modulo ``2 pi``) nearest the
        start's closing yaw (taken into the limits, or nearest them); ``+1`` on
        a tie.  A function of ``q`` and ``start`` alone: the same in every run.

        Parameters
        ----------
        q : Configuration
            The grasp ``(x, y, theta, d)``.
        start : Configuration, optional
            The start; without one its yaw is the middle of the limits.

        Returns
        -------
        int
        """
        lo, hi = self.tool.yaw_limits
        ref = 0.5 * (lo + hi) if start is None else _nearest_turn(self.closing_yaw(start), lo, hi)
        yaw = self.closing_yaw(q)
        best, cost = 1, math.inf
        for sign, y in ((1, yaw), (-1, yaw + math.pi)):
            for r in _turns_within(y, lo, hi):
                if abs(r - ref) < cost - 1e-12:
                    best, cost = sign, abs(r - ref)
        return best

    def axes(self, q: Configuration, sign: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """The tool's unit approach and closing axes ``(X, Y, Z)`` at ``q``.

        Parameters
        ----------
        q : Configuration
            ``(x, y, theta, d)`` (cells, radians).
        sign : {1, -1}
            ``-1``: the tool turned by pi about its approach (:meth:`yaw_sign`).

        Returns
        -------
        approach, closing : (3,) float arrays
            ``closing = sign A u`` normalised (Z 0); ``approach = A v``
            normalised (``planar``) or ``(0, 0, -1)`` (``top_down``).
        """
        x, y, theta = (float(v) for v in q[:3])
        A = self.jacobian(x, y)
        u = np.array([math.cos(theta), math.sin(theta)])
        v = np.array([-math.sin(theta), math.cos(theta)])
        closing = np.append(sign * _unit(A @ u), 0.0)
        approach = np.array([0.0, 0.0, -1.0]) if self.tool.top_down else np.append(_unit(A @ v), 0.0)
        return approach, closing

    def pose(self, q: Configuration, start: Configuration | None = None, *, sign: int | None = None) -> Pose:
        """The TCP's ``pose`` record of a grasp at ``q = (x, y, theta, d)``.

        Parameters
        ----------
        q : Configuration
            ``(x, y, theta, d)`` (cells, radians).
        start : Configuration, optional
            The start, whose yaw picks the grasp's (:meth:`yaw_sign`).
        sign : {1, -1}, optional
            The yaw's sign as :meth:`yaw_sign` gives it (computed by default).

        Returns
        -------
        Pose
            ``frame``, ``position`` ``[X, Y, z]`` (metres), ``orientation``
            (:func:`rotation_quaternion` with ``tool.tool_axes``), and the unit
            ``approach`` and ``closing`` axes (:meth:`axes`).
        """
        sign = self.yaw_sign(q, start) if sign is None else sign
        approach, closing = self.axes(q, sign)
        X, Y = self.point(float(q[0]), float(q[1]))
        return {
            "frame": self.frame,
            "position": [X, Y, float(self.z)],
            "orientation": rotation_quaternion(approach, closing, self.tool.tool_axes),
            "approach": _plain(approach),
            "closing": _plain(closing),
        }

    def grasp_poses(
        self,
        q: Configuration,
        start: Configuration | None = None,
        pre_grasp_m: float | None = None,
        retreat_m: float | None = None,
    ) -> GraspPoses:
        """Every pose of a grasp: the TCP's, the end-effector link's, the pre-grasp's and the retreat's.

        Parameters
        ----------
        q : Configuration
            The grasp ``(x, y, theta, d)`` (cells, radians).
        start : Configuration, optional
            The start, whose yaw picks the grasp's (:meth:`yaw_sign`).
        pre_grasp_m, retreat_m : float, optional
            Metres of the approach and of the retreat: their poses lie this far
            back along the approach axis, with the grasp's orientation (above
            it for ``top_down``); None: no such pose.

        Returns
        -------
        GraspPoses
        """
        sign = self.yaw_sign(q, start)
        pose = self.pose(q, sign=sign)
        approach = np.array(pose["approach"])

        def back(metres: float) -> LinkPose:
            return {
                "frame": pose["frame"],
                "position": _plain(np.array(pose["position"]) - metres * approach),
                "orientation": list(pose["orientation"]),
            }

        return GraspPoses(
            pose,
            back(self.tool.tcp_offset),
            None if pre_grasp_m is None else back(pre_grasp_m),
            None if retreat_m is None else back(retreat_m),
            sign < 0,
        )

    def directions(self, pose: Pose) -> tuple[str, list[float], list[float]]:
        """The frame and the unit directions of the approach and the retreat (GripperTranslation).

        Parameters
        ----------
        pose : Pose
            The grasp's pose (its ``approach`` for ``directions: base``).

        Returns
        -------
        frame, approach, retreat
            ``tool.ee_link`` and the unit vector of ``tool.tool_axes[0]``
            (``directions: ee_link``), or the pose's frame and its approach
            axis (``base``); the retreat is the approach's negative.
        """
        if self.tool.directions == "base":
            a = [float(c) for c in pose["approach"]]
            return pose["frame"], a, _plain(-np.array(a))
        a = list(_AXES[self.tool.tool_axes[0]])
        return self.tool.ee_link, a, _plain(-np.array(a))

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


def _plain(w: np.ndarray) -> list[float]:
    """A vector as a list of floats, without ``-0.0``."""
    return [float(c) + 0.0 for c in w]


def _turns_within(yaw: float, lo: float, hi: float) -> list[float]:
    """``yaw + 2 pi k`` for every whole ``k`` that puts it in ``[lo, hi]`` (a nanoradian's slack)."""
    eps = 1e-9
    k0 = math.ceil((lo - eps - yaw) / (2 * math.pi))
    out = []
    while yaw + 2 * math.pi * k0 <= hi + eps:
        out.append(yaw + 2 * math.pi * k0)
        k0 += 1
    return out


def _nearest_turn(yaw: float, lo: float, hi: float) -> float:
    """``yaw + 2 pi k`` in ``[lo, hi]`` (the one nearest their middle), else nearest the interval."""
    inside = _turns_within(yaw, lo, hi)
    mid = 0.5 * (lo + hi)
    if inside:
        return min(inside, key=lambda r: abs(r - mid))
    k = round((mid - yaw) / (2 * math.pi))
    cands = [yaw + 2 * math.pi * j for j in (k - 1, k, k + 1)]
    return min(cands, key=lambda r: max(lo - r, r - hi, 0.0))


def _third_axis(first: str, second: str) -> tuple[str, bool]:
    """The tool axis neither ``first`` nor ``second`` names, and whether it is ``first x second``
    (a cyclic order x, y, z) rather than ``second x first``."""
    (third,) = set("xyz") - {first, second}
    return third, (first + second + third) in ("xyz", "yzx", "zxy")


def _matrix_quaternion(m: np.ndarray) -> np.ndarray:
    """``[qx, qy, qz, qw]``, ``qw >= 0``, of ``m``: scipy's ``Rotation.from_matrix(m).as_quat()``."""
    if not np.allclose(m @ m.T, np.eye(3), rtol=1e-5, atol=1e-12):  # scipy's nearest rotation first
        m = np.matmul(*np.linalg.svd(m)[::2])
    t = m[0, 0] + m[1, 1] + m[2, 2]
    i = int(np.argmax((m[0, 0], m[1, 1], m[2, 2], t)))  # the largest of four (Shepperd), as scipy
    j, k = (i + 1) % 3, (i + 2) % 3
    q = np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1], 1 + t])
    if i < 3:
        q[i], q[j], q[k], q[3] = 1 - t + 2 * m[i, i], m[j, i] + m[i, j], m[k, i] + m[i, k], m[k, j] - m[j, k]
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def rotation_quaternion(
    approach: Sequence[float] | np.ndarray,
    closing: Sequence[float] | np.ndarray,
    tool_axes: Sequence[str] = ("z", "y"),
) -> list[float]:
    """The unit quaternion of the rotation whose ``tool_axes`` columns are ``approach`` and ``closing``.

    Parameters
    ----------
    approach : (2,) or (3,) array_like
        The approach direction (``Z = 0`` if two are given; any length).
    closing : (2,) or (3,) array_like
        The closing direction, made perpendicular to ``approach`` (Gram-Schmidt).
    tool_axes : (str, str)
        The columns (``x``, ``y``, ``z``) of ``approach`` and of ``closing``;
        the third column completes a right-handed frame.  Default ``[z, y]``:
        ``x = y x z``.

    Returns
    -------
    list of 4 floats
        ``[qx, qy, qz, qw]`` with ``qw >= 0``.
    """
    a = np.zeros(3)
    a[: len(approach)] = np.asarray(approach, float)
    a /= np.linalg.norm(a)
    c = np.zeros(3)
    c[: len(closing)] = np.asarray(closing, float)
    c -= (c @ a) * a
    c /= np.linalg.norm(c)
    first, second = tool_axes
    third, cyclic = _third_axis(first, second)
    m = np.zeros((3, 3))
    col = {"x": 0, "y": 1, "z": 2}
    m[:, col[first]] = a
    m[:, col[second]] = c
    m[:, col[third]] = np.cross(a, c) if cyclic else np.cross(c, a)
    return [float(v) + 0.0 for v in _matrix_quaternion(m)]  # no -0.0; no scipy import (0.1 s)
