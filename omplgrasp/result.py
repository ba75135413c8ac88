"""The result of a plan: :class:`PlanResult` and its :class:`Grasp` records, the
``status`` and ``reason_code`` vocabularies, and the ``omplgrasp.result/1``
JSON document they make (docs/RESULT.md).
"""

from __future__ import annotations

import enum
import json
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypedDict

import numpy as np

from . import __version__
from .approach import Approach
from .frames import LinkPose, Pose, Translation
from .quality import Quality

if TYPE_CHECKING:
    from .model import GraspModel

__all__ = ["SCHEMA", "STATUSES", "Grasp", "PlanResult", "PlanStats", "Reason", "Status"]

SCHEMA = "omplgrasp.result/1"


class Status(str, enum.Enum):
    """The ``status`` of a result: a string too (``result.status == "timeout"``, JSON)."""

    EXACT_SOLUTION = "exact_solution"  #: stable grasps and a verified path
    TIMEOUT = "timeout"  #: the termination condition came first
    EXHAUSTED = "exhausted"  #: a finite search found no grasp (not a proof)
    INFEASIBLE = "infeasible"  #: proved: no grasp can be reached
    INVALID_START = "invalid_start"  #: the planner found no valid start state

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)


#: Every ``status`` of a result (``approximate_solution`` is never produced).
STATUSES = tuple(s.value for s in Status)


class Reason(str, enum.Enum):
    """What ended a run without a grasp (``result.reason_code``, a string too);
    ``result.reason`` says it in words, with what was searched."""

    TIME_LIMIT = "time_limit"  #: the termination condition came during the search
    BUILD_TIME = "build_time"  #: the time limit passed while the scene and fields were built
    UNREACHABLE = "unreachable"  #: proved: no footprint touching the target is reachable
    TOO_WIDE = "too_wide"  #: the target is wider than the opening, and the lattice holds no grasp
    LATTICE_EXHAUSTED = "lattice_exhausted"  #: the planner searched all of its finite lattice
    SAMPLES_EXHAUSTED = "samples_exhausted"  #: the antipodal pipeline's samples hold no stable grasp
    EXCLUDED_CONTOUR = "excluded_contour"  #: ``scene.exclude_contour`` covers the target's whole contour
    #: the navigation function (``potential: navigation``) joins no goal to the start
    NAVIGATION_EXHAUSTED = "navigation_exhausted"
    RECHECK_FAILED = "recheck_failed"  #: the planner's grasps failed the re-check
    NO_VERIFIED_PATH = "no_verified_path"  #: grasps, but no verified path to one of them
    INVALID_START = "invalid_start"  #: the planner found no valid start state

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)


class PlanStats(TypedDict, total=False):
    """``PlanResult.stats``: what a plan measured and counted (a plain dict, as the
    JSON's ``stats``; docs/RESULT.md).  Times are seconds; a planner
    fills the counters it keeps."""

    time_s: float  #: the whole planning time: fields, enumeration, search, re-checks
    fields_s: float  #: the two fields
    first_grasp_s: float | None  #: from the start of planning to the first grasp with a path; None without
    warmup_s: float  #: loading the compiled kernels (before the clock)
    expansions: int
    validity_checks: int
    local_minima: int
    retractions: int
    evaluations: int
    contacts: int
    unstable_contacts: int
    candidates: int
    poses: int
    orientations_searched: int
    pairs: int
    converged: bool
    reused: bool  #: :class:`omplgrasp.Replanner`: the last result, re-verified, without a search
    replan: str  #: :class:`omplgrasp.Replanner`: what was reused, or why the planner ran


#: The reason code of each status of an up-front test (:class:`omplgrasp.feasibility.Diagnosis`).
DIAGNOSIS_CODES = {
    "infeasible": Reason.UNREACHABLE,
    "exhausted": Reason.TOO_WIDE,
    "timeout": Reason.TIME_LIMIT,
}


@dataclass(frozen=True)
class Grasp:
    """A re-checked stable grasp, in cells and radians (image frame)."""

    q: tuple[float, float, float, float]
    overlap: float
    potential: float
    focus_distance: float
    fingers: tuple
    palm: tuple  # () for a gripper without a palm (palm_thickness 0)
    contacts: tuple
    stable: bool = True
    quality: Quality | None = None
    #: the TCP's pose in the robot's frame (DESIGN, "Robot frame") and the opening in metres
    pose: Pose | None = None
    width_m: float | None = None
    #: the pre-grasp and the straight approach to the grasp (DESIGN, "Robot frame")
    approach: Approach | None = None
    pre_grasp_width_m: float | None = None
    retreat: tuple[float, float] | None = None  # (desired, min) metres
    #: the end-effector link's pose at the grasp (``pose`` moved back by ``robot.tcp_offset``)
    ee_pose: LinkPose | None = None
    #: the TCP's poses at the pre-grasp and at the end of the retreat (None without a pre-grasp)
    pre_grasp_pose: LinkPose | None = None
    retreat_pose: LinkPose | None = None
    #: the frame and the unit directions of the approach and the retreat (GripperTranslation)
    directions: tuple[str, list[float], list[float]] | None = None
    #: the pose is turned by pi about the approach (``closing`` from finger 2 to finger 1)
    yaw_flipped: bool = False

    def to_dict(self) -> dict:
        """The grasp's record in the result JSON (``grasps[i]``)."""
        return {
            "q": [float(v) for v in self.q],
            "stable": self.stable,
            "overlap": float(self.overlap),
            "potential": float(self.potential),
            "focus_distance": _finite(self.focus_distance),
            "fingers": [[[float(a), float(b)] for a, b in f] for f in self.fingers],
            "palm": [[float(a), float(b)] for a, b in self.palm],
            "contacts": [[[float(a), float(b)] for a, b in seg] for seg in self.contacts],
            "quality": None if self.quality is None else self.quality.to_dict(),
            "pose": self.pose,
            "ee_pose": self.ee_pose,
            "width_m": None if self.width_m is None else float(self.width_m),
            "yaw_flipped": self.yaw_flipped,
            **self._approach_records(),
        }

    def _approach_records(self) -> dict:
        if self.approach is None or self.retreat is None:  # no free straight approach
            return dict.fromkeys(("pre_grasp", "retreat", "pre_grasp_approach", "post_grasp_retreat"))
        desired, least = self.retreat
        frame, forward, back = self.directions or ("gripper", [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0])
        approach: Translation = {
            "direction": list(forward),
            "frame": frame,
            "desired_distance": self.approach.distance_m,
            "min_distance": self.approach.min_distance_m,
        }
        retreat: Translation = {
            "direction": list(back),
            "frame": frame,
            "desired_distance": desired,
            "min_distance": least,
        }
        return {
            "pre_grasp": {
                "q": [float(v) for v in self.approach.pre_grasp],
                "width_m": self.pre_grasp_width_m,
                "pose": self.pre_grasp_pose,
            },
            "retreat": {"pose": self.retreat_pose},
            "pre_grasp_approach": approach,
            "post_grasp_retreat": retreat,
        }

    def q_metres(self, resolution_m: float) -> tuple[float, float, float, float]:
        """``(x, y, theta, d)`` with x, y, d in metres (image axes)."""
        x, y, th, d = (float(v) for v in self.q)
        return (x * resolution_m, y * resolution_m, th, d * resolution_m)


def _finite(v):
    return None if v is None or not math.isfinite(v) else float(v)


@dataclass
class PlanResult:
    """The outcome of :func:`plan`; ``to_json()`` gives the ``omplgrasp.result/1`` document."""

    #: a :class:`Status`; a string given is made one
    status: Status
    planner: str
    scene: dict[str, Any]
    gripper: dict[str, Any]
    start: tuple[float, float, float, float] | None
    grasps: list[Grasp] = field(default_factory=list)
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    stats: PlanStats = field(default_factory=lambda: PlanStats())
    reason: str | None = None
    #: what ended the run without a grasp, as a code
    reason_code: Reason | None = None
    #: explored configurations (N, 4) of the search, for pictures (not in the JSON)
    tree: np.ndarray | None = field(default=None, repr=False)
    #: the frame of the grasps' poses (``camera.frame``)
    frame: str = "image"
    #: the problem's model (scene, gripper, fields, ...), for pictures (not in the JSON)
    model: GraspModel | None = field(default=None, repr=False, compare=False)
    #: the robot's tool conventions (:meth:`omplgrasp.frames.Tool.as_dict`), for the MoveIt records
    robot: dict | None = None

    def __setattr__(self, name: str, value: Any) -> None:
        if name == "status":
            value = Status(value)  # a status that is not one is a bug: ValueError
        elif name == "reason_code" and value is not None:
            value = Reason(value)
        super().__setattr__(name, value)

    @property
    def solved(self) -> bool:
        """Whether a stable grasp with a verified path was found."""
        return self.status == Status.EXACT_SOLUTION and bool(self.grasps)

    def to_dict(self) -> dict[str, Any]:
        """The ``omplgrasp.result/1`` document (docs/RESULT.md)."""
        out: dict[str, Any] = {
            "schema": SCHEMA,
            "status": self.status.value,
            "planner": self.planner,
            "scene": self.scene,
            "gripper": self.gripper,
            "start": None if self.start is None else [float(v) for v in self.start],
            "grasps": [g.to_dict() for g in self.grasps],
            "path": [[float(v) for v in q] for q in self.path],
            "stats": {k: (_finite(v) if isinstance(v, float) else v) for k, v in self.stats.items()},
            "frame": self.frame,
            "units": {"q": "cells, rad", "pose": "m"},
            **({} if self.robot is None else {"robot": self.robot}),
            "version": __version__,
        }
        if self.reason:
            out["reason"] = self.reason
        if self.reason_code is not None:
            out["reason_code"] = self.reason_code.value
        return out

    def to_json(self, indent: int | None = 2) -> str:
        """:meth:`to_dict` as JSON text (``indent`` as :func:`json.dumps` takes it)."""
        return json.dumps(self.to_dict(), indent=indent)
