"""``plan(cfg)``: the whole job, from a config to a checked :class:`PlanResult`.

With ``potential_bfs`` the paper's one-phase planner searches the motion and
finds the grasps on the way.  With an OMPL planner the classical two-phase
pipeline runs as the baseline: enumerate stable grasps, plan the approach to
their pre-grasps with that planner, then the closing motion.  Either way every
grasp is re-checked and every motion of the path re-verified before it is
reported.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from ompl import base as ob
from ompl import util as ou

from . import __version__
from .candidates import focus_distance
from .config import Config
from .feasibility import diagnose
from .grasp import GraspCheck
from .planners import PotentialBestFirst, TwoPhasePlanner, make_pipeline
from .problem import GraspProblem, build_problem

__all__ = ["Grasp", "PlanResult", "plan", "run_problem"]

SCHEMA = "omplgrasp.result/1"


@dataclass(frozen=True)
class Grasp:
    """A re-checked stable grasp, in cells and radians (image frame)."""

    q: tuple[float, float, float, float]
    overlap: float
    potential: float
    focus_distance: float
    fingers: tuple
    palm: tuple
    contacts: tuple
    stable: bool = True

    def to_dict(self) -> dict:
        return {
            "q": [float(v) for v in self.q],
            "stable": self.stable,
            "overlap": float(self.overlap),
            "potential": float(self.potential),
            "focus_distance": _finite(self.focus_distance),
            "fingers": [[[float(a), float(b)] for a, b in f] for f in self.fingers],
            "palm": [[float(a), float(b)] for a, b in self.palm],
            "contacts": [[[float(a), float(b)] for a, b in seg] for seg in self.contacts],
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
    #: explored configurations (N, 4) of the search, for pictures (not in the JSON)
    tree: np.ndarray | None = field(default=None, repr=False)

    @property
    def solved(self) -> bool:
        return self.status == "exact_solution" and bool(self.grasps)

    def to_dict(self) -> dict:
        out = {
            "schema": SCHEMA,
            "status": self.status,
            "planner": self.planner,
            "scene": self.scene,
            "gripper": self.gripper,
            "start": None if self.start is None else [float(v) for v in self.start],
            "grasps": [g.to_dict() for g in self.grasps],
            "path": [[float(v) for v in q] for q in self.path],
            "stats": {k: (_finite(v) if isinstance(v, float) else v) for k, v in self.stats.items()},
            "version": __version__,
        }
        if self.reason:
            out["reason"] = self.reason
        return out

    def to_json(self, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent)


def plan(cfg: Config, *, progress: Callable[[str], None] | None = None) -> PlanResult:
    """Plan a grasp for a config (see :mod:`omplgrasp.config`).

    The clock of ``planner.time_limit`` starts after the compiled kernels are
    loaded (:func:`omplgrasp.warmup.warmup`, once per process) and includes
    the fields, the grasp enumeration of the two-phase pipeline and the search.
    """
    from .warmup import warmup

    level = ou.getLogLevel()
    # OMPL's info lines and its expected warning that a stable-grasp goal
    # cannot be sampled say nothing to a user of this function.
    ou.setLogLevel(ou.LOG_ERROR)
    try:
        warm = warmup()
        t0 = time.perf_counter()
        problem = build_problem(cfg)
        result = run_problem(problem, cfg, t0=t0, progress=progress)
    finally:
        ou.setLogLevel(level)
    result.stats["warmup_s"] = warm
    return result


def run_problem(
    problem: GraspProblem,
    cfg: Config,
    *,
    t0: float | None = None,
    progress: Callable[[str], None] | None = None,
    termination: Callable[[], bool] | ob.PlannerTerminationCondition | None = None,
) -> PlanResult:
    """Run the configured planner on a built problem; re-check what it found.

    ``termination`` (a function that says when to stop, or an OMPL
    termination condition) replaces the default, ``planner.time_limit``
    seconds from ``t0``: a count of calls, for example, makes the search the
    same on every machine.
    """
    t0 = time.perf_counter() if t0 is None else t0
    say = progress or (lambda _msg: None)
    res = PlanResult(
        status="timeout",
        planner=cfg.planner.name,
        scene=problem.scene.summary(),
        gripper=problem.gripper.as_dict(),
        start=problem.start,
    )
    res.stats = {"time_s": 0.0, "fields_s": problem.fields.time_s, "first_grasp_s": None}
    reason = diagnose(problem)
    if reason is not None:
        res.status, res.reason = "infeasible", reason
        res.stats["time_s"] = time.perf_counter() - t0
        say(f"infeasible: {reason}")
        return res
    params = dict(cfg.planner.params)
    if cfg.planner.name == "potential_bfs":
        params.setdefault("seed", cfg.planner.seed)
    planner = make_pipeline(
        cfg.planner.name, problem.si, params, orientations=cfg.planner.orientations, goals=cfg.planner.goals
    )
    problem.ss.setPlanner(planner)
    problem.ss.getProblemDefinition().clearSolutionPaths()  # a problem may be run more than once
    res.planner = planner.getName()
    say(f"planning with {res.planner} for up to {cfg.planner.time_limit:g} s")
    if termination is None:
        ptc = ob.timedPlannerTerminationCondition(_remaining(cfg, t0))
    elif isinstance(termination, ob.PlannerTerminationCondition):
        ptc = termination
    else:
        ptc = ob.PlannerTerminationCondition(termination)
    status = problem.ss.solve(ptc)
    st = planner.stats()
    for key in (
        "expansions",
        "validity_checks",
        "local_minima",
        "retractions",
        "evaluations",
        "contacts",
        "unstable_contacts",
        "candidates",
    ):
        if key in st:
            res.stats[key] = st[key]
    if isinstance(planner, PotentialBestFirst):
        res.tree = planner.search_tree()[0]
    _collect(problem, planner, status, res)
    res.stats["time_s"] = time.perf_counter() - t0
    if res.grasps:
        say(f"{len(res.grasps)} stable grasp(s); best focus distance {res.grasps[0].focus_distance:g} cells")
    return res


def _collect(problem: GraspProblem, planner, status, res: PlanResult) -> None:
    """Re-check the planner's grasps and its path; fill the result."""
    grasps, found = [], []
    for g in planner.grasps():
        check = problem.checker.check(g.q)
        if check.stable and problem.collider.is_free(g.q):
            grasps.append(_grasp(problem, check))
            found.append(g)
    if not grasps:
        kind = status.getStatus()
        if kind == ob.PlannerStatus.INFEASIBLE:
            res.status = "infeasible"
            res.reason = (
                "no stable grasp of the target exists for this gripper (the lattice enumeration found none)"
                if isinstance(planner, TwoPhasePlanner)
                else "the search exhausted the reachable configurations without a stable grasp"
            )
        else:
            res.status = "timeout"
            res.reason = (
                "the approach planner reached no pre-grasp within the time limit"
                if isinstance(planner, TwoPhasePlanner)
                else "no stable grasp within the time limit"
            )
        return
    path = problem.grasp_space.path_to_array(problem.ss.getSolutionPath())
    if not same_q(path[-1], grasps[0].q) or verify_path(problem, path) >= 0:
        path = planner.path_to(found[0].node) if isinstance(planner, PotentialBestFirst) else path
        if not same_q(path[-1], grasps[0].q) or verify_path(problem, path) >= 0:
            res.status, res.reason = "timeout", "no verified path to the grasp"
            return
    res.status = "exact_solution"
    res.grasps = grasps
    res.path = path
    res.stats["first_grasp_s"] = res.stats["fields_s"] + min(g.time_s for g in found)


def _remaining(cfg: Config, t0: float) -> float:
    return max(0.0, cfg.planner.time_limit - (time.perf_counter() - t0))


def _grasp(problem: GraspProblem, check: GraspCheck) -> Grasp:
    f1, f2, palm = problem.gripper.polygons(check.q)
    return Grasp(
        q=check.q,
        overlap=check.overlap,
        potential=problem.potential.value(check.q),
        focus_distance=focus_distance(problem.fields.focus, check.q),
        fingers=(tuple(map(tuple, f1)), tuple(map(tuple, f2))),
        palm=tuple(map(tuple, palm)),
        contacts=check.contacts,
    )


def same_q(a, b, tol: float = 1e-6) -> bool:
    """Two configurations are equal (angles compared modulo 2 pi)."""
    d = np.asarray(a, float) - np.asarray(b, float)
    d[2] = math.remainder(d[2], 2 * math.pi)
    return bool(np.all(np.abs(d) <= tol))


def verify_path(problem: GraspProblem, path: np.ndarray) -> int:
    """Index of the first invalid motion of ``path``, or -1 (see :func:`omplgrasp.motion.verify_path`)."""
    from .motion import verify_path as verify

    return verify(problem, path)
