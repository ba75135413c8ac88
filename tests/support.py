"""Helpers shared by the tests: two grippers, writing a config, the states
OMPL checks along a path, states every half cell of footprint travel along
it, and an FCL collider independent of the grid that allows for its one-cell
rounding."""

from __future__ import annotations

import copy
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import shapely
import shapely.affinity
import yaml
from ompl import base as ob

from omplgrasp.config import parse_config
from omplgrasp.motion import sweep_bound
from omplgrasp.ompl.space import interpolate, segment_lengths
from omplgrasp.ompl.validity import FclCollider, mask_polygons
from omplgrasp.planners import make_planner
from omplgrasp.problem import GraspProblem, build_problem

#: The default gripper (cells), and a smaller one for small scenes.  Copy before changing.
GRIPPER = {
    "finger_length": 30,
    "finger_thickness": 6,
    "palm_thickness": 8,
    "min_opening": 0,
    "max_opening": 60,
}
SMALL_GRIPPER = {
    "finger_length": 20,
    "finger_thickness": 4,
    "palm_thickness": 4,
    "min_opening": 0,
    "max_opening": 40,
}

#: A small valid config: a 20-cell box on a 120 x 120 grid, the small gripper.
BOX_CONFIG = {
    "scene": {"polygons": {"shape": [120, 120], "target": [[50, 50], [70, 50], [70, 70], [50, 70]]}},
    "gripper": SMALL_GRIPPER,
    "start": [60, 20, 0.0, 40],
    "planner": {"name": "potential_bfs", "time_limit": 2.0, "seed": 1},
}


def write_box_config(
    tmp_path: Path, changes: dict | None = None, name: str = "c.yaml", prefix: str = ""
) -> Path:
    """:data:`BOX_CONFIG` with ``changes`` merged one level deep (None removes a
    key), written as YAML after ``prefix`` (text put before it as it is)."""
    raw = copy.deepcopy(BOX_CONFIG)
    for key, value in (changes or {}).items():
        if value is None:
            raw.pop(key)
        elif isinstance(value, dict) and isinstance(raw.get(key), dict):
            raw[key] = {**raw[key], **value}
        else:
            raw[key] = value
    path = tmp_path / name
    path.write_text(prefix + yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path


def run_cli(*args: str, cwd: Path, **kwargs) -> subprocess.CompletedProcess:
    """``python -m omplgrasp ARGS`` in a fresh process, its output captured as text."""
    return subprocess.run(
        [sys.executable, "-m", "omplgrasp", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
        **kwargs,
    )


class Budget:
    """A termination function that says stop from its ``n + 1``-th call on: a budget
    of counted work (the planners ask it once per iteration or batch), the same on
    every machine where a time limit is not.  ``calls`` counts the calls,
    ``spent`` says whether it said stop."""

    def __init__(self, n: int):
        self.n = n
        self.calls = 0

    def __call__(self) -> bool:
        self.calls += 1
        return self.calls > self.n

    @property
    def spent(self) -> bool:
        return self.calls > self.n


def assert_one_line(err: str, key: str, words=()) -> str:
    """The one error line of ``err`` (after ``omplgrasp: error: ``): it starts with ``key``
    and holds every one of ``words``; no traceback."""
    lines = err.splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    msg = lines[0].removeprefix("omplgrasp: error: ")
    assert msg.startswith(key), msg
    for word in words:
        assert word in msg, msg
    return msg


def write_yaml(path: Path, raw) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path


def checked_states(problem: GraspProblem, path: np.ndarray) -> np.ndarray:
    """The path's states and those OMPL checks along each motion (its resolution)."""
    seg = segment_lengths(problem.si)
    out = [path[:1]]
    for q1, q2 in zip(path[:-1], path[1:]):
        n = max(
            1,
            math.ceil(math.hypot(q2[0] - q1[0], q2[1] - q1[1]) / seg[0]),
            math.ceil(abs(math.remainder(q2[2] - q1[2], 2 * math.pi)) / seg[1]),
            math.ceil(abs(q2[3] - q1[3]) / seg[2]),
        )
        out.append(interpolate(q1, q2, n)[1:])
    return np.concatenate(out)


def dense_states(problem: GraspProblem, path: np.ndarray, step: float = 0.5) -> np.ndarray:
    """The path's states and, along each motion, states at which no footprint
    point has moved more than ``step`` cells since the one before."""
    path = np.asarray(path, float)
    out = [path[:1]]
    for q1, q2 in zip(path[:-1], path[1:]):
        travel = sweep_bound(q1, q2, problem.gripper.radius)
        out.append(interpolate(q1, q2, max(1, math.ceil(travel / step)))[1:])
    return np.concatenate(out)


def dense_collisions(problem: GraspProblem, path: np.ndarray, step: float = 0.5) -> np.ndarray:
    """The states of :func:`dense_states` whose footprint is not free on the grid."""
    qs = dense_states(problem, path, step)
    return qs[problem.collider.codes(qs, early=True) != 0]


def fcl_with_band(problem: GraspProblem) -> FclCollider:
    """FCL against the scene's polygons shrunk by one cell, on a grid one cell wider
    all round: the grid and the polygons through the boundary cells' centres may
    differ by up to a cell (see test_ompl_plugin), this allows exactly that."""
    scene = problem.scene
    h, w = scene.shape
    polys = []
    for p in mask_polygons(scene.target) + mask_polygons(scene.obstacles):
        inner = p.buffer(-1.0)
        polys += [q for q in getattr(inner, "geoms", [inner]) if not q.is_empty]
    polys = [shapely.affinity.translate(p, 1.0, 1.0) for p in polys]
    return FclCollider((h + 2, w + 2), problem.gripper, polys)


def fcl_collisions(problem, path: np.ndarray, step: float = 0.25) -> list:
    """The states every ``step`` cells of footprint travel along ``path``
    (:func:`dense_states`) that FCL finds in collision or off the grid
    (:func:`fcl_with_band`, independent of the grid); ``problem`` needs only
    ``scene`` and ``gripper``."""
    fcl = fcl_with_band(problem)
    return [
        tuple(q)
        for q in dense_states(problem, path, step)
        if not fcl.is_free((q[0] + 1.0, q[1] + 1.0, q[2], q[3]))
    ]


def counted(n: int):
    """A termination condition that says stop at its ``n + 1``-th question (no clock)."""
    calls = iter(range(n))
    return ob.PlannerTerminationCondition(lambda: next(calls, None) is None)


def solve_counted(raw: dict, params: dict, budget: int):
    """``(problem, planner, status)``: ``potential_bfs`` with ``params`` on the config
    ``raw``, solved within :func:`counted` ``(budget)``."""
    problem = build_problem(parse_config(copy.deepcopy(raw)))
    planner = make_planner("potential_bfs", problem.si, params)
    problem.ss.setPlanner(planner)
    status = problem.ss.solve(counted(budget))
    return problem, planner, status
