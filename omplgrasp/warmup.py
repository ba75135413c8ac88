"""Compile (or load from numba's cache) every compiled kernel once per process.

The first call of a numba kernel compiles it -- seconds on a new machine, a
second or so to load from the cache after that.  Planning calls this before
its clock starts, so that time limits and timings measure planning only.
"""

from __future__ import annotations

import functools
import time

import numpy as np


@functools.cache
def warmup() -> float:
    """Run every kernel on a tiny problem; returns the seconds it took (once per process)."""
    from ompl import base as ob

    from .candidates import enumerate_grasps
    from .gripper import Gripper
    from .planners import make_planner
    from .problem import GraspProblem
    from .scene import Scene

    t0 = time.perf_counter()
    target = np.zeros((64, 64), bool)
    target[28:36, 26:38] = True
    obstacles = np.zeros_like(target)
    obstacles[5:10, 5:10] = True
    scene = Scene.from_masks(target, obstacles)
    gripper = Gripper(finger_length=8, finger_thickness=2, palm_thickness=2, min_opening=0, max_opening=16)
    problem = GraspProblem(scene, gripper, start=(32.0, 14.0, 0.0, 16.0))
    enumerate_grasps(problem.checker, problem.fields.focus, orientations=2)
    planner = make_planner("potential_bfs", problem.si, {"max_grasps": 2})
    problem.ss.setPlanner(planner)
    problem.ss.solve(ob.timedPlannerTerminationCondition(10.0))
    problem.objective.motionCost(
        problem.state((32.0, 14.0, 0.0, 16.0)), problem.state((30.0, 14.0, 0.1, 14.0))
    )
    from .plan import verify_path

    if planner.grasps():
        verify_path(problem, planner.path_to(planner.grasps()[0].node))
    return time.perf_counter() - t0
