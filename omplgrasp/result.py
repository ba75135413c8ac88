"""The result of a plan: :class:`PlanResult` and its :class:`Grasp` records, the
``status`` and ``reason_code`` vocabularies, and the ``omplgrasp.result/1``
JSON document they make (README: "The result JSON").
"""

from __future__ import annotations

import enum
import json
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from . import __version__
from .approach import Approach
from .quality import Quality

if TYPE_CHECKING:
    from .model import GraspModel

__all__ = ["SCHEMA", "STATUSES", "Grasp", "PlanResult", "Reason", "Status"]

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
    #: the navigation function (``potential: navigation``) joins no goal to the start
    NAVIGATION_EXHAUSTED = "navigation_exhausted"
    RECHECK_FAILED = "recheck_failed"  #: the planner's grasps failed the re-check
    NO_VERIFIED_PATH = "no_verified_path"  #: grasps, but no verified path to one of them
    INVALID_START = "invalid_start"  #: the planner found no valid start state

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)


#: The reason code of each status of an up-front test (:class:`omplgrasp.feasibility.Diagnosis`).
_DIAGNOSIS_CODES = {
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
    #: the pose in the robot's frame (DESIGN, "Robot frame") and the opening in metres
    pose: dict | None = None
    width_m: float | None = None
    #: the pre-grasp and the straight approach to the grasp (DESIGN, "Robot frame")
    approach: Approach | None = None
    pre_grasp_width_m: float | None = None
    retreat: tuple[float, float] | None = None  # (desired, min) metres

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
            "width_m": None if self.width_m is None else float(self.width_m),
            **self._approach_records(),
        }

    def _approach_records(self) -> dict:
        if self.approach is None:  # no free straight approach of approach.min_distance
            return {"pre_grasp": None, "pre_grasp_approach": None, "post_grasp_retreat": None}
        desired, least = self.retreat
        return {
            "pre_grasp": {
                "q": [float(v) for v in self.approach.pre_grasp],
                "width_m": self.pre_grasp_width_m,
            },
            "pre_grasp_approach": {
                "direction": [1.0, 0.0, 0.0],
                "desired_distance": self.approach.distance_m,
                "min_distance": self.approach.min_distance_m,
            },
            "post_grasp_retreat": {
                "direction": [-1.0, 0.0, 0.0],
                "desired_distance": desired,
                "min_distance": least,
            },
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

    status: str
    planner: str
    scene: dict
    gripper: dict
    start: tuple | None
    grasps: list[Grasp] = field(default_factory=list)
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    stats: dict = field(default_factory=dict)
    reason: str | None = None
    #: what ended the run without a grasp, as a code
    reason_code: Reason | None = None
    #: explored configurations (N, 4) of the search, for pictures (not in the JSON)
    tree: np.ndarray | None = field(default=None, repr=False)
    #: the frame of the grasps' poses (``camera.frame``)
    frame: str = "image"
    #: the problem's model (scene, gripper, fields, ...), for pictures (not in the JSON)
    model: GraspModel | None = field(default=None, repr=False, compare=False)

    def __setattr__(self, name, value):
        if name == "status":
            value = Status(value)  # a status that is not one is a bug: ValueError
        elif name == "reason_code" and value is not None:
            value = Reason(value)
        super().__setattr__(name, value)

    @property
    def solved(self) -> bool:
        """Whether a stable grasp with a verified path was found."""
        return self.status == Status.EXACT_SOLUTION and bool(self.grasps)

    def to_dict(self) -> dict:
        """The ``omplgrasp.result/1`` document (README, "The result JSON")."""
        out = {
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
