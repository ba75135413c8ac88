"""The best-grasp phase of the paper's planner: the best grasps, not the first ones near it.

After its first grasp (or after a stretch of search without one), the search
enumerates the stable grasps of a lattice over the whole target
(:func:`omplgrasp.candidates.enumerate_lattice`) and joins those nearer the
focus point than its best grasp to its tree by free motions, best first.  A
search that has found no grasp itself also gets RRT-Connect (seeded, of a
counted budget: :mod:`omplgrasp.planners.connect`) from the start to the
lattice's pre-grasps, and a lattice without any grasp ends it
(``exhausted``, not a proof).  :class:`BestGraspPhase` is a collaborator of
the search (:class:`~omplgrasp.planners.search.GraspSearch`): it reads the
search's context and reaches the search through :class:`SearchHost`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from ..candidates import REGULAR_ORIENTATIONS, enumerate_lattice, lattice_size, regular_orientations
from ..feasibility import MAX_POSES
from ..ompl.space import motion_distances
from .base import FoundGrasp
from .connect import rrt_connect
from .context import SearchContext, SearchCounters, SearchTree

__all__ = ["BestGraspPhase", "SearchHost"]

#: The best-grasp phase's lattice has at most this many poses (as the up-front "too wide" test's).
BEST_POSES = MAX_POSES
#: Tree nodes nearest a pre-grasp tried as the start of its joining motion.
JOIN_NEIGHBOURS = 8
#: Pre-grasps (the best ones) that RRT-Connect is given first, before the others.
CONNECT_FIRST = 8
#: Rounds of RRT-Connect of a search without a grasp (each for better pre-grasps than the last).
CONNECT_ROUNDS = 3
#: The stream of the rescue's generator, beside the seed (the random walks draw from numba's).
CONNECT_STREAM = 0x636F6E6E
#: Poses backed off from a pre-grasp (half finger lengths) tried as its entry from the tree.
JOIN_BACKOFFS = 4


class SearchHost(Protocol):
    """What the phase uses of its search (:class:`~omplgrasp.planners.search.GraspSearch`)."""

    q0: np.ndarray
    tree: SearchTree
    counters: SearchCounters
    #: the grasps kept, in the order they were kept
    kept: list[FoundGrasp]

    def add(self, q: Any, parent: int, vg: float | None = None, near: float | None = None) -> int: ...

    def record_grasp(self, gnode: int, info: Any, vf: float | None = None) -> None: ...

    def trim_grasps(self) -> None: ...

    def motion_free(self, q1: np.ndarray, q2: np.ndarray) -> bool: ...


class BestGraspPhase:
    """The best-grasp phase of one run of a search: the lattice's grasps and which joined.

    Parameters
    ----------
    context : SearchContext
        The search's context.
    host : SearchHost
        The search: its tree, grasps and counters, and how it adds nodes and
        keeps grasps.
    """

    def __init__(self, context: SearchContext, host: SearchHost):
        self.ctx = context
        self.host = host
        #: the lattice's grasps, ranked (None: not made yet, or cut short)
        self.candidates: list | None = None
        #: that lattice has at least 36 orientations
        self.full = False
        #: that lattice kept only the poses near the start's component (the guide's goals)
        self.near_start = False
        #: what that lattice covered, in words
        self.description = ""
        #: indices of the candidates joined to the tree
        self.joined: set[int] = set()
        #: RRT-Connect's generator (the rescue's): seeded by the search's seed, apart from the random walks'
        self.rng = np.random.default_rng([int(context.settings.seed), CONNECT_STREAM])

    def enumeration(
        self,
        ptc: Callable[[], bool],
        keep: Callable[[np.ndarray], np.ndarray] | None = None,
        openings: int = 3,
        refine: bool = True,
    ) -> list:
        """The stable grasps of a lattice over the whole target, ranked by focus
        distance (made once per run).

        72 orientations and 1-cell lines, fewer orientations for targets whose
        lattice would pass :data:`BEST_POSES`.  A lattice without a grasp (a
        small round target holds few) is refined, twice the orientations and
        half the spacing, while the finer one stays within :data:`BEST_POSES`.
        ``keep`` and ``openings`` (the first call's) pick the poses tried and the
        pre-grasp openings per centre (:func:`enumerate_lattice`); ``refine`` False:
        no finer lattice.  Empty when ``ptc`` cut it short (:attr:`candidates` stays None).

        Guided (``potential: navigation`` or ``combined``: the enumeration gives the
        navigation function its goals) it covers more: the regular orientations of
        :func:`~omplgrasp.candidates.regular_orientations` (a finger turns by at most
        a cell over the target; 36 to ``nav_goal_orientations``), the target's face-aligned ones and
        the tight-fit centres, passing by the poses with nothing between the fingers
        (``faces``, ``tight``, ``prune``).  ``potential: paper`` keeps the
        paper's lattice.
        """
        if self.candidates is None:
            checker = self.ctx.checker
            guided = self.ctx.settings.potential != "paper"
            most = int(self.ctx.settings.nav_goal_orientations)
            fewest = REGULAR_ORIENTATIONS[0]
            orientations = regular_orientations(checker, bounds=(fewest, most)) if guided else 72
            spacing = 1.0
            size = lattice_size(
                checker, orientations=1, spacing=spacing, openings=openings
            )  # per orientation
            while orientations > 4 and orientations * size > BEST_POSES:
                orientations //= 2
            self.full = orientations >= 36
            while True:
                enum = enumerate_lattice(
                    checker,
                    self.ctx.potential.focus,
                    orientations=orientations,
                    spacing=spacing,
                    openings=openings,
                    stop=ptc,
                    keep=keep,
                    faces=guided,
                    tight=guided,
                    prune=guided,
                )
                if not enum.complete:
                    return []  # cut short by the termination condition: the search ends anyway
                finer = lattice_size(
                    checker, orientations=2 * orientations, spacing=spacing / 2, openings=openings
                )
                if enum.candidates or finer > BEST_POSES or enum.poses == 0 or not refine:
                    break  # (no pose kept near the start: not worth a finer lattice)
                orientations, spacing = 2 * orientations, spacing / 2
            self.candidates = enum.candidates
            self.near_start = keep is not None
            self.description = enum.describe()
            self.host.counters.best_candidates = len(enum.candidates)
        return self.candidates

    @property
    def exhausted(self) -> bool:
        """The lattice over the whole target (at least 36 orientations) holds no stable grasp."""
        return self.candidates is not None and not self.candidates and self.full and not self.near_start

    def whole_target(self) -> None:
        """Forget a lattice kept near the start's component: the next :meth:`enumeration`
        covers the whole target (the rescue's, when the guide joined no goal to the start)."""
        if self.near_start:
            self.candidates, self.joined, self.near_start = None, set(), False

    def run(self, ptc: Callable[[], bool], *, rescue: bool = False) -> None:
        """The best-grasp phase: join the lattice's grasps nearer the focus point
        than the best grasp found (all of them before the first) to the tree.

        They are tried best first, at most ``best_tries`` per call, each once
        it has joined; one that does not join now may later, from a larger tree.
        With ``rescue`` (the search has found no grasp itself) RRT-Connect from
        the start then reaches for the pre-grasps that did not join.
        """
        s, host, counters = self.ctx.settings, self.host, self.host.counters
        cands = self.enumeration(ptc)
        best = min((g.focus_distance for g in host.kept), default=math.inf)
        todo = [i for i, c in enumerate(cands) if i not in self.joined and c.focus_distance < best]
        todo = todo[: s.best_tries]
        if not todo:
            return
        near = self._tree_index()
        for i in todo:
            if ptc():
                break
            if len(host.kept) >= s.max_grasps and cands[i].focus_distance >= self._worst():
                break
            counters.best_tried += 1
            if self.join(cands[i], near):
                self.joined.add(i)
                counters.best_joined += 1
        if rescue and s.connect_samples > 0:
            # the search has found no grasp itself: RRT-Connect from the start,
            # the best few pre-grasps first (it returns the first one it reaches), then the
            # others; then again for those better than the one reached
            rest = [cands[i] for i in todo if i not in self.joined]
            for _ in range(CONNECT_ROUNDS):
                best = min((g.focus_distance for g in host.kept), default=math.inf)
                better = [c for c in rest if c.focus_distance < best]
                if not better or ptc():
                    break
                first, others = better[:CONNECT_FIRST], better[CONNECT_FIRST:]
                half = max(1, s.connect_samples // 2)
                if not self.connect(first, ptc, half) and not self.connect(others, ptc, half):
                    break
        host.trim_grasps()  # better grasps replace the worst ones past max_grasps

    def connect(self, cands: list, ptc: Callable[[], bool], samples: int) -> bool:
        """Reach the pre-grasps of ``cands`` from the start with RRT-Connect (all of
        them goals at once, ``samples`` random samples at most) and join the grasp
        reached, as the two-phase pipeline's approach would (for a search that
        has found no grasp).  Its generator is the run's own, seeded by
        ``seed`` (:func:`omplgrasp.planners.connect.rrt_connect`): the same in
        every run and process."""
        cands = cands[: self.ctx.settings.best_tries]
        if not cands:
            return False
        host = self.host
        host.counters.connects += 1
        gripper, (h, w) = self.ctx.gripper, self.ctx.potential.focus.shape
        found = rrt_connect(
            host.q0,
            [c.pregrasp for c in cands],
            is_free=self.ctx.collider.is_free,
            motion_free=host.motion_free,
            low=(0.0, 0.0, -math.pi, gripper.min_opening),
            high=(w - 1.0, h - 1.0, math.pi, gripper.max_opening),
            yaw_weight=self.ctx.radius,
            rng=self.rng,
            samples=samples,
            stop=ptc,
        )
        if found is None:
            return False
        path, reached = found
        cand = cands[reached]
        chain = np.vstack([path[:-1], [cand.pregrasp], [cand.q]])
        chain = np.ascontiguousarray(chain)
        if self.ctx.collider.path_free(chain) >= 0:
            return False
        node = 0  # the root: the search tree's start
        for q in chain[1:-1]:
            node = host.add(q, node)
        host.record_grasp(host.add(chain[-1], node), cand.grasp)
        host.counters.best_joined += 1
        return True

    def _worst(self) -> float:
        return max(g.focus_distance for g in self.host.kept)

    def _tree_index(self):
        """The tree's nodes near the target (border distance within ``far_distance``),
        with a k-d tree of their positions."""
        from scipy.spatial import cKDTree  # scipy.spatial: when the phase runs

        tree = self.host.tree
        n = tree.n
        nodes = np.flatnonzero(tree.near[:n] <= self.ctx.settings.far_distance)
        if len(nodes) == 0:
            nodes = np.arange(n)
        return nodes, cKDTree(tree.q[nodes, :2])

    def join(self, cand, index) -> bool:
        """Join a grasp and its pre-grasp to the tree by free motions; True if it joined.

        The pre-grasp, or a pose backed off from it along the approach axis
        (up to :data:`JOIN_BACKOFFS` half finger lengths, reached from it by one
        straight free motion), is reached from one of the :data:`JOIN_NEIGHBOURS`
        tree nodes nearest it (footprint travel) among the nearest in position.
        """
        host = self.host
        pre = np.asarray(cand.pregrasp, float)
        q = np.asarray(cand.q, float)
        if not host.motion_free(pre, q):
            return False
        nodes, kd = index
        step = 0.5 * self.ctx.gripper.finger_length
        away = np.array([math.sin(pre[2]), -math.cos(pre[2]), 0.0, 0.0]) * step  # -v: back, palm first
        for k in range(JOIN_BACKOFFS + 1):
            entry = pre + k * away
            if k and not (self.ctx.collider.is_free(entry) and host.motion_free(entry, pre)):
                break
            start = self._nearest_joinable(entry, nodes, kd)
            if start is not None:
                node = host.add(entry, start)
                if k:
                    node = host.add(pre, node)
                host.record_grasp(host.add(q, node), cand.grasp)
                return True
        return False

    def _nearest_joinable(self, target: np.ndarray, nodes, kd) -> int | None:
        """A tree node near ``target`` with a free motion to it, or None."""
        tree = self.host.tree
        k = min(len(nodes), 4 * JOIN_NEIGHBOURS)
        _, idx = kd.query(target[:2], k=k)
        near = nodes[np.atleast_1d(idx)]
        dist = motion_distances(tree.q[near], target, self.ctx.radius)
        for i in near[np.argsort(dist)[:JOIN_NEIGHBOURS]]:
            if self.host.motion_free(tree.q[i], target):
                return int(i)
        return None
