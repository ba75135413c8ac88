"""The checked config of each stage: one frozen dataclass per section, its
defaults the defaults of the section's keys (:mod:`omplgrasp.config.schema`
declares how each key is read into them)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .limits import SEGMENTATION_DEFAULTS


@dataclass(frozen=True)
class SceneConfig:
    image: str | np.ndarray | None = None  # a path, or the image itself (library calls)
    target_mask: str | np.ndarray | None = None
    obstacle_mask: str | np.ndarray | None = None
    polygons: dict | None = None
    target: Any = "center"  # center | largest | {"label": N} | {"point": [x, y]}
    resolution_m: float = 0.001
    focus: Any = "centroid"
    exclude_contour: tuple = ()
    segmentation: dict = field(default_factory=lambda: dict(SEGMENTATION_DEFAULTS))
    max_pixels: int = 64_000_000


@dataclass(frozen=True)
class GripperConfig:
    finger_length: float = 30.0
    finger_thickness: float = 6.0
    palm_thickness: float = 8.0
    min_opening: float = 0.0
    max_opening: float = 60.0
    face_points: int = 5
    finger_polygon: tuple | None = None
    min_overlap: float = 1.0
    friction: float = 0.0


@dataclass(frozen=True)
class FieldsConfig:
    connectivity: int = 4
    alpha: float = 1.0
    beta: float = 1.0


@dataclass(frozen=True)
class PlannerConfig:
    name: str = "potential_bfs"
    time_limit: float = 5.0
    seed: int = 1
    params: dict = field(default_factory=dict)
    #: when the paper's planner stops (:data:`STOPS`)
    stop: str = "converged"
    # classical two-phase pipeline (OMPL planners): grasp enumeration lattice
    orientations: int = 36
    goals: int = 50
    # antipodal two-phase pipeline (antipodal_<planner>): first contacts sampled on the
    # contour (omplgrasp.antipodal.DEFAULT_SAMPLES)
    samples: int = 2000


@dataclass(frozen=True)
class QualityConfig:
    """How grasps are measured and ranked (DESIGN, "Grasp physics and quality").

    ``noise_xy`` (cells) and ``noise_theta`` (radians) are the standard
    deviations of the grasp-centre and orientation errors of the perturbed
    closings that measure ``robust``; ``samples`` of them per grasp.
    """

    rank: str = "focus"
    noise_xy: float = 1.0
    noise_theta: float = 0.035
    samples: int = 32


@dataclass(frozen=True)
class TranslationConfig:
    """A straight motion along the approach axis (moveit_msgs/GripperTranslation):
    the pre-grasp approach or the post-grasp retreat, in metres of the robot's frame."""

    desired_distance: float = 0.02
    min_distance: float = 0.01


@dataclass(frozen=True)
class CameraConfig:
    """The frame poses are given in (DESIGN, "Robot frame"); ``transform`` None is
    ``[[r, 0, 0], [0, r, 0]]`` with ``r = scene.resolution_m`` (frame ``image``)."""

    frame: str = "image"
    transform: tuple | None = None
    z: float = 0.0


@dataclass(frozen=True)
class RobotConfig:
    """How the robot's tool is described (DESIGN, "Robot frame").

    ``approach`` None is resolved by :func:`omplgrasp.config.parse_config`:
    ``top_down`` for a gripper without a palm in the plane (``palm_thickness``
    0), else ``planar``.  ``tool_axes`` names the tool axes along the approach
    and the closing directions; ``tcp_offset`` (metres) runs from the
    end-effector link ``ee_link`` to the TCP along the approach;
    ``directions`` is the frame of the approach and retreat directions
    (``ee_link`` or ``base``, the camera's frame); ``yaw_limits`` (radians)
    bound the yaw of the closing axis about the table normal.
    """

    approach: str | None = None
    tool_axes: tuple[str, str] = ("z", "y")
    tcp_offset: float = 0.0
    ee_link: str = "tool0"
    directions: str = "ee_link"
    finger_joints: tuple[str, str] = ("finger_1_joint", "finger_2_joint")
    yaw_limits: tuple[float, float] = (-math.pi, math.pi)


@dataclass(frozen=True)
class OutputConfig:
    json: str | None = None
    png: str | None = None
    tree: bool = False
