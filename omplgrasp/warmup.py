"""Compile (or load from numba's cache) every compiled kernel once per process.

The first call of a numba kernel compiles it -- seconds on a new machine, a
second or so to load from the cache after that.  Planning calls this before
its clock starts, so that time limits and timings measure planning only.

A signal while the kernels load may not come out as the exception its
handler raised: loading a cached kernel calls back into Python from C (a
``KeyboardInterrupt`` raised there comes out as a ``SystemError``), Python
only prints an exception raised in a ``__del__`` or a callback that cannot
pass it on, and the search here runs inside OMPL's C++ ``solve``.  The
command line therefore records the signal in its handler and looks at the
record after this returns (:func:`omplgrasp.io.signalled`).
"""

from __future__ import annotations

import functools
import time

import numpy as np
from ompl import base as ob

from .candidates import enumerate_grasps
from .feasibility import diagnose
from .gripper import Gripper
from .ompl.log import quiet_ompl
from .ompl.validity import verify_path
from .planners import make_planner
from .planners.keyset import keyset, keyset_clear
from .problem import GraspProblem
from .scene import Scene


@functools.cache
def warmup() -> float:
    """Run every kernel on a tiny problem; returns the seconds it took (once per process)."""
    t0 = time.perf_counter()
    target = np.zeros((64, 64), bool)
    target[28:36, 26:38] = True
    obstacles = np.zeros_like(target)
    obstacles[5:10, 5:10] = True
    scene = Scene.from_masks(target, obstacles)
    gripper = Gripper(finger_length=8, finger_thickness=2, palm_thickness=2, min_opening=0, max_opening=16)
    problem = GraspProblem(scene, gripper, start=(32.0, 14.0, 0.0, 16.0))
    diagnose(problem)
    enumerate_grasps(problem.checker, problem.fields.focus, orientations=2)
    # more grasps than the first local search finds: a retraction and a restart run too
    # (no more: each grasp recorded is Python work, not a kernel to load); no best-grasp
    # phase: its 72 orientations call the kernels enumerate_grasps has loaded above
    planner = make_planner("potential_bfs", problem.si, {"max_grasps": 8, "best_grasp": False})
    problem.ss.setPlanner(planner)
    calls = iter(range(200))
    with quiet_ompl():  # the solve's info lines say nothing about a warm-up
        problem.ss.solve(ob.PlannerTerminationCondition(lambda: next(calls, None) is None))
    q = planner.grasps()[0].q if planner.grasps() else (32.0, 24.0, 0.0, 12.0)
    problem.checker.check(q)
    problem.potential.value(q)
    problem.objective.motionCost(
        problem.state((32.0, 14.0, 0.0, 16.0)), problem.state((30.0, 14.0, 0.1, 14.0))
    )
    if planner.grasps():
        verify_path(problem, planner.path_to(planner.grasps()[0].node))
    keyset_clear(keyset())  # the search's refinement (a fine lattice from the start) clears a key set
    return time.perf_counter() - t0
