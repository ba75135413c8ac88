"""Re-planning in a loop: a warm planner for a workspace seen frame after frame.

A camera at frame rate sees the same workspace again and again, mostly
unchanged: an obstacle moved a little, the target where it was.  A
:class:`Replanner` keeps the last frame's problem and result, and for each
new frame (a camera image of the same size, or new bitmaps)

1. builds the frame's scene and compares it with the last one: the same
   target, obstacles and start keep the last problem as it is (its fields,
   collision grid and OMPL objects); anything else builds a new problem, as
   :func:`omplgrasp.plan` builds it;
2. re-checks the last result in the frame's problem: every grasp with its
   grasp checker and collision grid, the path with the exact swept-footprint
   test (:func:`omplgrasp.ompl.validity.verify_path`), the best grasp's pre-grasp
   with the straight-approach test the path was made with.  When all pass
   (the path ends at the best grasp and begins at the start), the result is
   returned re-verified and re-measured (potential, focus distance, quality
   in the new fields and scene) without a search: ``stats["reused"]``;
3. when the target moved, tracks it (:mod:`omplgrasp.tracking`): estimates
   its rigid motion since the last searched frame, carries the last grasps
   with it and re-checks them exactly (closing the fingers again near a
   carried grasp that misses by a raster cell or a jittered boundary's
   bulge), routes the last path to the carried grasp's own straight approach
   or repairs it (a blocked motion bridged round what blocks it, or the free
   prefix joined to the pre-grasp, by a short seeded RRT-Connect), all in a
   view of the frame's own fields and of a collision grid and grasp checker
   updated from the last frame's where cells changed: ``stats["tracked"]``;
   a path a moved obstacle blocked is repaired the same way:
   ``stats["repaired"]``.  A target whose change no rigid motion explains (a
   segmentation that grew or cut it) is carried the same way as it last
   moved (constant velocity, a guess the exact checks judge), and tracked
   from its new shape on when its grasp holds: ``"reshaped"``;
4. otherwise runs the configured planner on the frame's problem, as
   :func:`omplgrasp.plan` does, and that result is checked the same way.

A returned path always passed the verification :func:`omplgrasp.plan`
applies to its own, in the scene of that frame; a carried grasp that does not
hold is a full plan, never an unchecked result.  A reused or tracked grasp is
a valid one, not necessarily the one a fresh plan would find (an obstacle that
moved away may have freed a grasp nearer the focus point).

The fields (wavefronts around the obstacles) are computed anew for every
changed frame whose grasp records they may not hold at; a search starts afresh.
A tracked frame's border field is narrowed to the graspable contour only when
neither its target nor any target tracked since the last change of shape was
nearly convex (a jittered boundary lowers the solidity of a moved box; a rigid
motion does not): its records are then measured in the unnarrowed field,
where a cold build of such a frame would narrow it.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from .approach import pre_grasp
from .build import robot_frame
from .config import Config, array_problem, in_user_units
from .errors import ConfigError, SceneError
from .feasibility import MIN_SOLIDITY, solidity
from .model import Fields
from .ompl.log import quiet_ompl
from .ompl.validity import verify_path
from .plan import (
    PlanResult,
    Status,
    as_config,
    make_grasp,
    note_build_time,
    rank_key,
    run_problem,
    same_q,
    time_left,
)
from .planners import pipeline_class
from .problem import GraspProblem, build_problem, build_scene, problem_on
from .quality import QualityModel
from .scene import Scene
from .tracking import (
    FrameView,
    RigidMotion,
    carried_transit,
    estimate_motion,
    fields_hold,
    regrasp,
    route,
)
from .warmup import guided_config, warmup

__all__ = ["Replanner", "REPLAN_CODES"]

log = logging.getLogger(__name__)

#: ``stats["replan"]`` of a :meth:`Replanner.plan` result: what the frame
#: reused, or why it searched.
REPLAN_CODES = {
    "reused": "the last result passed every check in the frame's scene; no search",
    "first_frame": "no earlier result",
    "no_solution": "the last frame found no grasp",
    "start_moved": "the start changed",
    "path_blocked": "a motion of the last path collides in the frame's scene",
    "grasp_lost": "the last best grasp is no longer stable and free",
    "approach_changed": "the last best grasp's straight approach is no longer the path's",
    "tracked": "the target moved; the last grasps, carried with its motion, hold and the last path "
    "reaches the carried pre-grasp; no search",
    "repaired": "the last best grasp (carried with the target when it moved) holds; the last path, "
    "blocked or not reaching its pre-grasp, was re-connected by a short search",
    "shape_changed": "the target changed other than by a rigid motion, and the last best grasp, "
    "carried as the target last moved, does not hold",
    "reshaped": "the target changed other than by a rigid motion; the last best grasp, carried as "
    "the target last moved, holds and the last path reaches (or was re-connected to) its pre-grasp",
    "repair_failed": "the last best grasp holds but the short search found no path to it",
}


class Replanner:
    """Plan again and again as the scene changes, reusing what stays valid.

    Parameters
    ----------
    cfg : Config, mapping, path or None
        As :func:`omplgrasp.plan` takes it, with ``keywords`` over a mapping
        or a path.  Its scene is the first frame's unless the first
        :meth:`plan` call gives one.  For camera rate, ``planner.stop:
        first`` (the first stable grasp) is the setting to use.
    **keywords
        Config entries (:func:`omplgrasp.config.config_mapping`).

    Attributes
    ----------
    cfg : Config
        The config; ``start`` is the one the last call set.
    problem : GraspProblem or None
        The last frame's problem.
    result : PlanResult or None
        The last frame's result.
    frames, reused, tracked, repaired : int
        Frames planned, and of them those whose result was reused without a search,
        those whose grasps were carried with a target motion, and those whose path
        was repaired (``stats["reused"]``, ``stats["tracked"]``, ``stats["repaired"]``).

    Examples
    --------
    >>> rp = Replanner("configs/paper_fig3_far.yaml", planner={"stop": "first"})  # doctest: +SKIP
    >>> first = rp.plan()                       # the config's scene  # doctest: +SKIP
    >>> again = rp.plan(obstacles=moved_mask)   # same target, obstacles moved  # doctest: +SKIP
    >>> again.stats["reused"], again.stats["replan"]  # doctest: +SKIP
    (True, 'reused')
    """

    def __init__(self, cfg: Config | Mapping | str | os.PathLike | None = None, **keywords: Any) -> None:
        self.cfg = as_config(cfg, **keywords)
        # the tracking's KD-tree (scipy.spatial, 0.1-0.3 s to load): here, not in the first moved frame
        import scipy.spatial  # noqa: F401

        t = self.cfg.camera.transform
        if t is not None and len(t) == 3 and tuple(t[2]) != (0.0, 0.0, 1.0):
            raise ConfigError(
                "camera.transform: a Replanner takes an affine transform, not a 3 x 3 homography "
                "(its frames would be rectified onto another grid); warp the frames onto the table "
                "yourself (omplgrasp.rectify.Rectification) and give the grid's affine transform"
            )
        self.result: PlanResult | None = None
        self.frames = 0
        self.reused = 0
        self.tracked = 0
        self.repaired = 0
        self._current: GraspProblem | FrameView | None = None  # the last frame's
        self._base: GraspProblem | None = None  # the last problem built whole
        self._convex: list[tuple[np.ndarray, bool]] = []
        #: the target and grasps of the last searched (or reshaped) frame, and the target's motion since
        self._key: tuple[np.ndarray, list, RigidMotion] | None = None
        #: the target's motion from the frame before the last to the last
        self._step = RigidMotion.identity()
        #: whether a target since the last change of shape was nearly convex
        self._track_convex = False

    def _nearly_convex(self, target: np.ndarray) -> bool:
        """Whether the border field's seeds are the target's whole border, whatever the
        obstacles (:func:`omplgrasp.model.graspable_contour`); kept per target."""
        for t, convex in self._convex:
            if t is target or np.array_equal(t, target):
                return convex
        self._convex = [(target, solidity(target) >= MIN_SOLIDITY), *self._convex[:1]]
        return self._convex[0][1]

    @property
    def problem(self) -> GraspProblem | None:
        """The last frame's problem (built on first use after a frame that needed none)."""
        if isinstance(self._current, FrameView):
            with quiet_ompl(), in_user_units(self.cfg):
                # a frame of the first frame's size: the grid, horizon and gripper were checked on it
                self._current = self._base = problem_on(self.cfg, self._current.scene, self._current.gripper)
        return self._current

    def plan(
        self,
        *,
        image: np.ndarray | None = None,
        target: np.ndarray | None = None,
        obstacles: np.ndarray | None = None,
        start: Sequence[float] | None = None,
        progress: Callable[[str], None] | None = None,
    ) -> PlanResult:
        """Plan for the next frame.

        Parameters
        ----------
        image : (H, W) or (H, W, 3 | 4) array, optional
            A new camera frame, segmented as the config says (``scene.segmentation``,
            ``scene.target``); not with ``target`` or ``obstacles``.
        target, obstacles : (H, W) arrays, optional
            New bitmaps (non-zero = occupied); the one not given stays as the
            last frame had it.
        start : (x, y, theta, d), optional
            A new start (cells, radians), kept for the frames after.
        progress : callable, optional
            As for :func:`omplgrasp.plan`.

        Returns
        -------
        PlanResult
            Its grasps re-checked and its path verified in this frame's scene;
            ``stats["reused"]`` is True when it is the last result,
            re-verified, without a search, and ``stats["replan"]`` says
            what was reused or why the planner ran (:data:`REPLAN_CODES`).

        Raises
        ------
        ConfigError
            A frame that is not an image or a bitmap; ``image`` with ``target``
            or ``obstacles``.
        SceneError
            A frame not of the first frame's size (or, first, of the config's
            scene), an empty target, ... (as :func:`omplgrasp.plan`).
        PlanningError
            A start in collision (as :func:`omplgrasp.plan`).
        """
        cfg = self.cfg if start is None else dataclasses.replace(self.cfg, start=_start(start))
        with quiet_ompl(), in_user_units(cfg):
            warm = warmup(guided_config(cfg))
            t0 = time.perf_counter()
            stop = lambda: time_left(cfg, t0) <= 0  # noqa: E731
            scene = self._frame_scene(cfg, image, target, obstacles)
            served, code = self._track(cfg, scene, t0, stop)
            if served is not None:
                current, result, moved, step, reshaped = served
                if reshaped:  # tracked from the new shape on
                    self._key = (scene.target, [g.q for g in result.grasps], RigidMotion.identity())
                else:
                    self._step = step
                    self._key = (self._key[0], self._key[1], moved)
            else:
                if code is None:  # the target did not move (or is not tracked)
                    self._step = RigidMotion.identity()
                current, kept = self._frame_problem(cfg, scene, stop)
                result = self._reuse(current, cfg, t0, kept=kept)
                if result in ("path_blocked", "approach_changed"):
                    repaired = self._carry(current, cfg, t0, RigidMotion.identity())
                    result = result if isinstance(repaired, str) else repaired
            if isinstance(result, str):
                code = code or result
                if isinstance(current, FrameView):
                    current = problem_on(cfg, current.scene, current.gripper, stop=stop)
                built = time.perf_counter() - t0
                result = run_problem(current, cfg, t0=t0, progress=progress)
                result.stats.update(reused=False, tracked=False, repaired=False, replan=code)
                solved = [g.q for g in result.grasps] if result.solved else None
                self._key = None if solved is None else (current.scene.target, solved, RigidMotion.identity())
                same = code not in (None, "first_frame", "shape_changed")  # the target tracked on
                self._track_convex = (same and self._track_convex) or self._nearly_convex(
                    current.scene.target
                )
                note_build_time(result, built, cfg)
            else:
                self.reused += result.stats["reused"]
                self.tracked += result.stats["tracked"]
                self.repaired += result.stats["repaired"]
                (progress or log.info)(f"re-planned without a full search: {result.stats['replan']}")
        result.stats["warmup_s"] = warm
        self.cfg, self._current, self.result = cfg, current, result
        if isinstance(current, GraspProblem):
            self._base = current
        self.frames += 1
        return result

    # -- the frame's scene and problem ------------------------------------------
    def _frame_scene(self, cfg: Config, image, target, obstacles) -> Scene | None:
        """The frame's scene, or None for the last frame's (or, first, the config's own)."""
        if image is not None and (target is not None or obstacles is not None):
            raise ConfigError("replan: give a new camera image or new bitmaps (target, obstacles), not both")
        last = self._current.scene if self._current is not None else None
        if image is None and target is None and obstacles is None:
            return None
        for key, a in (("image", image), ("target", target), ("obstacles", obstacles)):
            if a is not None:
                _check_frame(key, a, None if last is None else last.shape)
        s = cfg.scene
        if image is not None:
            sc = dataclasses.replace(s, image=image, target_mask=None, obstacle_mask=None, polygons=None)
            return build_scene(dataclasses.replace(cfg, scene=sc))
        base = last if last is not None else build_scene(cfg)
        if last is None and (target is None or obstacles is None):  # the other bitmap is the config's
            _check_frame(
                "target" if obstacles is None else "obstacles",
                target if obstacles is None else obstacles,
                base.shape,
            )
        if target is None and last is not None:
            # the target, and so its focus points and excluded contour, as they were
            o = _mask(obstacles, "obstacles") & ~last.target
            return dataclasses.replace(last, obstacles=o, image=None, labels=None)
        sc = dataclasses.replace(
            s,
            image=None,
            polygons=None,
            target_mask=base.target if target is None else target,
            obstacle_mask=base.obstacles if obstacles is None else obstacles,
        )
        return build_scene(dataclasses.replace(cfg, scene=sc))

    def _frame_problem(
        self, cfg: Config, scene: Scene | None, stop: Callable[[], bool]
    ) -> tuple[GraspProblem | FrameView, bool]:
        """What the frame is checked (and searched) in, and whether it is the last frame's own.

        The last frame's problem when the scene is the same; a view of the
        frame's own collision grid over the last problem's fields when the
        start is given, the last result begins there and those fields
        provably hold where its grasps are measured (:func:`omplgrasp.tracking.fields_hold`);
        else the frame's problem, built whole.
        """
        last = self._current
        if last is None:  # the first frame: every check of plan()'s build
            if scene is not None:
                sc = dataclasses.replace(
                    cfg.scene,
                    image=None,
                    polygons=None,
                    target_mask=scene.target,
                    obstacle_mask=scene.obstacles,
                )
                cfg = dataclasses.replace(cfg, scene=sc)
            return build_problem(cfg, stop=stop), False
        explicit = cfg.start is not None and cfg.start[0] != "auto"
        if scene is None or _same_scene(scene, last.scene):
            if not explicit or same_q(cfg.start, last.start):
                return last, True
            if isinstance(last, FrameView):
                return problem_on(cfg, last.scene, last.gripper, stop=stop), False
            last.set_start(cfg.start)
            return last, False
        old, base = self.result, self._base
        if explicit and old is not None and old.solved and same_q(old.path[0], cfg.start):
            seeds_fixed = cfg.planner.name != "potential_bfs" or self._nearly_convex(base.scene.target)
            if seeds_fixed and fields_hold(base, scene, [g.q for g in old.grasps]):
                return FrameView(scene, base, tuple(cfg.start), checker=last.checker.updated(scene)), False
        return problem_on(cfg, scene, last.gripper, stop=stop), False

    # -- reuse --------------------------------------------------------------------
    def _reuse(
        self, problem: GraspProblem | FrameView, cfg: Config, t0: float, *, kept: bool
    ) -> PlanResult | str:
        """The last result, re-verified in ``problem``, or the code of why it does not hold."""
        old = self.result
        if old is None:
            return "first_frame"
        if not old.solved or len(old.path) == 0:
            return "no_solution"
        if problem.start is None or not same_q(old.path[0], problem.start):
            return "start_moved"
        best = old.grasps[0]
        if not same_q(old.path[-1], best.q):
            return "grasp_lost"  # not a path plan() makes; never reuse it
        check = problem.checker.check(best.q)
        if not (check.stable and problem.collider.is_free(best.q)):
            return "grasp_lost"
        if verify_path(problem, old.path) >= 0:
            return "path_blocked"
        frame = robot_frame(cfg, problem.scene)
        a = cfg.approach
        ap = pre_grasp(problem, frame, best.q, a.desired_distance, a.min_distance)
        if not _same_approach(ap, best, old.path):
            return "approach_changed"
        if kept:  # the very scene the last result was checked and measured in
            return _served(problem, cfg, frame, old, old.path, t0, "reused", kept=True)
        return _served(problem, cfg, frame, old, old.path, t0, "reused", first=(check, ap))

    # -- tracking and repair -------------------------------------------------------
    def _track(
        self, cfg: Config, scene: Scene | None, t0: float, stop: Callable[[], bool]
    ) -> tuple[tuple[FrameView, PlanResult, RigidMotion, RigidMotion, bool] | None, str | None]:
        """A frame whose target moved, served by carrying the last result with the
        target's motion (:meth:`_carry`) in a view of the frame's own collision grid,
        grasp checker and fields: ``(view, result, moved, step, reshaped)``, ``moved``
        the motion from the last searched frame, ``step`` the one from the last frame
        (the path's), ``reshaped`` whether no rigid motion explained the change; else
        None and the code of why not (None when the frame is not one to track: the
        target did not move, no last result, a start not given or not the last path's)."""
        last, old = self._current, self.result
        if scene is None or last is None or old is None or not old.solved or not len(old.path):
            return None, None
        explicit = cfg.start is not None and cfg.start[0] != "auto"
        if not explicit or not same_q(old.path[0], cfg.start) or self._base is None:
            return None, None
        if np.array_equal(scene.target, last.scene.target) or self._key is None:
            return None, None
        target, qs, before = self._key
        moved = estimate_motion(target, scene.target)  # from the last searched frame
        reshaped = moved is None
        if reshaped:  # no rigid motion explains it: a guess, as the target last moved, checked exactly
            moved = before.then(self._step)
        checker = last.checker.updated(scene)
        if not checker.collider.is_free(cfg.start):
            return None, None  # the full build says why
        narrowed = pipeline_class(cfg.planner.name).needs_graspable_contour
        # not narrowed when a target tracked since the last change of shape was nearly convex
        # (a jittered boundary may lower a moved target's solidity; a rigid motion does not)
        convex = self._track_convex or self._nearly_convex(scene.target)
        by = checker if narrowed and not convex else None
        fields = Fields.compute(scene, cfg.fields.connectivity, by, stop)
        view = FrameView(
            scene, self._base, tuple(cfg.start), fields=fields, checker=checker, weights=cfg.fields
        )
        step = before.inverse().then(moved)
        result = self._carry(view, cfg, t0, step, key=(qs, moved))
        if isinstance(result, str):
            return None, "shape_changed" if reshaped and result == "grasp_lost" else result
        self._track_convex = convex
        if reshaped:
            result.stats.update(replan="reshaped", tracked=False)
        return (view, result, moved, step, reshaped), None

    def _carry(
        self, problem: GraspProblem | FrameView, cfg: Config, t0: float, motion: RigidMotion, key=None
    ) -> PlanResult | str:
        """The last result moved with the target: its grasps carried and re-checked (closed
        again from a little wider when the carried one does not hold), its path routed
        to the carried grasp's pre-grasp in ``problem`` (:func:`omplgrasp.tracking.route`);
        or the code of why not.  ``motion`` moves the last frame's path; ``key = (qs,
        motion)``, the grasps of the last searched frame and their motion to this one,
        moves the grasps (by default the last result's grasps, by ``motion``): the
        estimate from that frame does not add up the errors of one frame's to the next."""
        old = self.result
        best = old.grasps[0]
        if not same_q(old.path[-1], best.q):
            return "grasp_lost"
        qs, carry = key if key is not None else ([g.q for g in old.grasps], motion)
        q0, q1 = carry.configuration(qs[0]), motion.configuration(best.q)
        check = regrasp(problem.checker, q0)
        if check is None and key is not None and q1 != q0:  # the last frame's grasp, carried one frame
            check = regrasp(problem.checker, q1)
        if check is None:
            return "grasp_lost"
        frame = robot_frame(cfg, problem.scene)
        a = cfg.approach
        ap = pre_grasp(problem, frame, check.q, a.desired_distance, a.min_distance)
        if ap is None:
            return "approach_changed"
        # the path's own approach, or its last state (a grasp reached without a straight approach)
        tail = 1 if best.approach is None else len(best.approach.tail(best.q))
        transits = [np.array(old.path[:-tail], float)]  # as it was, then its end moved with the target
        carried = carried_transit(old.path, tail, motion, problem.gripper.radius)
        if not np.array_equal(carried, transits[0]):
            transits.append(carried)
        routed = route(problem, transits, check.q, ap, np.random.default_rng([cfg.planner.seed, self.frames]))
        if routed is None:
            return "repair_failed"
        path, searched = routed
        moved = motion.angle != 0.0 or motion.shift != (0.0, 0.0)
        code = "repaired" if searched or not moved else "tracked"
        others = [carry.configuration(q) for q in qs[1:]]
        res = _served(problem, cfg, frame, old, path, t0, code, first=(check, ap), others=others)
        res.stats.update(tracked=moved, repaired=code == "repaired")
        return res


def _served(
    problem,
    cfg: Config,
    frame,
    old: PlanResult,
    path,
    t0: float,
    code: str,
    *,
    first=None,
    kept: bool = False,
    others=None,
) -> PlanResult:
    """A result served without a search: the grasp ``first = (check, approach)`` and the
    last result's other grasps (moved by ``motion``) that hold, re-measured in
    ``problem``; or, ``kept``, the last grasps as measured."""
    res = PlanResult(
        status=Status.EXACT_SOLUTION,
        planner=old.planner,
        scene=problem.scene.summary(),
        gripper=problem.gripper.as_dict(),
        start=problem.start,
        frame=frame.frame,
        robot=frame.tool.as_dict(),
    )
    res.gripper.update(min_overlap=problem.checker.min_overlap, friction=problem.checker.friction)
    if kept:
        res.grasps = [g for g in old.grasps if _holds(problem, g.q)]
    else:
        a = cfg.approach
        model = QualityModel.configured(problem.checker, cfg.quality, cfg.planner.seed)
        check, ap = first
        grasps = [make_grasp(problem, check, model.measure(check), frame, ap, cfg)]
        for q in [g.q for g in old.grasps[1:]] if others is None else others:
            other = problem.checker.check(q)
            if other.stable and problem.collider.is_free(q):
                ap_g = pre_grasp(problem, frame, q, a.desired_distance, a.min_distance)
                grasps.append(make_grasp(problem, other, model.measure(other), frame, ap_g, cfg))
        grasps[1:] = sorted(grasps[1:], key=lambda g: rank_key(g, cfg.quality.rank))
        res.grasps = grasps
    res.path = np.array(path, float)
    elapsed = time.perf_counter() - t0
    own = isinstance(problem, GraspProblem) or not problem.fields_borrowed
    res.stats = {
        "time_s": elapsed,
        "fields_s": problem.fields.time_s if own and not kept else 0.0,
        "first_grasp_s": elapsed,
        "reused": code == "reused",
        "tracked": False,
        "repaired": False,
        "replan": code,
    }
    return res


def _holds(problem: GraspProblem, q) -> bool:
    check = problem.checker.check(q)
    return bool(check.stable and problem.collider.is_free(q))


def _same_approach(ap, best, path: np.ndarray) -> bool:
    """Whether the frame's straight approach of the best grasp is the one the path ends with."""
    if ap is None or best.approach is None:
        return ap is None and best.approach is None
    tail = ap.tail(best.q)
    if not same_q(ap.pre_grasp, best.approach.pre_grasp) or len(path) < len(tail):
        return False
    return all(same_q(a, b) for a, b in zip(path[-len(tail) :], tail))


def _same_scene(a: Scene, b: Scene) -> bool:
    return (
        a.shape == b.shape
        and a.resolution_m == b.resolution_m
        and tuple(a.focus_points) == tuple(b.focus_points)
        and np.array_equal(a.target, b.target)
        and np.array_equal(a.obstacles, b.obstacles)
        and np.array_equal(a.excluded, b.excluded)
    )


def _mask(a: np.ndarray, key: str) -> np.ndarray:
    """A bitmap as :meth:`omplgrasp.scene.Scene.from_masks` reads it: non-zero = occupied."""
    if a.ndim == 3 and a.shape[2] == 4 and a[:, :, 3].min() != a[:, :, 3].max():
        a = a[:, :, 3]
    if a.ndim == 3:
        a = a.any(axis=2)
    return a != 0


def _check_frame(key: str, a, shape: tuple[int, int] | None) -> None:
    if not isinstance(a, np.ndarray):
        raise ConfigError(f"replan: {key} is a {type(a).__name__}; give an array (H, W) or (H, W, 3 | 4)")
    problem = array_problem(a)
    if problem is not None:
        raise ConfigError(f"replan: {key}: {problem}")
    if shape is not None and tuple(a.shape[:2]) != tuple(shape):
        raise SceneError(
            f"replan: {key} is {a.shape[1]}x{a.shape[0]}, the first frame {shape[1]}x{shape[0]}; "
            "frames of another size need a new Replanner"
        )


def _start(q) -> tuple[float, float, float, float]:
    try:
        out = tuple(float(v) for v in q)
    except (TypeError, ValueError):
        raise ConfigError(f"replan: start {q!r} must be [x, y, theta, d], four numbers") from None
    if len(out) != 4 or not all(math.isfinite(v) for v in out):
        raise ConfigError(f"replan: start {list(q)!r} must be four finite numbers [x, y, theta, d]")
    return out
