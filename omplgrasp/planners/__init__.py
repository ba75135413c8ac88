"""Planner registry: the paper's planner and OMPL's geometric planners by name.

``make_planner(name, si, params)`` builds one.  Parameters of OMPL planners
are named as OMPL's ParamSet names them (``range``, ``goal_bias``,
``rewire_factor``, ...) and applied through the planner's typed setters (the
wheel binds no ParamSet).

Planners of the wheel that are not offered, and why (all on this package's
SE(2) x R space, measured with the ``ompl`` 2.0.1 wheel):

* ``AORRTC``: its destructor segfaults when it is destroyed before ``setup()``
  has run (a planner dropped after a bad parameter takes the process down).
* ``PRM``, ``PRMstar``: deadlock with a Python validity checker.  PRM checks
  for a solution in a second thread that holds the roadmap's mutex while it
  waits for Python's lock, and ``solve`` holds Python's lock while it waits
  for the mutex (seen with ``py-spy dump --native``: ``PRM::addMilestone``
  against ``PRM::checkForSolution``).  The checker here is Python, so PRM
  would hang whenever the two threads meet.
* ``LazyPRM``, ``SPARS``, ``EST``, ``SBL``, ``STRIDE``, ``TRRT``, ``SST`` and
  the others of OMPL's C++ library are not in the wheel.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ompl import geometric as og

from ..errors import PlanningError
from .potential_bfs import PARAMETERS as BFS_PARAMETERS
from .potential_bfs import FoundGrasp, PotentialBestFirst
from .two_phase import TwoPhasePlanner

__all__ = [
    "PLANNERS",
    "PlannerInfo",
    "make_planner",
    "make_pipeline",
    "check_params",
    "PotentialBestFirst",
    "TwoPhasePlanner",
    "FoundGrasp",
]


@dataclass(frozen=True)
class PlannerInfo:
    """How to run one planner.

    ``objective``: what the two-phase approach optimises with it --
    ``"cpp"`` OMPL's path length, ``"python"`` a Python path-length objective
    (the wheel's informed samplers reject the compound space otherwise),
    ``"none"`` no objective.
    """

    cls_name: str
    objective: str = "cpp"
    optimizing: bool = False


PLANNERS: dict[str, PlannerInfo] = {
    "potential_bfs": PlannerInfo("PotentialBestFirst", "potential"),
    "rrt": PlannerInfo("RRT"),
    "rrtconnect": PlannerInfo("RRTConnect"),
    "rrtstar": PlannerInfo("RRTstar", optimizing=True),
    "informedrrtstar": PlannerInfo("InformedRRTstar", "python", optimizing=True),
    "sorrtstar": PlannerInfo("SORRTstar", "python", optimizing=True),
    "bitstar": PlannerInfo("BITstar", "python", optimizing=True),
    "fmt": PlannerInfo("FMT", optimizing=True),
    "bfmt": PlannerInfo("BFMT", optimizing=True),
    "kpiece1": PlannerInfo("KPIECE1"),
    "bkpiece1": PlannerInfo("BKPIECE1"),
    "lbkpiece1": PlannerInfo("LBKPIECE1"),
}

# Setters that are not parameters (or are unsafe to set by name).
_NOT_PARAMS = {"setName", "setProblemDefinition", "setProjectionEvaluator"}
# OMPL's ParamSet names where they are not the setter's name in snake case.
_OMPL_NAMES = {"setDelayCC": "delay_collision_checking", "setKNearest": "use_k_nearest"}


def _snake(setter: str) -> str:
    """``setGoalBias`` -> ``goal_bias``, ``setCacheCC`` -> ``cache_cc`` (acronyms kept whole)."""
    if setter in _OMPL_NAMES:
        return _OMPL_NAMES[setter]
    return re.sub(r"(?<=[a-z0-9])(?=[A-Z])|(?<=[A-Z])(?=[A-Z][a-z])", "_", setter[3:]).lower()


def ompl_params(name: str) -> dict[str, str]:
    """``{param_name: setter}`` of an OMPL planner, from its typed setters."""
    cls = getattr(og, PLANNERS[name].cls_name)
    return {
        _snake(a): a
        for a in dir(cls)
        if re.match(r"set[A-Z]", a) and a not in _NOT_PARAMS and callable(getattr(cls, a))
    }


def _lookup(name: str) -> str:
    key = str(name).lower()
    if key not in PLANNERS:
        raise PlanningError(f"planner.name: {name!r} is not a planner; valid: {', '.join(sorted(PLANNERS))}")
    return key


def check_params(name: str, params: dict) -> list[str]:
    """One line per unknown parameter or wrong type (empty if all is well)."""
    key = _lookup(name)
    problems = []
    valid = list(BFS_PARAMETERS) if key == "potential_bfs" else list(ompl_params(key))
    for pname, value in params.items():
        if pname not in valid:
            problems.append(
                f"planner.params.{pname}: unknown parameter of {key}; valid: {', '.join(sorted(valid))}"
            )
        elif key == "potential_bfs":
            try:
                PotentialBestFirst.check_param(pname, value)
            except PlanningError as exc:
                problems.append(str(exc))
        elif isinstance(value, (dict, list)) or value is None:
            problems.append(f"planner.params.{pname}: {value!r} must be a number or true/false")
    return problems


def make_planner(name: str, si, params: dict | None = None):
    """A planner by registry name, its parameters applied.

    Raises :class:`~omplgrasp.errors.PlanningError` naming the valid planners
    or parameters when one is unknown, or a value the setter refuses.
    """
    key = _lookup(name)
    params = dict(params or {})
    problems = check_params(key, params)
    if problems:
        raise PlanningError(problems[0])
    if key == "potential_bfs":
        return PotentialBestFirst(si, params)
    planner = getattr(og, PLANNERS[key].cls_name)(si)
    setters = ompl_params(key)
    for pname, value in params.items():
        try:
            getattr(planner, setters[pname])(value)
        except TypeError:
            raise PlanningError(
                f"planner.params.{pname}: {value!r} has the wrong type for {PLANNERS[key].cls_name}."
                f"{setters[pname]}"
            ) from None
    if params:
        shown = ",".join(f"{k}={params[k]}" for k in sorted(params))
        planner.setName(f"{planner.getName()}[{shown}]")
    return planner


def make_pipeline(name: str, si, params: dict | None = None, *, orientations: int = 36, goals: int = 50):
    """The planner that ``plan`` runs for ``planner.name``: the paper's planner
    itself, or the two-phase pipeline (:class:`TwoPhasePlanner`) around an OMPL planner."""
    key = _lookup(name)
    if key == "potential_bfs":
        return make_planner(key, si, params)
    make_planner(key, si, params)  # check the parameters before anything is built
    return TwoPhasePlanner(
        si,
        lambda si_: make_planner(key, si_, params),
        objective=PLANNERS[key].objective,
        orientations=orientations,
        goals=goals,
    )
