"""``plan(cfg)``: the whole job, from a config to a checked :class:`PlanResult`.

With ``potential_bfs`` the paper's one-phase planner searches the motion and
finds the grasps on the way.  With an OMPL planner the classical two-phase
pipeline runs as the baseline: enumerate stable grasps on a lattice (or, with
``antipodal_<planner>``, close them from antipodal contact pairs sampled on the
contour), plan the approach to their pre-grasps with that planner, then the
closing motion.  Either way every
grasp is re-checked and every motion of the path re-verified before it is
reported.

Without a grasp, ``status`` says how far the result can be trusted:
``infeasible`` only with a proof (the up-front reachability test of
:mod:`omplgrasp.feasibility`); ``exhausted`` when a planner, or the up-front
"too wide" test, searched all of its finite lattice (or samples) without a
stable grasp (more time would not help, a finer lattice might: not a proof); ``timeout``
when the termination condition came first.  ``reason`` names the test or
says what was searched.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable, Iterator, Mapping
from typing import Any

import numpy as np
from ompl import base as ob

from .angles import wrap
from .approach import Approach, pre_grasp, steady_opening, through_pre_grasp
from .candidates import focus_distance
from .config import MAX_TIME_LIMIT, Config, config_mapping, load_config, parse_config, read_yaml
from .errors import ConfigError, PlanningError
from .feasibility import ORIENTATIONS, diagnose
from .frames import RobotFrame
from .grasp import GraspCheck
from .ompl.log import quiet_ompl
from .ompl.space import motion_distances
from .ompl.validity import verify_path
from .planners import FoundGrasp, GraspPlanner, grasp_planner, make_pipeline, pipeline_class
from .problem import GraspProblem, build_problem
from .quality import Quality, QualityModel
from .result import DIAGNOSIS_CODES, Grasp, PlanResult, Reason, Status
from .warmup import guided_config, warmup

__all__ = [
    "Grasp",
    "PlanResult",
    "Reason",
    "Status",
    "configured_planner",
    "plan",
    "run_problem",
    "verify_path",
]

log = logging.getLogger(__name__)


def plan(
    cfg: Config | Mapping | str | os.PathLike | None = None,
    *,
    progress: Callable[[str], None] | None = None,
    **keywords: Any,
) -> PlanResult:
    """Plan a grasp for a config.

    Parameters
    ----------
    cfg : Config, mapping, path or None
        A :class:`Config`, a mapping of config sections (as a YAML config
        holds them), or the path of a YAML config.
    progress : callable, optional
        Called with a line of text at each stage; by default the lines are
        ``INFO`` records of the ``omplgrasp.plan`` logger.
    **keywords
        Config entries over ``cfg`` (a mapping or a path), or the whole
        config: :func:`omplgrasp.config.config_mapping`.  For a camera frame
        held in memory, ``plan(image=frame, target={"point": [x, y]},
        gripper={...}, start="auto")``; for bitmaps, ``plan(target=mask,
        obstacles=mask2, ...)``.

    Returns
    -------
    PlanResult
        Its grasps re-checked and its path verified.

    Notes
    -----
    The clock of ``planner.time_limit`` starts after the compiled kernels are
    loaded (:func:`omplgrasp.warmup.warmup`, once per process) and includes
    the fields, the grasp enumeration of the two-phase pipeline and the search.
    OMPL's log level is ``LOG_ERROR`` while it runs (see :func:`omplgrasp.ompl.log.quiet_ompl`).
    """
    cfg = as_config(cfg, **keywords)
    with quiet_ompl():
        warm = warmup(guided_config(cfg))
        t0 = time.perf_counter()
        problem = build_problem(cfg, stop=lambda: time_left(cfg, t0) <= 0)
        built = time.perf_counter() - t0
        log.debug(
            "problem built in %.3f s (fields %.3f s); compiled kernels loaded in %.2f s",
            built,
            problem.fields.time_s,
            warm,
        )
        result = run_problem(problem, cfg, t0=t0, progress=progress)
    note_build_time(result, built, cfg)
    result.stats["warmup_s"] = warm
    return result


def note_build_time(result: PlanResult, built: float, cfg: Config) -> None:
    """Say so when a timeout came while the problem was built.

    The scene, the fields and the collision grid are built whole, whatever the
    clock says: a timeout with ``built`` (seconds) past ``planner.time_limit``
    gets the reason :attr:`Reason.BUILD_TIME`.

    Parameters
    ----------
    result : PlanResult
        The plan's result, changed in place.
    built : float
        Seconds the problem took to build.
    cfg : Config
        Its ``planner.time_limit``.
    """
    if not result.solved and result.status == "timeout" and built >= cfg.planner.time_limit:
        result.reason_code = Reason.BUILD_TIME
        result.reason = (
            f"no stable grasp within the time limit: it came while the problem was built "
            f"({built:.2f} s for the scene, the fields and the collision grid against "
            f"planner.time_limit {cfg.planner.time_limit:g} s); raise planner.time_limit"
        )


def as_config(cfg, **keywords) -> Config:
    """A :class:`Config`: the one given, the one loaded from a path, or the one a
    mapping (as a YAML config would read, paths relative to the working folder)
    describes, with ``keywords`` (:func:`omplgrasp.config.config_mapping`) over
    a path or a mapping; a :class:`ConfigError` otherwise."""
    if isinstance(cfg, Config):
        if keywords:
            raise ConfigError(
                f"plan: {', '.join(keywords)} cannot change a checked Config; give the config's "
                "mapping or path with them, or change the Config with dataclasses.replace"
            )
        return cfg
    if isinstance(cfg, (str, os.PathLike)):
        if not keywords:
            return load_config(cfg)
        return parse_config(config_mapping(read_yaml(cfg), **keywords), path=cfg)
    if cfg is None or isinstance(cfg, Mapping):
        return parse_config(config_mapping(cfg, **keywords))
    raise ConfigError(
        f"plan: {type(cfg).__name__} is not a config; give a Config (omplgrasp.load_config), "
        "a mapping of config sections, the path of a YAML config, or keywords"
    )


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
    same on every machine.  The up-front tests (:func:`omplgrasp.feasibility.diagnose`)
    and the two-phase enumeration ask it too.
    """
    t0 = time.perf_counter() if t0 is None else t0
    say = progress or log.info
    res = PlanResult(
        status=Status.TIMEOUT,
        planner=cfg.planner.name,
        scene=problem.scene.summary(),
        gripper=problem.gripper.as_dict(),
        start=problem.start,
        frame=cfg.camera.frame,
        model=problem.model,
    )
    res.gripper.update(min_overlap=problem.checker.min_overlap, friction=problem.checker.friction)
    res.stats = {"time_s": 0.0, "fields_s": problem.fields.time_s, "first_grasp_s": None}
    if termination is None:
        ptc = ob.timedPlannerTerminationCondition(time_left(cfg, t0))
    elif isinstance(termination, ob.PlannerTerminationCondition):
        ptc = termination
    else:
        ptc = ob.PlannerTerminationCondition(termination)
    # the two-phase pipeline's "too wide" test covers the lattice its enumeration would
    two_phase = pipeline_class(cfg.planner.name).two_phase
    found = diagnose(problem, stop=ptc, orientations=cfg.planner.orientations if two_phase else ORIENTATIONS)
    if found is not None:
        res.status, res.reason = Status(found.status), found.reason
        res.reason_code = Reason(found.code) if found.code else DIAGNOSIS_CODES[found.status]
        res.stats["time_s"] = time.perf_counter() - t0
        say(f"{found.status}: {found.reason}")
        return res
    planner = _as_grasp_planner(configured_planner(cfg, problem.si))
    problem.ss.setPlanner(planner)
    problem.ss.getProblemDefinition().clearSolutionPaths()  # a problem may be run more than once
    res.planner = planner.getName()
    say(f"planning with {res.planner} for up to {cfg.planner.time_limit:g} s")
    planner.set_grasp_verifier(_verifier(problem, planner, cfg))  # first-grasp mode searches on without
    # one quality model: the guide's ranker and the result measure the same kept grasps once
    model = QualityModel.configured(problem.model.checker, cfg.quality, cfg.planner.seed)
    planner.set_grasp_rank(grasp_ranker(problem, cfg, model))  # the guide seeds its goals by quality.rank
    try:
        status = problem.ss.solve(ptc)
    finally:
        planner.set_grasp_verifier(None)  # no cycle through the planner
        planner.set_grasp_rank(None)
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
        "poses",
        "orientations_searched",
        "pairs",
        "converged",
        "navigation_s",
        "navigation",
        "nav_best",
        "nav_reached",
        "nav_joined",
    ):
        if key in st:
            res.stats[key] = st[key]
    if planner.has_search_tree:
        res.tree = planner.search_tree()[0]
    _collect(problem, planner, status, res, cfg, model)
    res.stats["time_s"] = time.perf_counter() - t0
    log.debug(
        "stats: %s",
        ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in res.stats.items()),
    )
    if res.grasps:
        say(f"{len(res.grasps)} stable grasp(s); best focus distance {res.grasps[0].focus_distance:g} cells")
    return res


def configured_planner(
    cfg: Config, si: ob.SpaceInformation, name: str | None = None, *, seed: int | None = None
) -> ob.Planner:
    """The planner :func:`plan` runs for ``cfg`` on ``si``: the paper's planner, or an
    OMPL planner in its two-phase pipeline, set up as the config says.

    ``name`` (default ``planner.name``) may be another planner for the same
    problem (a benchmark's): it gets ``planner.params`` only if it is the
    config's planner; a grasp planner always follows ``planner.stop`` as its
    ``configured_params`` says (the paper's planner does).
    ``seed`` (default ``planner.seed``) seeds the paper's random walks and the
    samplers of the antipodal pipeline.
    """
    name = cfg.planner.name if name is None else name
    seed = cfg.planner.seed if seed is None else seed
    params = dict(cfg.planner.params) if name == cfg.planner.name else {}
    params = pipeline_class(name).configured_params(params, stop=cfg.planner.stop, seed=seed)
    return make_pipeline(
        name,
        si,
        params,
        orientations=cfg.planner.orientations,
        goals=cfg.planner.goals,
        samples=cfg.planner.samples,
        seed=seed,
    )


def _as_grasp_planner(planner) -> GraspPlanner:
    """``planner`` as a :class:`~omplgrasp.planners.GraspPlanner`; a :class:`PlanningError` otherwise."""
    found = grasp_planner(planner)
    if found is None:
        raise PlanningError(
            f"plan: {type(planner).__name__} is not a grasp planner; "
            "subclass omplgrasp.planners.GraspPlanner and register it with register_planner"
        )
    return found


def _collect(
    problem: GraspProblem, planner: GraspPlanner, status, res: PlanResult, cfg: Config, model: QualityModel
) -> None:
    """Re-check the planner's grasps, measure and rank them, verify the path; fill the result.

    ``grasps`` are ordered by ``quality.rank`` and ``grasps[0]`` is the end
    of ``path``: the best-ranked grasp that has a verified path through its
    pre-grasp (the planner's solution, or its tree path for the paper's
    planner, re-routed to end with the straight approach and the closing).
    A grasp without a free straight approach of ``approach.min_distance``
    has null ``pre_grasp`` records and comes first only when no grasp has one.
    """
    q = cfg.quality
    grid = problem.model
    frame = problem.frame
    res.frame = frame.frame
    res.robot = frame.tool.as_dict()
    pairs = []
    for g in planner.grasps():
        check = grid.checker.check(g.q)
        if check.stable and grid.collider.is_free(g.q):
            ap = pre_grasp(problem, frame, g.q, cfg.approach.desired_distance, cfg.approach.min_distance)
            pairs.append((make_grasp(problem, check, model.measure(check), frame, ap, cfg), g))
    if not pairs:
        res.status, res.reason_code, res.reason = _no_grasp(planner, status.getStatus())
        return
    pairs.sort(key=lambda pair: rank_key(pair[0], q.rank))  # stable: ties keep the planner's order
    solution = problem.grasp_space.path_to_array(problem.ss.getSolutionPath())
    # the best-ranked grasp with a path through its pre-grasp; without any, the best with a path
    chosen, path = None, None
    for straight in (True, False):
        for i, (grasp, found) in enumerate(pairs):
            if straight == (grasp.approach is not None):
                path = _path_to(problem, planner, solution, grasp.q, grasp.approach, found)
                if path is not None:
                    chosen = i
                    break
        if chosen is not None:
            break
    if chosen is None or path is None:
        res.status, res.reason_code, res.reason = (
            Status.TIMEOUT,
            Reason.NO_VERIFIED_PATH,
            "no verified path to the grasp",
        )
        return
    pairs.insert(0, pairs.pop(chosen))
    res.status = Status.EXACT_SOLUTION
    res.grasps = [grasp for grasp, _ in pairs]
    res.path = path
    res.stats["first_grasp_s"] = res.stats["fields_s"] + min(found.time_s for _, found in pairs)


def rank_key(grasp: Grasp, rank: str) -> tuple:
    """The sort key of ``quality.rank``: ``focus`` keeps the planner's order
    (by focus distance), ``epsilon`` and ``robust`` put the best first, ties
    by focus distance."""
    if rank == "focus" or grasp.quality is None:
        return ()
    value = grasp.quality.epsilon if rank == "epsilon" else grasp.quality.robust
    return (-(value or 0.0), grasp.focus_distance)


def grasp_ranker(
    problem: GraspProblem, cfg: Config, model: QualityModel | None = None
) -> Callable[[list[GraspCheck]], np.ndarray] | None:
    """The measure of ``quality.rank`` as the planner's guide reads it (None for ``focus``):
    stable grasps' tests -> ``-epsilon`` or ``-robust`` (lower is better), the numbers
    :func:`rank_key` orders ``grasps`` by (the same model, noise and seed).  ``model``
    (default: the config's, built here) is the run's, whose measures the result reuses."""
    rank = cfg.quality.rank
    if rank == "focus":
        return None
    if model is None:
        model = QualityModel.configured(problem.model.checker, cfg.quality, cfg.planner.seed)

    def keys(checks: list[GraspCheck]) -> np.ndarray:
        if rank == "epsilon":
            values = [model.closure(c)[1] for c in checks]
        else:
            values = [model.robust(c.q) or 0.0 for c in checks]
        return -np.asarray(values, float).reshape(-1)

    return keys


def _verifier(problem: GraspProblem, planner: GraspPlanner, cfg: Config) -> Callable[[FoundGrasp], bool]:
    """Whether a grasp the planner found would be reported: stable and free on
    the re-check, with a verified path (:func:`_path_to`) through its pre-grasp
    (or, without a free straight approach, to it), as :func:`_collect` asks."""
    grid = problem.model
    frame = RobotFrame.of(cfg.camera, grid.scene.resolution_m)
    none = np.zeros((0, 4))

    def verified(found: FoundGrasp) -> bool:
        check = grid.checker.check(found.q)
        if not (check.stable and grid.collider.is_free(found.q)):
            return False
        ap = pre_grasp(problem, frame, found.q, cfg.approach.desired_distance, cfg.approach.min_distance)
        return _path_to(problem, planner, none, found.q, ap, found) is not None

    return verified


def _path_to(
    problem: GraspProblem,
    planner: GraspPlanner,
    solution: np.ndarray,
    q,
    approach: Approach | None,
    found: FoundGrasp,
) -> np.ndarray | None:
    """A verified path from the start to the grasp ``q`` that ends with its straight
    ``approach`` and the closing (without one: to ``q``), or None."""
    paths = []
    if len(solution) and same_q(solution[-1], q):
        paths.append(solution)
    own = planner.grasp_path(found)
    tree = own is not None and planner.has_search_tree
    if own is not None:
        paths.append(own)
    for path in paths:
        routed: np.ndarray | None
        if approach is None:  # ends at the grasp, modulo 2 pi: written as the grasp's q is
            routed = np.vstack([path[:-1], np.asarray(q, float)])
        else:  # the tree's paths are made only if the path has no state that reaches the pre-grasp
            near = _tree_paths_near(planner, approach.pre_grasp) if tree else ()
            routed = through_pre_grasp(problem, path[:-1], q, approach, near)
            routed = None if routed is None else steady_opening(problem, routed)
        if routed is not None and verify_path(problem, routed) < 0:
            return routed
    return None


#: Cells per radian of the nearness of a tree node to a pre-grasp (:func:`_tree_paths_near`).
TREE_YAW_WEIGHT = 10.0


def _tree_paths_near(planner: GraspPlanner, q, k: int = 8) -> Iterator[np.ndarray]:
    """The tree paths of a planner with a search tree to its ``k`` nodes nearest ``q``,
    made as they are asked for."""
    states, _ = planner.search_tree()
    for i in np.argsort(motion_distances(states, q, TREE_YAW_WEIGHT))[:k]:
        yield planner.path_to(int(i))


def _no_grasp(planner: GraspPlanner, kind) -> tuple[Status, Reason, str]:
    """``(status, reason code, reason)`` of a solve without a re-checked stable grasp.

    A planner's ``INFEASIBLE`` is the end of its finite lattice or of its
    samples (``exhausted``, its ``exhausted_code``), never a proof.
    """
    if kind == ob.PlannerStatus.INVALID_START:
        return Status.INVALID_START, Reason.INVALID_START, "the planner found no valid start state"
    n = len(planner.grasps())
    unverified = planner.stats().get("unverified_grasps", 0)
    if not n and unverified and kind != ob.PlannerStatus.INFEASIBLE:
        return (
            Status.TIMEOUT,
            Reason.NO_VERIFIED_PATH,
            f"no verified path: the planner's {unverified} stable grasp(s) have none from the start "
            "within the time limit",
        )
    if n:
        return (
            Status.TIMEOUT,
            Reason.RECHECK_FAILED,
            f"no stable grasp: the planner's {n} grasp(s) failed the re-check",
        )
    exhausted = kind == ob.PlannerStatus.INFEASIBLE
    code = Reason(planner.exhausted_code) if exhausted else Reason.TIME_LIMIT
    return (Status.EXHAUSTED if exhausted else Status.TIMEOUT), code, planner.failure_reason(exhausted)


def time_left(cfg: Config, t0: float) -> float:
    """Seconds left of the time limit (a limit set past the config's bound, through
    ``Config.with_planner``, is held at it: OMPL's timer overflows near 9.2e9 s)."""
    return max(0.0, min(cfg.planner.time_limit, MAX_TIME_LIMIT) - (time.perf_counter() - t0))


def make_grasp(
    problem: GraspProblem,
    check: GraspCheck,
    quality: Quality,
    frame: RobotFrame,
    approach: Approach | None,
    cfg: Config,
) -> Grasp:
    """The result's :class:`Grasp` of a stable grasp: its polygons, measures, robot poses and approach."""
    f1, f2, palm = problem.gripper.polygons(check.q)
    poses = frame.grasp_poses(
        check.q,
        problem.start,
        None if approach is None else approach.distance_m,
        None if approach is None else cfg.retreat.desired_distance,
    )
    return Grasp(
        q=check.q,
        overlap=check.overlap,
        potential=problem.potential.value(check.q),
        focus_distance=focus_distance(problem.fields.focus, check.q),
        fingers=(tuple(map(tuple, f1)), tuple(map(tuple, f2))),
        palm=tuple(map(tuple, palm)),
        contacts=check.contacts,
        quality=quality,
        pose=poses.pose,
        width_m=frame.width_m(check.q),
        approach=approach,
        pre_grasp_width_m=None if approach is None else frame.width_m(approach.pre_grasp),
        retreat=(cfg.retreat.desired_distance, cfg.retreat.min_distance),
        ee_pose=poses.ee_pose,
        pre_grasp_pose=poses.pre_grasp,
        retreat_pose=poses.retreat,
        directions=frame.directions(poses.pose),
        yaw_flipped=poses.yaw_flipped,
    )


def same_q(a, b, tol: float = 1e-6) -> bool:
    """Two configurations are equal (angles compared modulo 2 pi)."""
    d = np.asarray(a, float) - np.asarray(b, float)
    d[2] = wrap(d[2])
    return bool(np.all(np.abs(d) <= tol))
