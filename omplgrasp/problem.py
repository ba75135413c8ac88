"""A grasp planning problem: scene, gripper, fields and the OMPL objects.

``build_problem(cfg)`` is the one place where a config becomes OMPL objects:
the ``SE(2) x R`` space, the grid validity checker, the start, the
stable-grasp goal and the potential objective, in an ``og.SimpleSetup``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from ompl import base as ob
from ompl import geometric as og

from .approach import Approach, pre_grasp
from .build import build_gripper, build_scene, grid_start, robot_frame
from .candidates import enumerate_lattice
from .collision import Footprint, GridCollider
from .config import Config, TranslationConfig, in_user_units, shown_length, shown_point, shown_q, shown_size
from .errors import PlanningError, SceneError
from .frames import RobotFrame
from .grasp import GraspChecker
from .gripper import Gripper
from .model import Fields, GraspModel
from .ompl.goal import StableGraspGoal, pregrasp_goal, reached_pregrasp
from .ompl.objective import PotentialObjective
from .ompl.space import GraspSpace, motion_distances
from .ompl.validity import GridMotionValidator, GridValidityChecker
from .planners import pipeline_class
from .potential import Potential
from .scene import Scene

__all__ = ["Fields", "GraspProblem", "build_problem", "build_scene", "build_gripper"]


#: Distance (OMPL's, about cells) within which a state reaches a pre-grasp of
#: :meth:`GraspProblem.pregrasp_goal`.
PREGRASP_THRESHOLD = 1e-6

_START_REASON = {
    Footprint.OUT_OF_BOUNDS: "puts the gripper partly off the grid",
    Footprint.HITS_OBSTACLE: "puts the gripper on an obstacle",
    Footprint.HITS_TARGET: "puts the gripper on the target",
}


class GraspProblem:
    """Everything a planner needs, as plain objects and as OMPL objects.

    Attributes
    ----------
    model : GraspModel
        The grid model, built once here and attached to the validity
        checker, the objective and the goal (:func:`omplgrasp.model.model_of`).
    scene, gripper, fields, potential, collider, checker
        The model's parts.
    grasp_space : GraspSpace
        The OMPL space and its converters; ``space`` is the ``ob`` space.
    si, ss
        ``ob.SpaceInformation`` and ``og.SimpleSetup`` with the validity
        checker, the start, the stable-grasp goal and the potential objective.
    start : tuple or None
        ``(x, y, theta, d)`` (cells, radians).
    frame : RobotFrame
        The robot's frame (:func:`build_problem`: the config's ``camera``).
    approach : TranslationConfig
        The straight approach of the pre-grasps (:func:`build_problem`: the
        config's ``approach``); see :meth:`pregrasp_goal`.
    """

    def __init__(
        self,
        scene: Scene,
        gripper: Gripper,
        *,
        start: Sequence[float] | None = None,
        connectivity: int = 4,
        alpha: float = 1.0,
        beta: float = 1.0,
        min_overlap: float = 1.0,
        friction: float = 0.0,
        fields: Fields | None = None,
        graspable_contour: bool = True,
        stop: Callable[[], bool] | None = None,
    ) -> None:
        collider = GridCollider(scene, gripper)
        checker = GraspChecker(scene, gripper, min_overlap=min_overlap, friction=friction, collider=collider)
        fields = fields or Fields.compute(scene, connectivity, checker if graspable_contour else None, stop)
        potential = Potential(
            gripper, fields.border, fields.focus, alpha=alpha, beta=beta, target=scene.target
        )
        #: the grid model: built here once, attached to the OMPL objects below
        self.model = GraspModel(scene, gripper, collider, checker, fields, potential)
        self.grasp_space = GraspSpace(scene.shape, gripper)
        self.space = self.grasp_space.space
        self.ss = og.SimpleSetup(self.space)
        self.si = self.ss.getSpaceInformation()
        model = self.model
        self.validity = GridValidityChecker(self.si, model.collider, model=model)
        self.si.setStateValidityChecker(self.validity)
        # Motions are free when their swept footprint is (exact on the grid);
        # OMPL's own subdivisions move the footprint by at most a cell.
        self.motion_validator = GridMotionValidator(self.si, model.collider)
        self.si.setMotionValidator(self.motion_validator)
        self.grasp_space.set_validity_resolution(self.si, 1.0)
        self.objective = PotentialObjective(self.si, self.grasp_space, model.potential, model=model)
        self.goal = StableGraspGoal(self.si, model.checker, model.potential, model=model)
        self.ss.setOptimizationObjective(self.objective)
        self.ss.setGoal(self.goal)
        self.start = None
        if start is not None:
            self.set_start(start)
        self.frame = RobotFrame.default(scene.resolution_m)
        self.approach = TranslationConfig()
        self._pregrasps: list[tuple[tuple[float, float, float, float], Approach]] = []
        self.si.setup()

    @property
    def scene(self) -> Scene:
        """The scene (:attr:`model`)."""
        return self.model.scene

    @property
    def gripper(self) -> Gripper:
        """The gripper (:attr:`model`)."""
        return self.model.gripper

    @property
    def collider(self) -> GridCollider:
        """The footprint against the grid (:attr:`model`)."""
        return self.model.collider

    @property
    def checker(self) -> GraspChecker:
        """The stability test with the configured settings (:attr:`model`)."""
        return self.model.checker

    @property
    def fields(self) -> Fields:
        """The border and focus fields (:attr:`model`)."""
        return self.model.fields

    @property
    def potential(self) -> Potential:
        """The potential of the fields (:attr:`model`)."""
        return self.model.potential

    def set_start(self, q: Sequence[float]) -> None:
        """Set the start; a :class:`PlanningError` if it is not a valid configuration."""
        try:
            q = tuple(float(v) for v in q)
        except (TypeError, ValueError):
            raise PlanningError(f"start: {q!r} must be [x, y, theta, d], four numbers") from None
        if len(q) != 4 or not all(math.isfinite(v) for v in q):
            shown = ", ".join(f"{v:g}" for v in q)
            raise PlanningError(f"start: [{shown}] must be four finite numbers [x, y, theta, d]")
        code = self.collider.code(q)
        if code != Footprint.FREE:
            raise PlanningError(
                f"start: {shown_q(q)} {_START_REASON[code]} ({code.name}); move it into free space"
            )
        self.start = q
        self.ss.setStartState(self.grasp_space.state(self.si, q))

    def state(self, q: Sequence[float]) -> ob.State:
        """A new OMPL state of this problem's space at ``q = (x, y, theta, d)``."""
        return self.grasp_space.state(self.si, q)

    def pregrasp_goal(self, k: int = 8, *, orientations: int = 36) -> ob.GoalStates:
        """A goal that every OMPL planner accepts: the pre-grasps of the best stable grasps.

        The stable-grasp goal set on :attr:`ss` is an ``ob.GoalRegion``: RRT,
        RRT*, Informed RRT*, SORRT* and KPIECE1 accept it, while RRTConnect,
        BIT*, FMT*, BFMT*, BKPIECE1 and LBKPIECE1 need a goal they can sample.
        This one holds the pre-grasps (:func:`omplgrasp.approach.pre_grasp`,
        with :attr:`frame` and :attr:`approach`) of the ``k`` best-ranked
        stable grasps of the two-phase pipeline's lattice that have a free
        straight approach.  Set it with ``ss.setGoal``; after a solve,
        :meth:`finish_path` appends the approach and the closing.

        Parameters
        ----------
        k : int
            At most this many pre-grasps, of the grasps nearest the focus first.
        orientations : int
            Orientations of the grasp lattice
            (:func:`omplgrasp.candidates.enumerate_lattice`).

        Returns
        -------
        ob.GoalStates

        Raises
        ------
        PlanningError
            When the lattice holds no stable grasp, or none with a free
            straight approach of ``approach.min_distance``.
        """
        if isinstance(k, bool) or not isinstance(k, int) or k < 1:
            raise PlanningError(f"pregrasp_goal: k = {k!r} must be a whole number >= 1")
        enum = enumerate_lattice(self.checker, self.fields.focus, orientations=orientations)
        if not enum.candidates:
            raise PlanningError(
                f"pregrasp_goal: no stable grasp on the enumeration lattice ({enum.describe()}); "
                "this does not prove that none exists"
            )
        chosen: list[tuple[tuple[float, float, float, float], Approach]] = []
        seen = set()
        desired, least = self.approach.desired_distance, self.approach.min_distance
        for cand in enum.candidates:
            ap = pre_grasp(self, self.frame, cand.q, desired, least)
            key = None if ap is None else tuple(np.round(ap.pre_grasp, 3))
            if key is not None and key not in seen:
                seen.add(key)
                chosen.append((cand.q, ap))
                if len(chosen) == k:
                    break
        if not chosen:
            raise PlanningError(
                f"pregrasp_goal: none of the {len(enum.candidates)} stable grasps on the enumeration "
                f"lattice ({enum.describe()}) has a free straight approach of "
                f"approach.min_distance = {least:g} m"
            )
        self._pregrasps = chosen
        pres = [ap.pre_grasp for _, ap in chosen]
        return pregrasp_goal(self.si, self.grasp_space, pres, PREGRASP_THRESHOLD)

    def finish_path(self, path: og.PathGeometric | np.ndarray | None = None) -> np.ndarray:
        """A path to a pre-grasp of :meth:`pregrasp_goal`, finished with the
        straight approach and the closing to that pre-grasp's grasp.

        Parameters
        ----------
        path : og.PathGeometric or (N, 4) array, optional
            From the start to one of the pre-grasps of the last
            :meth:`pregrasp_goal`; default :attr:`ss`'s exact solution.

        Returns
        -------
        (N + 2, 4) array
            ``path`` (its last state the pre-grasp), the grasp centre at the
            pre-grasp's opening, and the stable grasp.

        Raises
        ------
        PlanningError
            When there is no path, no pre-grasp goal was made, or the path
            does not end at one of its pre-grasps.
        """
        if path is None:
            if not self.ss.haveExactSolutionPath():
                raise PlanningError("finish_path: ss has no exact solution; solve for pregrasp_goal() first")
            path = self.ss.getSolutionPath()
        if isinstance(path, og.PathGeometric):
            path = self.grasp_space.path_to_array(path)
        path = np.asarray(path, float)
        if path.ndim != 2 or path.shape[1] != 4 or len(path) == 0:
            raise PlanningError(f"finish_path: a path of shape {path.shape} is not (N, 4) with N >= 1")
        if not self._pregrasps:
            raise PlanningError("finish_path: no pre-grasp goal; set pregrasp_goal() as the goal first")
        pres = [ap.pre_grasp for _, ap in self._pregrasps]
        q, ap = self._pregrasps[reached_pregrasp(pres, path[-1])]
        if self.si.distance(self.state(path[-1]), self.state(ap.pre_grasp)) > PREGRASP_THRESHOLD:
            raise PlanningError(
                f"finish_path: the path ends at {shown_q(path[-1])}, not at a pre-grasp of pregrasp_goal"
            )
        return np.vstack([path[:-1], ap.tail(q)])


def build_problem(
    cfg: Config, *, graspable_contour: bool | None = None, stop: Callable[[], bool] | None = None
) -> GraspProblem:
    """The problem of a config: scene, gripper, fields and the OMPL setup.

    ``graspable_contour`` (default: when the config's planner descends the
    border field, as the paper's does: its ``needs_graspable_contour``) narrows the border field of a
    non-convex target to the contour parts a stable grasp touches; the
    two-phase pipelines do not descend it and need not pay for it.  ``stop``
    (say, the time limit) cuts that lattice short: the whole contour attracts.
    """
    if not isinstance(cfg, Config):
        raise PlanningError(
            f"build_problem: {type(cfg).__name__} is not a Config; load one with omplgrasp.load_config"
        )
    with in_user_units(cfg):
        return _build_problem(cfg, graspable_contour, stop)


def _build_problem(
    cfg: Config, graspable_contour: bool | None, stop: Callable[[], bool] | None
) -> GraspProblem:
    scene = build_scene(cfg)
    gripper = build_gripper(cfg)
    if cfg.start is None:
        raise PlanningError(
            "start: missing; give [x, y, theta, d] (cells, radians), auto or {near: [x, y, theta]}"
        )
    auto = cfg.start[0] == "auto"
    h, w = scene.shape
    if not auto:
        x, y = grid_start(cfg.start, scene)[:2]
        if not (0 <= x <= w - 1 and 0 <= y <= h - 1):
            raise PlanningError(
                f"start: x, y = {shown_point(x, y)} lie outside the {w}x{h} grid{shown_size(w, h)}; "
                "give a point on it"
            )
    if gripper.max_opening >= max(h, w):
        raise SceneError(
            f"gripper.max_opening: {shown_length(gripper.max_opening)} does not fit the {w}x{h} grid"
            f"{shown_size(w, h)}; check gripper sizes and units"
        )
    return problem_on(cfg, scene, gripper, graspable_contour=graspable_contour, stop=stop)


def problem_on(
    cfg: Config,
    scene: Scene,
    gripper: Gripper,
    *,
    graspable_contour: bool | None = None,
    stop: Callable[[], bool] | None = None,
) -> GraspProblem:
    """The problem of a config on a scene and gripper already built and checked.

    :func:`build_problem` checks the grid's size, the camera's horizon, the
    start and the gripper's fit, then calls this; a caller that has made those
    checks on a frame of the same size (a re-planning loop) calls it directly.

    Parameters
    ----------
    cfg : Config
        The fields, stability, planner, start, camera and approach settings.
    scene : Scene
    gripper : Gripper
    graspable_contour : bool, optional
        As for :func:`build_problem`.
    stop : callable, optional
        As for :func:`build_problem`.

    Returns
    -------
    GraspProblem
    """
    auto = cfg.start is not None and cfg.start[0] == "auto"
    start = grid_start(cfg.start, scene)
    if graspable_contour is None:
        graspable_contour = pipeline_class(cfg.planner.name).needs_graspable_contour
    problem = GraspProblem(
        scene,
        gripper,
        start=None if auto else start,
        connectivity=cfg.fields.connectivity,
        alpha=cfg.fields.alpha,
        beta=cfg.fields.beta,
        min_overlap=cfg.gripper.min_overlap,
        friction=cfg.gripper.friction,
        graspable_contour=graspable_contour,
        stop=stop,
    )
    if auto:
        problem.set_start(find_start(problem, start[1]))
    problem.frame = robot_frame(cfg, scene)
    problem.approach = cfg.approach
    return problem


#: At most this many positions are tried by :func:`find_start`.
START_POSITIONS = 40_000
#: Orientations tried by :func:`find_start`.
START_ORIENTATIONS = 16


def find_start(problem: GraspProblem, near=None) -> tuple[float, float, float, float]:
    """A free start, fully open: the one nearest ``near = (x, y, theta)`` (cells,
    radians; footprint travel), or else the one nearest the image border, among
    the poses of a lattice (:data:`START_POSITIONS` positions, at least a cell
    apart, :data:`START_ORIENTATIONS` orientations) whose centre the border
    field reaches (free space connected to the target); a :class:`PlanningError`
    when none is free."""
    h, w = problem.scene.shape
    step = max(1.0, math.sqrt(h * w / START_POSITIONS))
    # The lattice within the space's bounds [0, w - 1] x [0, h - 1]: a position
    # past w - 1 is no start, and its rounded cell would lie off the grid.
    xs, ys = np.arange(0, w, step), np.arange(0, h, step)
    gx, gy = (a.ravel() for a in np.meshgrid(xs[xs <= w - 1], ys[ys <= h - 1]))
    reached = problem.fields.border[np.round(gy).astype(int), np.round(gx).astype(int)] >= 0
    gx, gy = gx[reached], gy[reached]
    thetas = np.linspace(-math.pi, math.pi, START_ORIENTATIONS, endpoint=False)
    n = len(gx)
    poses = np.column_stack(
        [
            np.tile(gx, len(thetas)),
            np.tile(gy, len(thetas)),
            np.repeat(thetas, n),
            np.full(n * len(thetas), float(problem.gripper.max_opening)),
        ]
    )
    poses = poses[problem.collider.codes(poses, early=True) == 0]
    if len(poses) == 0:
        raise PlanningError(
            "start: auto found no free start (every pose of a "
            f"{step:.3g}-cell lattice, {START_ORIENTATIONS} orientations, fully open, collides); give one"
        )
    if near is not None:  # every pose is fully open: the opening adds nothing
        home = (near[0], near[1], near[2], float(problem.gripper.max_opening))
        cost = motion_distances(poses, home, problem.gripper.radius)
    else:
        cost = np.minimum.reduce([poses[:, 0], poses[:, 1], w - 1 - poses[:, 0], h - 1 - poses[:, 1]])
    return tuple(float(v) for v in poses[int(np.argmin(cost))])
