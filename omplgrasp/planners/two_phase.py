"""The classical two-phase grasp pipeline as one OMPL planner (the baseline).

First choose grasps, then plan the motion: generate stable grasps, give the
open pre-grasps of the best ``goals`` of them to an OMPL planner as goal
states, plan the approach until its first solution, then close the fingers.
The result is the grasp reached, with the path ``start -> pre-grasp -> grasp``.

The grasps come from a candidate generator: every stable grasp on a lattice
(:class:`LatticeCandidates`, :func:`omplgrasp.candidates.enumerate_lattice`,
the default) or antipodal contact pairs sampled on the target's contour
(:class:`AntipodalCandidates`, :func:`omplgrasp.antipodal.sample_antipodal`).

Wrapping the pipeline in an ``ob.Planner`` lets ``ompl.tools.Benchmark`` time
it end to end beside the paper's one-phase planner.

The generator asks the termination condition between its batches (a
``TIMEOUT`` then says how much it covered).  ``INFEASIBLE`` means what OMPL's
planners mean by it, that the planner has nothing left to try: its lattice,
or its samples, hold no stable grasp.  That proves nothing about the grasps
between the lattice's poses or the samples; :meth:`TwoPhasePlanner.reason`
says what was searched (:func:`omplgrasp.plan.plan` reports it as
``exhausted``, never ``infeasible``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from ..antipodal import DEFAULT_SAMPLES, Sampling, sample_antipodal
from ..candidates import Candidate, Enumeration, enumerate_lattice
from ..model import model_of
from ..ompl.goal import PathLengthObjective, pregrasp_goal, reached_pregrasp
from ..ompl.space import GraspSpace
from .base import FoundGrasp, GraspPlanner

__all__ = ["AntipodalCandidates", "LatticeCandidates", "TwoPhasePlanner"]


@dataclass(frozen=True)
class LatticeCandidates:
    """Every stable grasp on a lattice of ``orientations`` orientations
    (:func:`omplgrasp.candidates.enumerate_lattice`): the classical generator."""

    orientations: int = 36
    #: the pipeline's name in logs: ``TwoPhase[RRTConnect]``
    label: ClassVar[str] = "TwoPhase"
    #: what runs, for the reasons
    activity: ClassVar[str] = "grasp enumeration"
    #: whether its candidates are drawn at random (no lattice)
    sampled: ClassVar[bool] = False

    def __call__(self, checker, focus: np.ndarray, stop: Callable[[], bool]) -> Enumeration:
        return enumerate_lattice(checker, focus, orientations=self.orientations, stop=stop)

    def exhausted(self, found: Enumeration) -> str:
        """The reason when ``found`` holds no grasp."""
        return (
            f"no stable grasp on the enumeration lattice ({found.describe()}); "
            "this does not prove that none exists"
        )


@dataclass(frozen=True)
class AntipodalCandidates:
    """Stable grasps from ``samples`` antipodal contact pairs sampled on the
    target's contour (:func:`omplgrasp.antipodal.sample_antipodal`).

    ``seed`` seeds the sampling; None draws a seed from OMPL's generator at
    each solve (``ompl.util.RNG.setSeed`` then decides, as for OMPL's planners).
    """

    samples: int = DEFAULT_SAMPLES
    seed: int | None = None
    label: ClassVar[str] = "Antipodal"
    activity: ClassVar[str] = "antipodal grasp sampling"
    sampled: ClassVar[bool] = True

    def __call__(self, checker, focus: np.ndarray, stop: Callable[[], bool]) -> Sampling:
        seed = self.seed if self.seed is not None else ou.RNG().uniformInt(0, 2**31 - 1)
        return sample_antipodal(checker, focus, samples=self.samples, seed=seed, stop=stop)

    def exhausted(self, found: Sampling) -> str:
        """The reason when ``found`` holds no grasp."""
        return (
            f"no stable grasp from the antipodal samples ({found.describe()}); "
            "this does not prove that none exists"
        )


class TwoPhasePlanner(GraspPlanner):
    """Grasp candidates, then an OMPL planner to the pre-grasps, then closing.

    Parameters
    ----------
    si : ob.SpaceInformation
        Of a problem of :func:`omplgrasp.build_problem` (its model:
        :func:`omplgrasp.model.model_of`).
    make_inner : callable
        ``make_inner(si) -> ob.Planner``: the approach planner.
    objective : {"cpp", "python", "none"}
        What the approach optimises (see :class:`omplgrasp.planners.PlannerInfo`).
    orientations, goals : int
        Enumeration lattice orientations (of the default generator);
        pre-grasps handed over as goals.
    candidates : LatticeCandidates or AntipodalCandidates, optional
        The candidate generator: ``candidates(checker, focus, stop)`` returns
        the ranked stable grasps (``.candidates``), whether it ran to its end
        (``.complete``), ``.poses`` and ``.describe()``; default
        ``LatticeCandidates(orientations)``.  Its ``label`` names the
        pipeline: ``TwoPhase[RRTConnect]``, ``Antipodal[RRTConnect]``.
    """

    two_phase = True

    def __init__(
        self,
        si,
        make_inner,
        *,
        objective: str = "cpp",
        orientations: int = 36,
        goals: int = 50,
        candidates: LatticeCandidates | AntipodalCandidates | None = None,
    ):
        super().__init__(si, "TwoPhase")
        self._si = si
        self._make_inner = make_inner
        self._objective_kind = objective
        self._generator = candidates if candidates is not None else LatticeCandidates(int(orientations))
        self._goals = int(goals)
        self.setName(f"{self._generator.label}[{make_inner(si).getName()}]")
        self._keep = None
        self.clear()

    @property
    def generator(self) -> LatticeCandidates | AntipodalCandidates:
        """The candidate generator."""
        return self._generator

    @property
    def exhausted_code(self) -> str:
        """The reason code of ``INFEASIBLE``: the samples or the lattice held no grasp."""
        return "samples_exhausted" if self._generator.sampled else "lattice_exhausted"

    def clear(self):
        super().clear()
        self._found: list[FoundGrasp] = []
        self._candidates: list[Candidate] = []
        self._path: np.ndarray | None = None
        self._reason: str | None = None
        self._stats = {
            "candidates": 0,
            "poses": 0,
            "orientations_searched": 0,
            "enumeration_s": 0.0,
            "first_grasp_s": None,
            "solve_s": 0.0,
            "validity_checks": 0,
            "grasps_found": 0,
            "expansions": 0,
            "local_minima": 0,
            "retractions": 0,
        }

    def grasps(self) -> list[FoundGrasp]:
        """The grasp the approach reached in the last solve (none or one)."""
        return list(self._found)

    def stats(self) -> dict:
        """Counters of the last solve: candidates, poses, enumeration_s, validity_checks, ..."""
        return dict(self._stats)

    def candidates(self) -> list[Candidate]:
        """The ranked stable grasps the generator gave in the last solve."""
        return list(self._candidates)

    def reason(self) -> str | None:
        """Why the last solve found no grasp, and what it searched (None after a grasp)."""
        return self._reason

    def path(self) -> np.ndarray | None:
        """The path ``start -> pre-grasp -> grasp`` of the last solve."""
        return None if self._path is None else self._path.copy()

    def solve(self, ptc):
        t0 = time.perf_counter()
        self._reason = None
        model = model_of(self._si)
        checker = self._si.getStateValidityChecker()  # counts the approach's checks
        potential, collider = model.potential, model.collider
        pis = self.getPlannerInputStates()
        pis.restart()
        start = pis.nextStart()
        if start is None:
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
        gs = GraspSpace
        grasp_checker = model.checker  # the problem's one stability test (min_overlap, friction)
        checks0 = checker.checks
        gen = self._generator
        enum = gen(grasp_checker, potential.focus, ptc)
        candidates = self._candidates = enum.candidates
        self._stats["enumeration_s"] = time.perf_counter() - t0
        self._stats["candidates"] = len(candidates)
        self._stats["poses"] = enum.poses
        if isinstance(enum, Enumeration):
            self._stats["orientations_searched"] = enum.covered
        else:
            self._stats["pairs"] = len(enum.pairs)
        if not enum.complete:
            self._stats["solve_s"] = time.perf_counter() - t0
            self._reason = (
                f"no stable grasp within the time limit: it came during the {gen.activity} "
                f"({enum.describe()}; {len(candidates)} stable grasps so far)"
            )
            return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)
        if not candidates:
            self._stats["solve_s"] = time.perf_counter() - t0
            self._reason = gen.exhausted(enum)
            return ob.PlannerStatus(ob.PlannerStatus.INFEASIBLE)
        inner = self._make_inner(self._si)
        # BFMT* in the wheel crashes (segfault) on a goal of several states: it gets the best one
        most = 1 if isinstance(inner, og.BFMT) else self._goals
        chosen: list[Candidate] = []
        seen = set()
        for c in candidates:
            key = tuple(np.round(c.pregrasp, 3))
            if key not in seen:
                seen.add(key)
                chosen.append(c)
            if len(chosen) >= most:
                break
        # The approach runs in a SimpleSetup of its own: its solve() lets go of
        # Python's lock, which PRM's roadmap thread needs to call the Python
        # validity checker (a planner's own solve() called from Python deadlocks).
        inner_ss = og.SimpleSetup(self._si)
        inner_ss.setStartState(start)
        inner_ss.setGoal(pregrasp_goal(self._si, gs, [c.pregrasp for c in chosen]))
        objective = None
        if self._objective_kind == "python":
            objective = PathLengthObjective(self._si)
        elif self._objective_kind == "cpp":
            objective = ob.PathLengthOptimizationObjective(self._si)
        if objective is not None:
            objective.setCostThreshold(ob.Cost(math.inf))  # the first solution satisfies
            inner_ss.setOptimizationObjective(objective)
        inner_ss.setPlanner(inner)
        inner_pdef = inner_ss.getProblemDefinition()
        stop = ob.plannerOrTerminationCondition(ptc, ob.exactSolnPlannerTerminationCondition(inner_pdef))
        inner_ss.solve(stop)
        self._keep = (inner_ss, inner, objective)
        self._stats["validity_checks"] = checker.checks - checks0
        if not inner_pdef.hasExactSolution():
            self._stats["solve_s"] = time.perf_counter() - t0
            self._reason = (
                "the approach planner reached no pre-grasp within the time limit "
                f"({len(candidates)} stable grasps from the {gen.activity}, {enum.describe()}; "
                f"the pre-grasps of {len(chosen)} of them given as goals)"
            )
            return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)
        approach = gs.path_to_array(inner_pdef.getSolutionPath())
        cand = chosen[reached_pregrasp([c.pregrasp for c in chosen], approach[-1])]
        path = np.vstack([approach[:-1], [cand.pregrasp], [cand.q]])
        if collider.path_free(path[-2:]) >= 0:
            self._stats["solve_s"] = time.perf_counter() - t0
            self._reason = "the approach reached a pre-grasp whose closing motion to its grasp collides"
            return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)
        elapsed = time.perf_counter() - t0
        self._stats["first_grasp_s"] = elapsed
        self._stats["solve_s"] = elapsed
        self._stats["grasps_found"] = 1
        self._found = [FoundGrasp(cand.grasp, -1, potential.value(cand.q), cand.focus_distance, elapsed)]
        self._path = path
        solution = gs.array_to_path(self._si, path)
        self.getProblemDefinition().addSolutionPath(solution, False, 0.0, self.getName())
        return ob.PlannerStatus(ob.PlannerStatus.EXACT_SOLUTION)
