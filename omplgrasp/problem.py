"""A grasp planning problem: scene, gripper, fields and the OMPL objects.

``build_problem(cfg)`` is the one place where a config becomes OMPL objects:
the ``SE(2) x R`` space, the grid validity checker, the start, the
stable-grasp goal and the potential objective, in an ``og.SimpleSetup``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from ompl import base as ob
from ompl import geometric as og

from .approach import Approach, pre_grasp
from .candidates import enumerate_lattice, lattice_size
from .collision import Footprint, GridCollider
from .config import Config, TranslationConfig, in_user_units, shown_length, shown_point, shown_q, shown_size
from .errors import ConfigError, PlanningError, SceneError
from .feasibility import MIN_SOLIDITY, solidity
from .fields import border_and_focus_fields, border_field, focus_field
from .frames import RobotFrame, Tool
from .grasp import GraspChecker
from .gripper import Gripper
from .model import GraspModel
from .ompl.goal import StableGraspGoal, pregrasp_goal, reached_pregrasp
from .ompl.objective import PotentialObjective
from .ompl.space import GraspSpace, motion_distances
from .ompl.validity import GridMotionValidator, GridValidityChecker
from .potential import Potential
from .scene import Scene

__all__ = ["Fields", "GraspProblem", "build_problem", "build_scene", "build_gripper"]


@dataclass(frozen=True)
class Fields:
    """The two wavefront fields (cells, int32, -1 unreached) and their cost."""

    border: np.ndarray
    focus: np.ndarray
    time_s: float

    @classmethod
    def compute(
        cls,
        scene: Scene,
        connectivity: int = 4,
        checker: GraspChecker | None = None,
        stop: Callable[[], bool] | None = None,
    ) -> Fields:
        """Both fields.  With a ``checker``, the border field of a non-convex
        target attracts only to the parts of its contour that a stable grasp
        touches (see :func:`graspable_contour`; ``stop`` cuts its lattice short)."""
        t0 = time.perf_counter()
        if checker is None:  # the two fields are independent: computed concurrently
            fields = border_and_focus_fields(
                scene.target, scene.obstacles, scene.focus_points, scene.excluded, connectivity
            )
            return cls(*fields, time.perf_counter() - t0)
        vf = focus_field(scene.target, scene.obstacles, scene.focus_points, connectivity)
        excluded = scene.excluded
        if checker is not None:
            excluded = excluded | ~graspable_contour(checker, vf, stop)
        vb = border_field(scene.target, scene.obstacles, excluded, connectivity)
        return cls(vb, vf, time.perf_counter() - t0)


#: Grasp lattice of :func:`graspable_contour`: orientations, and the largest size.
CONTOUR_ORIENTATIONS = 12
CONTOUR_MAX_POSES = 400_000


def graspable_contour(
    checker: GraspChecker, focus: np.ndarray, stop: Callable[[], bool] | None = None
) -> np.ndarray:
    """Target cells near a contact of some stable grasp of a coarse lattice
    (all target cells when the target is nearly convex, the lattice too large,
    ``stop`` says stop before it is done, or it holds no grasp).

    On a non-convex target much of the contour may offer no stable grasp (a
    wrench's curved head: only fingertip pinches); attracting the search there
    costs it seconds of local minima.  The lattice (12 orientations) is coarse:
    its grasps mark the regions, the search then finds the grasps itself.
    """
    scene = checker.scene
    everything = np.ones(scene.shape, bool)
    if solidity(scene.target) >= MIN_SOLIDITY:
        return everything
    kw = dict(orientations=CONTOUR_ORIENTATIONS, spacing=1.0, openings=3)
    if lattice_size(checker, **kw) > CONTOUR_MAX_POSES:
        return everything
    done = enumerate_lattice(checker, focus, stop=stop, **kw)
    if not done.complete or not done.candidates:
        return everything
    found = done.candidates
    touched = np.zeros(scene.shape, np.uint8)
    for cand in found:
        for (x0, y0), (x1, y1) in cand.grasp.contacts:
            cv2.line(touched, (round(x0), round(y0)), (round(x1), round(y1)), 1, 1)
    return cv2.dilate(touched, np.ones((5, 5), np.uint8)) > 0


def build_scene(cfg: Config) -> Scene:
    """The scene of a config: its image segmented, its masks or its polygons rasterised.

    With a 3 x 3 ``camera.transform`` (a homography of the table plane) the
    scene lies on the table's metric grid (:class:`omplgrasp.rectify.Rectification`):
    the image or masks are warped onto it, polygons, focus points, contour boxes
    and the target's point map to it, and the cells the camera does not see
    are obstacles.

    Parameters
    ----------
    cfg : Config

    Returns
    -------
    Scene
    """
    s = cfg.scene
    H = _homography(cfg)
    if H is not None:
        return _rectified_scene(cfg, H)
    common = dict(focus=s.focus, exclude_contour=s.exclude_contour, resolution_m=s.resolution_m)
    if s.image is not None:
        return Scene.from_image(s.image, select=s.target, max_pixels=s.max_pixels, **s.segmentation, **common)
    if s.target_mask is not None:
        target = _mask(s.target_mask, "scene.target_mask", s.max_pixels)
        obstacles = (
            None if s.obstacle_mask is None else _mask(s.obstacle_mask, "scene.obstacle_mask", s.max_pixels)
        )
        return Scene.from_masks(target, obstacles, **common)
    poly = s.polygons
    scale = poly["scale"]
    return Scene.from_polygons(
        _scaled(poly["target"], scale, "scene.polygons.target"),
        [_scaled(o, scale, f"scene.polygons.obstacles[{i}]") for i, o in enumerate(poly["obstacles"])],
        shape=tuple(poly["shape"]),
        **common,
    )


def _mask(v, key: str, max_pixels: int):
    from .scene import read_image

    return v if isinstance(v, np.ndarray) else read_image(v, max_pixels=max_pixels, key=key)


def _homography(cfg: Config) -> np.ndarray | None:
    """The camera's homography (3 x 3, not affine), or None."""
    t = cfg.camera.transform
    if t is None or len(t) == 2 or tuple(t[2]) == (0.0, 0.0, 1.0):
        return None
    return np.array(t, float)


def _grid_boxes(rect, boxes) -> tuple:
    """The bounding boxes on the grid of ``rect`` of the images of image boxes ``[x0, y0, x1, y1]``."""
    out = []
    for x0, y0, x1, y1 in boxes:
        gx, gy = rect.points([x0, x1, x1, x0], [y0, y0, y1, y1])
        out.append((float(gx.min()), float(gy.min()), float(gx.max()), float(gy.max())))
    return tuple(out)


def _rectified_scene(cfg: Config, H: np.ndarray) -> Scene:
    """:func:`build_scene` on the table's metric grid of the homography ``H``."""
    import shapely

    from .imageio import to_gray8
    from .rectify import Rectification
    from .scene import _as_mask, rasterize

    s = cfg.scene
    if s.image is not None:
        raw = s.image if isinstance(s.image, np.ndarray) else _mask(s.image, "scene.image", s.max_pixels)
        gray = to_gray8(raw)
        source_shape = gray.shape
    elif s.target_mask is not None:
        target = _as_mask(_mask(s.target_mask, "scene.target_mask", s.max_pixels), "scene.target_mask")
        source_shape = target.shape
    else:
        source_shape = tuple(s.polygons["shape"])
    horizon = RobotFrame("camera", tuple(map(tuple, H))).horizon_problem(source_shape)
    if horizon is not None:
        raise ConfigError(f"camera.transform: {horizon}")
    rect = Rectification.of(H, source_shape, s.resolution_m, s.max_pixels)
    focus = s.focus if s.focus == "centroid" else [rect.point(x, y) for x, y in s.focus]
    common = dict(
        focus=focus, exclude_contour=_grid_boxes(rect, s.exclude_contour), resolution_m=s.resolution_m
    )
    if s.image is not None:
        select = s.target
        if isinstance(select, dict) and "point" in select:
            select = {"point": list(rect.point(*select["point"]))}
        fill = float(np.median(gray))  # background: the segmentation's minority class is the objects
        scene = Scene.from_image(
            rect.warp(gray, nearest=False, fill=fill), select=select, **s.segmentation, **common
        )
    elif s.target_mask is not None:
        obstacles = None
        if s.obstacle_mask is not None:
            obstacles = _as_mask(
                _mask(s.obstacle_mask, "scene.obstacle_mask", s.max_pixels), "scene.obstacle_mask"
            )
            if obstacles.shape != target.shape:
                raise SceneError(
                    f"scene.obstacle_mask: shape {obstacles.shape[1]}x{obstacles.shape[0]} differs "
                    f"from scene.target_mask {target.shape[1]}x{target.shape[0]}; give masks of one size"
                )
        warped = rect.warp(target, nearest=True, fill=0)
        if not warped.any():
            raise SceneError("scene.target_mask: the target covers no cell of the table-plane grid")
        scene = Scene.from_masks(
            warped, None if obstacles is None else rect.warp(obstacles, nearest=True, fill=0), **common
        )
    else:
        poly, scale = s.polygons, s.polygons["scale"]

        def on_grid(geom, key):
            return shapely.transform(
                _scaled(geom, scale, key), lambda xy: np.column_stack(rect.points(*xy.T))
            )

        t = rasterize(on_grid(poly["target"], "scene.polygons.target"), rect.shape)
        o = np.zeros(rect.shape, bool)
        for i, g in enumerate(poly["obstacles"]):
            o |= rasterize(on_grid(g, f"scene.polygons.obstacles[{i}]"), rect.shape)
        if not t.any():
            raise SceneError("scene.polygons.target: covers no cell centre of the table-plane grid")
        scene = Scene.from_masks(t, o, **common)
    unseen = ~rect.visible() & ~scene.target  # the camera does not see there: not free
    return dataclasses.replace(scene, obstacles=scene.obstacles | unseen, rectification=rect)


def _scaled(geom, scale: float, key: str):
    from .scene import as_geometry

    return as_geometry(geom, key, scale)


def build_gripper(cfg: Config) -> Gripper:
    g = cfg.gripper
    return Gripper(
        finger_length=g.finger_length,
        finger_thickness=g.finger_thickness,
        palm_thickness=g.palm_thickness,
        min_opening=g.min_opening,
        max_opening=g.max_opening,
        face_points=g.face_points,
        finger_polygon=g.finger_polygon,
    )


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
    from .planners import pipeline_class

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


def grid_start(start, scene: Scene):
    """A config's ``start`` on the grid of ``scene``: as it is, or mapped from the
    camera image onto a rectified scene's grid (:class:`omplgrasp.rectify.Rectification`:
    the position exactly, ``theta`` as the image direction runs there, ``d`` kept,
    the gripper's lengths being cells of ``resolution_m`` already).

    Parameters
    ----------
    start : tuple or None
        ``(x, y, theta, d)``, ``("auto", None)`` or ``("auto", (x, y, theta))``.
    scene : Scene

    Returns
    -------
    tuple or None
        Of the same kind.
    """
    rect = scene.rectification
    if rect is None or start is None:
        return start
    if start[0] == "auto":
        if start[1] is None:
            return start
        x, y, theta = start[1]
        return ("auto", (*rect.point(x, y), rect.angle(x, y, theta)))
    x, y, theta, d = start
    return (*rect.point(x, y), rect.angle(x, y, theta), d)


def grid_config(cfg: Config, scene: Scene) -> Config:
    """``cfg`` restated on the grid of ``scene`` (a rectified scene's: its points
    mapped, :func:`grid_start`, and ``camera.transform`` the grid's affine map), so
    that a scene made of its grid's masks is not rectified again; else ``cfg``.

    Parameters
    ----------
    cfg : Config
    scene : Scene
        :func:`build_scene` of ``cfg``.

    Returns
    -------
    Config
    """
    rect = scene.rectification
    if rect is None:
        return cfg
    s = cfg.scene
    target = s.target
    if isinstance(target, dict) and "point" in target:
        target = {"point": list(rect.point(*target["point"]))}
    return dataclasses.replace(
        cfg,
        scene=dataclasses.replace(
            s,
            target=target,
            focus=scene.focus_points if s.focus != "centroid" else "centroid",
            exclude_contour=(),
        ),
        camera=dataclasses.replace(cfg.camera, transform=rect.grid_transform),
        start=grid_start(cfg.start, scene),
    )


def robot_frame(cfg: Config, scene: Scene) -> RobotFrame:
    """The frame of the grasps' poses on ``scene``: the ``camera`` section's, with the ``robot``
    section's tool (:meth:`omplgrasp.frames.Tool.of`).

    Parameters
    ----------
    cfg : Config
        Its ``camera``, ``robot`` and ``gripper.palm_thickness``.
    scene : Scene
        A scene rectified by a homography (:attr:`Scene.grid_transform`) maps
        its cells to the frame by that affine map.

    Returns
    -------
    RobotFrame
    """
    tool = Tool.of(cfg.robot, cfg.gripper.palm_thickness)
    frame = RobotFrame.of(cfg.camera, scene.resolution_m, tool)
    if scene.grid_transform is not None:
        frame = dataclasses.replace(frame, transform=scene.grid_transform)
    return frame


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
    xs, ys = np.arange(0, w, step), np.arange(0, h, step)
    gx, gy = (a.ravel() for a in np.meshgrid(xs, ys))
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
