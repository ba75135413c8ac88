"""``plan_all(cfg)``: grasp every object of the scene in turn.

The objects are the segmentation's connected components (``scene.image``),
the target and the connected components of the obstacle mask
(``scene.target_mask``), or the target and each obstacle polygon
(``scene.polygons``).  Each plan is :func:`omplgrasp.plan.plan` of one
object among the objects still there, from where the previous pick's
post-grasp retreat ended; a picked object leaves the scene.

The pick order is greedy: next is a reachable object whose grasp ranks best
(``quality.rank``, as :func:`omplgrasp.plan.plan` ranks grasps).  Taking an
object out only frees cells, so a grasp that was collision-free stays so and
a score once earned stays a fair estimate; only the path from the new start
must be planned again.  Hence:

1. every object is planned once, from the config's start, to score it;
2. the best-scored object is planned again from the current start with the
   picked objects gone (the first pick needs no second plan) and picked if
   that plan has a grasp; otherwise the next best is tried;
3. after each pick, the objects whose last plan found no grasp and that lie
   within reach of a grasp of the picked one are planned again (a neighbour
   taken out may have freed them);
4. when no object left has a grasp, those not planned since the last pick
   are planned again (a path may have opened); it stops when every object
   is picked, or when every object left was planned from the current start
   without a grasp.

Each plan takes the planner's ``pick_params``
(:class:`omplgrasp.planners.GraspPlanner`) unless the config sets them: the
paper's planner turns to the grasp lattice over the whole target after 3000
expansions without a grasp (``join_after``), for on objects whose contacts
keep failing the stability test (round, frictionless) the lattice gives one
sooner.  Each plan stops as ``planner.stop`` says: by default ``converged``,
so that a pick is a grasp near the object's focus point, not the first rim
pinch the search meets (``first`` is quicker).  Every plan keeps
``planner.time_limit``, and its randomness is seeded by ``planner.seed``:
the same picks in every run.
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any, TypedDict

import cv2
import numpy as np

from . import __version__
from .approach import DISTANCES
from .build import grid_config, robot_frame
from .collision import GridCollider
from .config import Config
from .frames import RobotFrame
from .ompl.log import quiet_ompl
from .plan import Grasp, PlanResult, as_config, plan, rank_key
from .planners import pipeline_class
from .problem import build_gripper, build_problem, build_scene
from .scene import Scene, as_geometry, rasterize
from .warmup import guided_config, warmup

__all__ = ["PickEntry", "PickResult", "PickStats", "SceneObject", "plan_all", "retreat_end", "scene_objects"]

SCHEMA = "omplgrasp.pick/1"

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class SceneObject:
    """One object of a scene.

    Attributes
    ----------
    label : int
        The segmentation's label (``scene.image``); else 1 for the target, and
        2, 3, ... for the obstacle mask's components in turn, or ``i + 2`` for
        ``scene.polygons.obstacles[i]``.
    source : str
        Where it comes from in the config, e.g. ``"scene.polygons.obstacles[2]"``.
    mask : (H, W) bool array
        Its cells.
    """

    label: int
    source: str
    mask: np.ndarray = field(repr=False)


@dataclass
class PickEntry:
    """One object's outcome: its pick, or the last plan that found no grasp of it.

    Attributes
    ----------
    label, source
        The object's (:class:`SceneObject`).
    result : PlanResult
        The plan it was picked by or, when not picked, the last plan of it
        (its ``status`` and ``reason`` say why it found no grasp).
    order : int or None
        The pick order, from 1; None when not picked.
    retreat : tuple of 4 floats or None
        ``(x, y, theta, d)`` (cells, radians) where the next plan starts: the
        end of the grasp's post-grasp retreat; None when not picked or
        nothing is left.
    attempts : int
        Plans made of this object.
    """

    label: int
    source: str
    result: PlanResult
    order: int | None = None
    #: ``(x, y, theta, d)`` (cells, radians) where the next plan starts: the end of
    #: the grasp's post-grasp retreat; None when not picked or nothing is left
    retreat: tuple[float, float, float, float] | None = None
    #: plans made of this object
    attempts: int = 0

    @property
    def picked(self) -> bool:
        """Whether the object was picked (``order`` is not None)."""
        return self.order is not None

    def to_dict(self) -> dict[str, Any]:
        """The entry as an object record of the ``omplgrasp.pick/1`` document.

        Returns
        -------
        dict
            ``label``, ``source``, ``order``, ``attempts``, ``retreat`` and
            ``result`` (:meth:`omplgrasp.plan.PlanResult.to_dict`).
        """
        return {
            "label": self.label,
            "source": self.source,
            "order": self.order,
            "attempts": self.attempts,
            "retreat": None if self.retreat is None else [float(v) for v in self.retreat],
            "result": self.result.to_dict(),
        }


class PickStats(TypedDict):
    """``PickResult.stats`` (a plain dict, as the JSON's ``stats``)."""

    time_s: float  #: everything, seconds
    plans: int  #: plans made
    warmup_s: float  #: loading the compiled kernels, before the clock (seconds)


@dataclass
class PickResult:
    """The outcome of :func:`plan_all`; ``to_json()`` gives the ``omplgrasp.pick/1`` document.

    Attributes
    ----------
    objects : list of PickEntry
        The picked objects in pick order, then those left (by label).
    start : tuple of 4 floats
        The first plan's start ``(x, y, theta, d)``.
    stats : dict
        ``time_s``, ``plans`` and ``warmup_s`` (:func:`plan_all`).
    """

    objects: list[PickEntry]
    start: tuple[float, float, float, float]
    stats: PickStats = field(default_factory=lambda: PickStats(time_s=0.0, plans=0, warmup_s=0.0))

    @property
    def picks(self) -> list[PickEntry]:
        """The picked objects, in pick order."""
        return [e for e in self.objects if e.picked]

    @property
    def complete(self) -> bool:
        """Every object was picked."""
        return all(e.picked for e in self.objects)

    def to_dict(self) -> dict[str, Any]:
        """The ``omplgrasp.pick/1`` document as a mapping.

        Returns
        -------
        dict
            ``schema``, ``complete``, ``picked`` (a count), ``start``,
            ``objects`` (:meth:`PickEntry.to_dict`), ``stats`` and ``version``.
        """
        return {
            "schema": SCHEMA,
            "complete": self.complete,
            "picked": len(self.picks),
            "start": [float(v) for v in self.start],
            "objects": [e.to_dict() for e in self.objects],
            "stats": dict(self.stats),
            "version": __version__,
        }

    def to_json(self, indent: int | None = 2) -> str:
        """The ``omplgrasp.pick/1`` document as JSON text.

        Parameters
        ----------
        indent : int or None
            As for :func:`json.dumps`; None writes one line.

        Returns
        -------
        str
            :meth:`to_dict` as JSON.
        """
        return json.dumps(self.to_dict(), indent=indent)


def scene_objects(cfg: Config, scene: Scene) -> list[SceneObject]:
    """The objects of a config's scene (see :class:`SceneObject`).

    Parameters
    ----------
    cfg : Config
        The config; its ``scene`` section says where the objects come from.
    scene : Scene
        :func:`omplgrasp.problem.build_scene` of ``cfg``.

    Returns
    -------
    list of SceneObject
        By label.  Obstacle polygons with no cell of their own (off the grid,
        or under the target) are left out.
    """
    s = cfg.scene
    if scene.labels is not None:
        return [
            SceneObject(k, f"scene.image label {k}", scene.labels == k)
            for k in range(1, scene.labels.max() + 1)
        ]
    objects = [
        SceneObject(1, "scene.target_mask" if s.polygons is None else "scene.polygons.target", scene.target)
    ]
    if s.polygons is None:  # obstacle masks: their connected components, as the segmentation's
        n, labels = cv2.connectedComponents(scene.obstacles.astype(np.uint8), connectivity=8)
        objects += [
            SceneObject(k + 1, f"scene.obstacle_mask component {k}", labels == k) for k in range(1, n)
        ]
        return objects
    for i, polygon in enumerate(s.polygons["obstacles"]):
        key = f"scene.polygons.obstacles[{i}]"
        cells = rasterize(as_geometry(polygon, key, s.polygons["scale"]), scene.shape) & ~scene.target
        if cells.any():
            objects.append(SceneObject(i + 2, key, cells))
    return objects


def plan_all(
    cfg: Config | Mapping[str, Any] | str | os.PathLike, *, progress: Callable[[str], None] | None = None
) -> PickResult:
    """Grasp every object of the scene in turn (see the module docstring).

    Parameters
    ----------
    cfg : Config, mapping or path
        As for :func:`omplgrasp.plan.plan`.  The start (the first plan's),
        ``planner`` (each plan within ``planner.time_limit`` seconds),
        ``quality.rank`` (the pick order), ``scene.focus`` (its points on an
        object; else the object's centroid) and ``scene.exclude_contour`` (on
        every object) apply to every plan.
    progress : callable, optional
        Called with a line of text per plan and per pick; by default the
        lines are ``INFO`` records of the ``omplgrasp.pick`` logger (each
        plan's own lines are ``DEBUG`` ones).

    Returns
    -------
    PickResult
        ``stats``: ``time_s`` (everything), ``plans`` (how many were made)
        and ``warmup_s`` (loading the compiled kernels, before the clock).

    Raises
    ------
    OmplgraspError
        Bad input (the config, the start), as for :func:`omplgrasp.plan.plan`.

    Examples
    --------
    >>> picks = plan_all("configs/paper_fig3_far.yaml")  # doctest: +SKIP
    >>> [(e.order, e.label) for e in picks.picks]  # doctest: +SKIP
    """
    cfg = as_config(cfg)
    own = pipeline_class(cfg.planner.name).pick_params
    if own:
        cfg = cfg.with_planner(cfg.planner.name, params={**own, **cfg.planner.params})
    with quiet_ompl():
        warm = warmup(guided_config(cfg))
        t0 = time.perf_counter()
        picking = _Picking(cfg, progress or log.info)
        picking.run()
    elapsed = time.perf_counter() - t0
    entries = picking.entries
    done = sorted((e for e in entries if e.picked), key=lambda e: e.order or 0)
    left = sorted((e for e in entries if not e.picked), key=lambda e: e.label)
    plans = sum(e.attempts for e in entries)
    picking.say(f"picked {len(done)} of {len(entries)} object(s) in {elapsed:.2f} s ({plans} plans)")
    stats = PickStats(time_s=elapsed, plans=plans, warmup_s=warm)
    return PickResult(done + left, picking.first_start, stats)


class _Picking:
    """The state of :func:`plan_all`: the objects, the latest plan of each, the
    objects left and the current start."""

    def __init__(self, cfg: Config, say: Callable[[str], None]):
        self.cfg, self.say = cfg, say
        scene = build_scene(cfg)
        cfg = self.cfg = grid_config(cfg, scene)  # a rectified scene's grid: its masks are not warped again
        self.objects = scene_objects(cfg, scene)
        start = cfg.start
        if start is not None and start[0] == "auto":
            start = build_problem(cfg).start  # resolved once, for the first plan
        self.start = self.first_start = start
        self.gripper = build_gripper(cfg)
        self.frame = robot_frame(cfg, scene)
        self.entries: list[PickEntry] = []
        self.left = list(range(len(self.objects)))
        self.picked = 0
        #: the number of picks made when each object was last planned
        self.planned_at = [-1] * len(self.objects)

    def run(self) -> None:
        cfg = self.cfg
        self.say(
            f"{len(self.objects)} object(s); planner {cfg.planner.name}, "
            f"up to {cfg.planner.time_limit:g} s a plan"
        )
        self.entries = [
            PickEntry(o.label, o.source, self.plan(k), attempts=1) for k, o in enumerate(self.objects)
        ]
        while self.left:
            ready = [k for k in self.left if self.entries[k].result.solved]
            if not ready:
                stale = [k for k in self.left if self.planned_at[k] < self.picked]
                if not stale:
                    return  # every object left was planned from the current start, without a grasp
                for k in stale:
                    self.attempt(k)
                continue
            k = min(ready, key=lambda k: _score(self.entries[k].result, cfg.quality.rank))
            if self.planned_at[k] < self.picked and not self.attempt(k):
                continue
            self.pick(k)
            near = self.near(k)
            for j in self.left:
                if not self.entries[j].result.solved and near(j):
                    self.attempt(j)

    def near(self, k: int) -> Callable[[int], bool]:
        """Whether an object lies within reach of a footprint that touches object ``k``.

        Every cell of a gripper's footprint lies within its diameter (``2
        gripper.radius``) of the cell it touches: taking ``k`` out can free a
        grasp of another object only within that reach.
        """
        away = cv2.distanceTransform((~self.objects[k].mask).astype(np.uint8), cv2.DIST_L2, 5)
        reach = 2.0 * self.gripper.radius + 2.0  # cells; the 2 covers the contact cell and rounding
        return lambda j: bool(away[self.objects[j].mask].min() <= reach)

    def attempt(self, k: int) -> bool:
        """Plan object ``k`` again; True when the plan has a grasp."""
        entry = self.entries[k]
        entry.result = self.plan(k)
        entry.attempts += 1
        return entry.result.solved

    def plan(self, k: int) -> PlanResult:
        """A plan of object ``k`` from the current start among the objects left."""
        obj = self.objects[k]
        res = plan(_object_config(self.cfg, self.objects, k, self.left, self.start), progress=log.debug)
        res.model = None  # every plan is kept: not its grids and fields
        self.planned_at[k] = self.picked
        found = f", best focus distance {res.grasps[0].focus_distance:g} cells" if res.grasps else ""
        self.say(f"object {obj.label} ({obj.source}): {res.status}{found} ({res.stats['time_s']:.2f} s)")
        return res

    def pick(self, k: int) -> None:
        """Take object ``k`` out; the next plan starts where its grasp's retreat ends."""
        self.left.remove(k)
        self.picked += 1
        entry = self.entries[k]
        entry.order = self.picked
        if self.left:  # the objects left as one mask: free is free, whatever is target or obstacle
            rest = Scene.from_masks(np.logical_or.reduce([self.objects[j].mask for j in self.left]))
            entry.retreat = retreat_end(GridCollider(rest, self.gripper), self.frame, entry.result.grasps[0])
            self.start = entry.retreat
        self.say(f"pick {self.picked}: object {entry.label} ({entry.source})")


def _score(result: PlanResult, rank: str) -> tuple:
    """The sort key of a plan's best grasp: ``quality.rank``'s (:func:`omplgrasp.plan.rank_key`),
    then the focus distance (cells)."""
    best = result.grasps[0]
    return (*rank_key(best, rank), best.focus_distance)


def _object_config(cfg: Config, objects: list[SceneObject], k: int, present, start) -> Config:
    """``cfg`` for a plan of object ``k`` among the objects ``present`` (indices), from ``start``."""
    target = objects[k].mask
    others = np.zeros_like(target)
    for j in present:
        if j != k:
            others |= objects[j].mask
    focus = cfg.scene.focus
    if focus != "centroid":
        h, w = target.shape
        focus = [
            (x, y) for x, y in focus if 0 <= round(y) < h and 0 <= round(x) < w and target[round(y), round(x)]
        ] or "centroid"
    scene = replace(
        cfg.scene, image=None, polygons=None, target_mask=target, obstacle_mask=others, focus=focus
    )
    return replace(cfg, scene=scene, start=start)


def retreat_end(collider: GridCollider, frame: RobotFrame, grasp: Grasp) -> tuple[float, float, float, float]:
    """Where the post-grasp retreat of ``grasp`` ends.

    The grasp's centre moved back along its approach axis by the retreat's
    desired distance (metres of ``frame``), or less down to its minimum
    distance where that is not free, at the grasp's opening; the straight
    motion there is free.  Else the grasp's pre-grasp (free before the object
    left, hence after), or else the grasp itself (no pre-grasp records, or a
    ``top_down`` tool of ``frame``, which retreats straight up).

    Parameters
    ----------
    collider : GridCollider
        The footprint tests of the scene the grasped object has left.
    frame : RobotFrame
        The frame whose metres the retreat's distances are in.
    grasp : Grasp
        A grasp of a result, with its ``approach`` and ``retreat`` records.

    Returns
    -------
    tuple of 4 floats
        The configuration ``(x, y, theta, d)`` (cells, radians).
    """
    if grasp.approach is None or frame.tool.top_down:
        return tuple(float(v) for v in grasp.q)
    x, y, theta, d = (float(v) for v in grasp.q)
    v = np.array([-math.sin(theta), math.cos(theta)])
    metres_per_cell = float(np.linalg.norm(frame.jacobian(x, y) @ v))
    desired, least = grasp.retreat
    q = np.array([x, y, theta, d])
    for dist in np.linspace(desired, least, DISTANCES) if desired > least else [desired]:
        back = dist / metres_per_cell
        end = np.array([x - back * v[0], y - back * v[1], theta, d])
        if collider.is_free(end) and collider.motion_free(q, end)[0]:
            return tuple(float(c) for c in end)
    return grasp.approach.pre_grasp
