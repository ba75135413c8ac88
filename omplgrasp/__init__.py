"""omplgrasp: plan a collision-free motion of a parallel gripper to a stable grasp.

The method of artificial grid fields (a border field and a focus field over
the workspace grid, control points on the gripper, best-first search with
backtracking) of a 1990s paper draft on grasp planning in a cluttered
workspace (its text carries no title, authors or year; docs/METHOD.md maps its
sections to the code), built on OMPL.  Beyond the method: pads with friction, and
every grasp measured (force closure, the Ferrari-Canny epsilon, robustness
to pose errors: :mod:`omplgrasp.quality`) and ranked by it.

The modules in layers, bottom to top (a module imports only from its own
layer or lower ones; tests/test_layout.py holds the list): settings and errors
(:mod:`omplgrasp.settings`, :mod:`omplgrasp.errors`, :mod:`omplgrasp.angles`);
the grid (scene, fields, raster, collision, gripper, contact, motion,
navigation, potential, frames); grasps (grasp, candidates, antipodal, quality,
approach, feasibility); the model and OMPL (:mod:`omplgrasp.model`,
:mod:`omplgrasp.ompl`); the planners; the config (YAML, schema, parse); the
problem (build, problem, warmup); the API (plan, result, replan, pick); the
outputs (io, draw, fieldmaps, render, export, resultdoc); the app (cli,
benchmark).
"""

from __future__ import annotations

__version__ = "0.1.0"

import logging  # noqa: E402

logging.getLogger(__name__).addHandler(logging.NullHandler())  # progress lines: the application's choice

from . import kernelcache, planners  # noqa: E402
from .config import Config, load_config  # noqa: E402
from .errors import (  # noqa: E402
    ConfigError,
    GripperError,
    OmplgraspError,
    OutputError,
    PlanningError,
    SceneError,
)
from .pick import PickResult, plan_all  # noqa: E402
from .plan import Grasp, PlanResult, Reason, Status, plan  # noqa: E402
from .problem import GraspProblem, build_problem  # noqa: E402
from .replan import Replanner  # noqa: E402

kernelcache.refresh()  # before any kernel runs: a source a kernel inlines may have changed
kernelcache.defer_blas_check()  # before the first kernel: numba need not import scipy.linalg (0.1 s)

__all__ = [
    "Config",
    "ConfigError",
    "Grasp",
    "GraspProblem",
    "GripperError",
    "OmplgraspError",
    "OutputError",
    "PickResult",
    "PlanResult",
    "PlanningError",
    "Reason",
    "Replanner",
    "Status",
    "SceneError",
    "build_problem",
    "load_config",
    "plan",
    "plan_all",
    "planners",
]
