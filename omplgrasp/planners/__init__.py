"""Planner registry: the paper's planner and OMPL's geometric planners by name.

``make_planner(name, si, params)`` builds one; ``make_pipeline`` builds what
``planner.name`` runs: the paper's planner, the two-phase pipeline around an
OMPL planner (``rrtconnect``: lattice grasps), or the antipodal two-phase
baseline (``antipodal_rrtconnect``: antipodal grasps sampled on the contour;
:func:`pipeline_names`).  Parameters of OMPL planners
are named as OMPL's ParamSet names them (``range``, ``goal_bias``,
``rewire_factor``, ...) and applied through the planner's typed setters (the
wheel binds no ParamSet).  Each value is checked against its type and range
first (:data:`OMPL_PARAM_RULES`; the setters take NaN, negative ranges and
goal biases past 1 without a word, or throw a C++ exception).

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

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal, cast, overload

from ompl import base as ob
from ompl import geometric as og

from ..antipodal import DEFAULT_SAMPLES
from ..errors import PlanningError
from ..settings.messages import shown_value
from .base import FoundGrasp, GraspPlanner, grasp_planner
from .potential_bfs import PotentialBestFirst
from .two_phase import AntipodalCandidates, LatticeCandidates, TwoPhasePlanner

__all__ = [
    "ANTIPODAL_PREFIX",
    "PLANNERS",
    "PlannerInfo",
    "make_planner",
    "make_pipeline",
    "ompl_planner_names",
    "pipeline_class",
    "pipeline_names",
    "register_planner",
    "split_pipeline_name",
    "check_params",
    "OMPL_PARAM_RULES",
    "AntipodalCandidates",
    "LatticeCandidates",
    "PotentialBestFirst",
    "TwoPhasePlanner",
    "FoundGrasp",
    "GraspPlanner",
    "grasp_planner",
]


@dataclass(frozen=True)
class PlannerInfo:
    """How to run one planner.

    ``objective``: what the two-phase approach optimises with it --
    ``"cpp"`` OMPL's path length, ``"python"`` a Python path-length objective
    (the wheel's informed samplers reject the compound space otherwise),
    ``"none"`` no objective.  ``grasp_planner``: the :class:`GraspPlanner`
    class of a grasp planner (built as ``cls(si, params)``), None for an OMPL
    planner (``og.<cls_name>``, run in the two-phase pipeline).
    """

    cls_name: str
    objective: str = "cpp"
    optimizing: bool = False
    grasp_planner: type[GraspPlanner] | None = None


PLANNERS: dict[str, PlannerInfo] = {
    "potential_bfs": PlannerInfo("PotentialBestFirst", "potential", grasp_planner=PotentialBestFirst),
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

#: ``antipodal_<name>``: the two-phase pipeline around OMPL planner ``<name>`` with
#: antipodal grasps sampled on the target's contour (:class:`AntipodalCandidates`).
ANTIPODAL_PREFIX = "antipodal_"


def register_planner(name: str, cls: type[GraspPlanner]) -> type[GraspPlanner]:
    """Offer a grasp planner under ``name``: ``planner.name``, :func:`make_planner`,
    :func:`omplgrasp.plan` and the benchmark then take it.

    Parameters
    ----------
    name : str
        Its name (lower case, not one of :func:`pipeline_names`).
    cls : type
        A :class:`GraspPlanner` subclass, built as ``cls(si, params)``; its
        ``PARAMETERS`` and ``check_param`` say what ``planner.params`` takes.

    Returns
    -------
    type
        ``cls`` (so that it serves as a decorator's result).

    Raises
    ------
    PlanningError
        When ``cls`` is not a :class:`GraspPlanner` or the name is taken.
    """
    if not (isinstance(cls, type) and issubclass(cls, GraspPlanner)):
        raise PlanningError(f"register_planner: {cls!r} is not a GraspPlanner subclass")
    key = str(name)
    if key != key.lower() or key in pipeline_names() or key.startswith(ANTIPODAL_PREFIX):
        raise PlanningError(f"register_planner: {name!r} is taken or not a lower-case name; choose another")
    PLANNERS[key] = PlannerInfo(cls.__name__, "potential", grasp_planner=cls)
    return cls


def _grasp_class(key: str) -> type[GraspPlanner] | None:
    """The grasp planner class of a :data:`PLANNERS` key, None for an OMPL planner."""
    return PLANNERS[key].grasp_planner


def ompl_planner_names() -> list[str]:
    """The OMPL planners of :data:`PLANNERS` (run in the two-phase pipeline), not the grasp planners."""
    return [n for n in PLANNERS if _grasp_class(n) is None]


def pipeline_names() -> list[str]:
    """Every name that ``planner.name`` and :func:`make_pipeline` take: the
    planners of :data:`PLANNERS` and ``antipodal_<name>`` for each OMPL planner there."""
    return sorted([*PLANNERS, *(ANTIPODAL_PREFIX + n for n in ompl_planner_names())])


def pipeline_class(name: str) -> type[GraspPlanner]:
    """The class of what :func:`make_pipeline` builds for a :func:`pipeline_names`
    name: the grasp planner's, or :class:`TwoPhasePlanner` around an OMPL planner.
    Its capability flags (:class:`GraspPlanner`) say what the run may ask of it."""
    key, _ = split_pipeline_name(name)
    return _grasp_class(key) or TwoPhasePlanner


def split_pipeline_name(name: str) -> tuple[str, bool]:
    """``(key of the planner in PLANNERS, antipodal?)`` of a :func:`pipeline_names` name
    (``antipodal_rrtconnect`` -> ``("rrtconnect", True)``); a :class:`PlanningError`
    naming the valid names for any other."""
    key = str(name).lower()
    inner = key.removeprefix(ANTIPODAL_PREFIX)
    known = key in PLANNERS or (inner != key and inner in PLANNERS and _grasp_class(inner) is None)
    if not known:  # (the names of pipeline_names(), without making the list)
        but = ", ".join(sorted(n for n in PLANNERS if _grasp_class(n) is not None))
        raise PlanningError(
            f"planner.name: {name!r} is not a planner; valid: {', '.join(sorted(PLANNERS))}, "
            f"and {ANTIPODAL_PREFIX}<name> for each of them but {but}"
        )
    if key.startswith(ANTIPODAL_PREFIX):
        return key.removeprefix(ANTIPODAL_PREFIX), True
    return key, False


# Setters that are not parameters (or are unsafe to set by name).
_NOT_PARAMS = {"setName", "setProblemDefinition", "setProjectionEvaluator"}
# OMPL's ParamSet names where they are not the setter's name in snake case.
_OMPL_NAMES = {"setDelayCC": "delay_collision_checking", "setKNearest": "use_k_nearest"}


def _num(x: float) -> str:
    """A bound for a message: whole numbers in full (``1000000``), others as ``%g``."""
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e15 else f"{x:g}"


@dataclass(frozen=True)
class ParamRule:
    """The values an OMPL planner parameter takes: ``kind`` is ``bool``,
    ``int`` or ``float``; numbers lie in ``lo .. hi`` (``lo_open``: ``lo``
    itself excluded) and are finite."""

    kind: type
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False

    def describe(self) -> str:
        if self.kind is bool:
            return "true or false"
        what = "a whole number" if self.kind is int else "a finite number"
        lo = None if self.lo is None else _num(self.lo)
        hi = None if self.hi is None else _num(self.hi)
        if lo is not None and hi is not None:
            return f"{what} in {'(' if self.lo_open else '['}{lo}, {hi}]"
        if lo is not None:
            return f"{what} {'>' if self.lo_open else '>='} {lo}"
        return what

    def check(self, value) -> bool:
        if self.kind is bool:
            return isinstance(value, bool)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return False
        if self.kind is int and not isinstance(value, int):
            return False
        if isinstance(value, float) and not math.isfinite(value):
            return False
        if self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo):
            return False
        return self.hi is None or value <= self.hi


_COUNT = ParamRule(int, 1, 1_000_000)  # samples, batches, attempts: each allocates or loops that often
_FRACTION = ParamRule(float, 0.0, 1.0)
_OPEN_FRACTION = ParamRule(float, 0.0, 1.0, lo_open=True)
_POSITIVE = ParamRule(float, 0.0, None, lo_open=True)
_FACTOR = ParamRule(float, 0.0, 1000.0, lo_open=True)  # neighbour counts and radii scale with it

#: Values of the numeric parameters of the OMPL planners offered (from OMPL's
#: documentation and its own checks); every other parameter is a bool, or
#: takes what its setter's type says (finite; counts >= 0).
OMPL_PARAM_RULES: dict[str, ParamRule] = {
    "range": _POSITIVE,  # the longest motion added at once (0 would be "derive it", not allowed here)
    "goal_bias": _FRACTION,
    "rewire_factor": _FACTOR,
    "radius_multiplier": _FACTOR,
    "free_space_volume": _POSITIVE,
    "border_fraction": _OPEN_FRACTION,
    "failed_expansion_cell_score_factor": _OPEN_FRACTION,
    "min_valid_path_fraction": _FRACTION,
    "prune_threshold": _FRACTION,
    "prune_threshold_fraction": _FRACTION,
    "batch_size": _COUNT,
    "num_samples": _COUNT,
    "num_sampling_attempts": _COUNT,
    "samples_per_batch": _COUNT,
}


def _setter_rule(planner_cls, setter: str) -> ParamRule:
    """The rule of a parameter from its setter's signature (``(self, x: float)``)."""
    doc = (getattr(planner_cls, setter).__doc__ or "").splitlines()
    head = doc[0] if doc else ""
    if ": bool)" in head:
        return ParamRule(bool)
    if ": int)" in head:
        return ParamRule(int, 0, 2**31 - 1)
    return ParamRule(float)


def param_rule(name: str, pname: str) -> ParamRule:
    """The :class:`ParamRule` of parameter ``pname`` of OMPL planner ``name``."""
    if pname in OMPL_PARAM_RULES:
        return OMPL_PARAM_RULES[pname]
    cls = getattr(og, PLANNERS[name].cls_name)
    return _setter_rule(cls, ompl_params(name)[pname])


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
        pipeline = ""
        if key in pipeline_names():
            pipeline = " (an antipodal two-phase pipeline: make_pipeline builds it)"
        raise PlanningError(
            f"planner.name: {name!r} is not a planner{pipeline}; valid: {', '.join(sorted(PLANNERS))}"
        )
    return key


def _check_grasp_param(cls: type[GraspPlanner], pname: str, value) -> str | None:
    """The problem with a value of a grasp planner's parameter, or None
    (``cls.check_param``; the paper's: type and :data:`~.potential_bfs.BOUNDS`)."""
    try:
        cls.check_param(pname, value)
    except PlanningError as exc:
        return str(exc)
    except (TypeError, ValueError, OverflowError):
        return f"planner.params.{pname}: {shown_value(value)} is not a value of this parameter"
    return None


def _names_of(name: str) -> list[str]:
    """The parameter names of the planner ``name`` (one of :data:`PLANNERS`)."""
    cls = _grasp_class(name)
    return list(cls.PARAMETERS) if cls is not None else list(ompl_params(name))


def check_params(name: str, params) -> list[str]:
    """One line per unknown parameter, wrong type or value out of range (empty
    if all is well).  ``params`` must be a mapping of name: value; ``name`` is
    one of :func:`pipeline_names` (``antipodal_<name>`` takes the parameters
    of OMPL planner ``<name>``)."""
    key, _ = split_pipeline_name(name)
    if not isinstance(params, Mapping):
        return [f"planner.params: {shown_value(params)} must be a mapping of parameter: value"]
    problems = []
    cls = _grasp_class(key)
    valid = _names_of(key)
    for pname, value in params.items():
        if pname not in valid:
            shown = pname if isinstance(pname, str) and len(pname) <= 60 else shown_value(pname)
            # a config's parameters of another planner (the planner changed with --set)
            other = next((n for n in PLANNERS if n != key and pname in _names_of(n)), None)
            hint = f" (a parameter of {other}: --set 'planner.params={{}}' drops them)" if other else ""
            problems.append(
                f"planner.params.{shown}: unknown parameter of {key}{hint}; valid: {', '.join(sorted(valid))}"
            )
        elif cls is not None:
            problem = _check_grasp_param(cls, pname, value)
            if problem:
                problems.append(problem)
        else:
            rule = param_rule(key, pname)
            if not isinstance(value, (bool, int, float)):
                problems.append(
                    f"planner.params.{pname}: {shown_value(value)} must be a number or true/false; "
                    f"{pname} takes {rule.describe()}"
                )
            elif not rule.check(value):
                problems.append(f"planner.params.{pname}: {shown_value(value)} must be {rule.describe()}")
    return problems


@overload
def make_planner(
    name: Literal["potential_bfs"], si: ob.SpaceInformation, params: Mapping[str, Any] | None = None
) -> PotentialBestFirst: ...


@overload
def make_planner(
    name: str, si: ob.SpaceInformation, params: Mapping[str, Any] | None = None
) -> ob.Planner: ...


def make_planner(name: str, si: ob.SpaceInformation, params: Mapping[str, Any] | None = None) -> ob.Planner:
    """A planner by registry name, its parameters applied.

    Parameters
    ----------
    name : str
        A key of :data:`PLANNERS` (``potential_bfs``, ``rrtconnect``, ...).
    si : ob.SpaceInformation
        The problem's (:attr:`omplgrasp.GraspProblem.si`).
    params : mapping, optional
        The planner's parameters by name.

    Returns
    -------
    ob.Planner
        A :class:`GraspPlanner` (:class:`PotentialBestFirst` for
        ``potential_bfs``) or an OMPL planner (``og.RRTConnect``, ...).

    Raises
    ------
    PlanningError
        Naming the valid planners or parameters when one is unknown,
        ``params`` is not a mapping, or a value is of the wrong type or out
        of range (:func:`check_params`), or the setter refuses it.
    """
    key = _lookup(name)
    params = {} if params is None else params
    problems = check_params(key, params)
    if problems:
        raise PlanningError(problems[0])
    params = dict(params)
    cls = _grasp_class(key)
    if cls is not None:
        return cls(si, params)
    planner = getattr(og, PLANNERS[key].cls_name)(si)
    setters = ompl_params(key)
    for pname, value in params.items():
        try:
            getattr(planner, setters[pname])(value)
        except TypeError:
            raise PlanningError(
                f"planner.params.{pname}: {shown_value(value)} has the wrong type for "
                f"{PLANNERS[key].cls_name}."
                f"{setters[pname]}"
            ) from None
        except RuntimeError as exc:  # OMPL's own check (an ompl::Exception)
            reason = " ".join(str(exc).split())
            raise PlanningError(
                f"planner.params.{pname}: {shown_value(value)} is refused by OMPL ({reason})"
            ) from None
    if params:
        shown = ",".join(f"{k}={params[k]}" for k in sorted(params))
        planner.setName(f"{planner.getName()}[{shown}]")
    return planner


def make_pipeline(
    name: str,
    si: ob.SpaceInformation,
    params: Mapping[str, Any] | None = None,
    *,
    orientations: int = 36,
    goals: int = 50,
    samples: int = DEFAULT_SAMPLES,
    seed: int | None = None,
) -> GraspPlanner:
    """The planner that ``plan`` runs for ``planner.name``: always a :class:`GraspPlanner`.

    Parameters
    ----------
    name : str
        One of :func:`pipeline_names`: ``potential_bfs`` (the paper's planner
        itself), an OMPL planner (the two-phase pipeline,
        :class:`TwoPhasePlanner`, on lattice grasps) or ``antipodal_<name>``
        (the two-phase pipeline on antipodal grasps).
    si : ob.SpaceInformation
    params : dict, optional
        The planner's parameters (of the OMPL planner, for the pipelines).
    orientations : int
        Orientations of the grasp lattice (lattice pipelines).
    goals : int
        Pre-grasps given to the OMPL planner as goal states (pipelines).
    samples : int
        First contacts drawn on the contour (antipodal pipelines).
    seed : int, optional
        Seed of the antipodal sampling (``planner.seed``); None draws one from
        OMPL's generator at each solve.
    """
    key, antipodal = split_pipeline_name(name)
    if _grasp_class(key) is not None:
        return cast(GraspPlanner, make_planner(key, si, params))  # an instance of that class
    make_planner(key, si, params)  # check the parameters before anything is built
    params = dict(params or {})
    candidates: AntipodalCandidates | LatticeCandidates
    if antipodal:
        candidates = AntipodalCandidates(int(samples), None if seed is None else int(seed))
    else:
        candidates = LatticeCandidates(int(orientations))
    return TwoPhasePlanner(
        si,
        lambda si_: make_planner(key, si_, params),
        objective=PLANNERS[key].objective,
        goals=goals,
        candidates=candidates,
    )
