"""The navigation guide of the paper's search (``planner.params.potential: navigation``
or ``combined``): the search builds a navigation function (:mod:`omplgrasp.navigation`)
to the pre-grasps of the whole-target enumeration, is led by it (``Vg`` breaking its
ties), joins a goal cell's grasps when it reaches one, and stops at the best grasp the
function reaches.  :class:`NavigationGuide` is a collaborator of the search
(:class:`~omplgrasp.planners.search.GraspSearch`), as
:class:`~omplgrasp.planners.best_grasp.BestGraspPhase` is: it owns the navigation
function and says what it means; the search follows.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable, Iterable, Iterator
from typing import Any

import numpy as np

from ..navcells import near_any
from ..navigation import Navigation, build_navigation, free_cells
from ..potential import ControlField, nav_goal_at
from .base import FoundGrasp
from .best_grasp import BestGraspPhase
from .context import SearchContext

__all__ = ["NavigationGuide", "NAV_SLACK", "RANK_TOL", "DESCENT_TESTS", "DESCENT_TESTS_MIN", "cells_next_to"]

#: The guide's wave ends this many cells beyond the start (the cells farther from every
#: goal than the start by more stay unreached: the descent never climbs that far).
NAV_SLACK = 16

#: A descent (:meth:`NavigationGuide.descent`) makes at most this many motion tests per
#: cell of its start's distance to the goal, plus :data:`DESCENT_TESTS_MIN`.
DESCENT_TESTS = 8
DESCENT_TESTS_MIN = 64

#: With ``quality.rank``: a kept grasp whose key is within this fraction of the best
#: reachable one's (say, ``epsilon`` at least 0.9 of its) ends the search.
RANK_TOL = 0.1


def cells_next_to(c: tuple[int, int, int], shape: tuple[int, ...]) -> Iterator[tuple[int, int, int]]:
    """The bitmap's cells next to ``c`` = ``(k, j, i)`` in x, y and theta (theta wrapping)."""
    k, j, i = c
    kk, hh, ww = shape
    for j2, i2 in ((j, i - 1), (j, i + 1), (j - 1, i), (j + 1, i)):
        if 0 <= j2 < hh and 0 <= i2 < ww:
            yield k, j2, i2
    yield (k + 1) % kk, j, i
    yield (k - 1) % kk, j, i


class NavigationGuide:
    """The navigation guide of one run of a search.

    Parameters
    ----------
    context : SearchContext
        The search's context.
    phase : BestGraspPhase
        The run's best-grasp phase: its enumeration gives the goals, and the
        grasps it joined are not joined again.
    q0 : (4,) array
        The run's start.
    rank : callable, optional
        ``quality.rank``'s measure (:meth:`GraspPlanner.grasp_rank
        <omplgrasp.planners.base.GraspPlanner.grasp_rank>`: stable grasps' tests -> keys,
        lower is better): the goals are seeded by it, focus distance breaking ties, and
        :meth:`reached` compares by it; None: by focus distance alone.
    """

    def __init__(
        self, context: SearchContext, phase: BestGraspPhase, q0: np.ndarray, rank: Callable | None = None
    ):
        self.ctx = context
        self.phase = phase
        self.q0 = q0
        #: the navigation function, once built, and the rank score of the best goal it
        #: joins to the start (None: none, or no guide)
        self.nav: Navigation | None = None
        self.best: float | None = None
        area = float(context.checker.scene.target.sum())
        #: grasps this near the best reachable one (focus distance, cells) end the search
        self.tol = max(3.0, 0.1 * np.sqrt(area / np.pi))
        self.rank = rank
        #: the rank key of the best goal joined to the start (None: none, or no ``rank``)
        self.best_key: float | None = None
        self._keys: dict[tuple, float] = {}  # the kept grasps' keys, by configuration
        #: ``combined``: the guide is built at the first local minimum or grasp
        self.pending = context.settings.potential == "combined"

    def build(self, ptc: Callable[[], bool]) -> bool:
        """Build the navigation function to the enumeration's pre-grasps (:attr:`nav`)
        and find the best goal it joins to the start (:attr:`best`).  False when
        ``ptc`` cut the enumeration short."""
        scene, s = self.ctx.checker.scene, self.ctx.settings
        occupied = scene.target | scene.obstacles
        space = free_cells(
            occupied,
            self.ctx.gripper,
            orientations=int(s.nav_orientations),
            cell=int(s.nav_cell),
            whole_cells=bool(s.nav_whole_cells),
        )
        # only pre-grasps next to the start's component can be goals: the others are not tried
        component = space.component(self.q0)
        seeded = bool(component.any())
        phase = self.phase

        def keep(poses: np.ndarray) -> np.ndarray:
            k, j, i, inside = space.indices(poses)
            return inside & near_any(component, k, j, i)

        # pre-grasps at the transit opening: the bitmap's (closing recentres the grasp)
        cands = phase.enumeration(ptc, keep=keep, openings=1, refine=False) if seeded else []
        if seeded and phase.candidates is None:
            return False
        self.nav = build_navigation(
            occupied,
            self.ctx.gripper,
            cands,
            self.ctx.motion_args,
            orientations=space.orientations,
            cell=space.cell,
            enumeration=(phase.description + ", near the start's component") if seeded else "",
            space=space,
            start=self.q0,
            slack=NAV_SLACK,
            rank=None if self.rank is None else (lambda used: self.rank([cands[i].grasp for i in used])),
        )
        self.best = self.nav.best_reachable(self.q0)
        self.best_key = self.nav.best_key(self.q0)
        return True

    @property
    def note(self) -> str:
        """What the navigation function covered when it joins no goal to the start (else empty)."""
        if self.nav is None or self.best is not None:
            return ""
        # the bitmap has finitely many cells: no goal joined is no proof
        return f"the navigation function joins no goal to the start ({self.nav.covered})"

    def keys(self, kept: Iterable[FoundGrasp]) -> list[float]:
        """The rank keys of the ``kept`` grasps (:attr:`rank`'s, measured once each)."""
        new = [g for g in kept if tuple(g.q) not in self._keys]
        if new:
            self._keys.update(zip((tuple(g.q) for g in new), self.rank([g.check for g in new]).tolist()))
        return [self._keys[tuple(g.q)] for g in kept]

    def best_kept(self, kept: list[FoundGrasp]) -> tuple | None:
        """``(key, focus distance)`` of the best ``kept`` grasp by :attr:`rank` (the order
        ``converge`` watches when the goals are seeded by it); None without a ``rank``
        or before the navigation function joined a goal to the start."""
        if self.best_key is None or not kept:
            return None
        return min(zip(self.keys(kept), (g.focus_distance for g in kept)))

    def reached(self, kept: Iterable[FoundGrasp]) -> bool:
        """Guided, and stopping by ``converge`` or at the first grasp: whether the best
        of the ``kept`` grasps is within :attr:`tol` of the best one the navigation
        function reaches (with a ``rank``: better than that one, or its key within
        :data:`RANK_TOL` of that one's, relative, and its focus distance within :attr:`tol`)."""
        s = self.ctx.settings
        if self.best is None or not kept:
            return False
        if s.converge <= 0 and not s.first_grasp_only:
            return False  # planner.stop: time_limit
        if self.best_key is not None:
            kept = list(kept)
            # better than the best reachable, or as good (within the tolerance) and as near
            key, near = self.best_key + RANK_TOL * abs(self.best_key), self.best + self.tol
            return any(
                k < self.best_key or (k <= key and g.focus_distance <= near)
                for k, g in zip(self.keys(kept), kept)
            )
        return min(g.focus_distance for g in kept) <= self.best + self.tol

    def descent(
        self, q: np.ndarray, motion_free: Callable[..., bool], join: Callable[[np.ndarray], Any] | None = None
    ) -> tuple[list[np.ndarray], Any]:
        """Poses down the navigation function from ``q`` to a goal cell of the best level
        joined to ``q``, every motion checked exactly by ``motion_free``.

        A best-first search over the bitmap's cells of that level, the lowest distance
        first (the descent of the function where its cells' motions are free): a cell
        is entered at its centre by a free motion from the pose of the cell it was
        reached from (from ``q`` for the cells around ``q``'s); where a motion the
        bitmap takes as free is not (the bitmap tests the cells' centres, a motion sweeps
        between them), the search goes round it.  It ends at a goal cell where ``join``
        (given a goal cell's centre) returns something other than None -- without
        ``join``, at the first goal cell -- or after :data:`DESCENT_TESTS` times the
        start's distance (plus :data:`DESCENT_TESTS_MIN`) motion tests.

        Returns
        -------
        poses : list of (4,) arrays
            The centres of the cells from ``q`` to the goal cell, or else to the lowest
            cell entered (empty when none is lower than ``q``'s).
        joined : object
            ``join``'s result at the goal cell (True without ``join``); None when none
            was reached.
        """
        nav = self.nav
        space, dist, level = nav.space, nav.wave.dist1, nav.wave.level1  # each + 1 (0: none)
        kk, hh, ww = dist.shape
        k0, j0, i0 = space.index(q)
        block = [
            ((k0 + dk) % kk, j, i)
            for dk in (0, -1, 1)
            for j in range(j0 - 1, j0 + 2)
            for i in range(i0 - 1, i0 + 2)
            if 0 <= j < hh and 0 <= i < ww
        ]
        around = [c for c in block if dist[c] > 0]
        if not around:
            return [], None
        lv = min(int(level[c]) for c in around)
        top = max(int(dist[c]) for c in around)
        # lower than q: than its cell, if in the wave of that level
        low = int(dist[block[0]]) if block[0] in around and level[block[0]] == lv else top + 1
        # (distance + 1, order, cell, the entered pose it is reached from: -1 for q)
        heap = [(int(dist[c]), n, c, -1) for n, c in enumerate(around) if level[c] == lv]
        heapq.heapify(heap)
        order, tests = len(heap), DESCENT_TESTS * top + DESCENT_TESTS_MIN
        start = np.asarray(q, float)[:4]
        poses: list[np.ndarray] = []
        parent: list[int] = []
        entered: set[tuple[int, int, int]] = set()
        lowest, joined = -1, None
        while heap and tests > 0:
            d, _, c, src = heapq.heappop(heap)
            if c in entered:
                continue
            pose = space.centre(*c)
            tests -= 1
            if not motion_free(start if src < 0 else poses[src], pose):
                continue  # another cell may enter it
            entered.add(c)
            poses.append(pose)
            parent.append(src)
            here = len(poses) - 1
            if d < low:
                lowest, low = here, d
            if d == 1:
                joined = True if join is None else join(pose)
                if joined is not None:
                    lowest = here
                    break
            for c2 in cells_next_to(c, dist.shape):
                if c2 not in entered and level[c2] == lv and dist[c2] > 0:
                    heapq.heappush(heap, (int(dist[c2]), order, c2, here))
                    order += 1
        chain: list[np.ndarray] = []
        while lowest >= 0:
            chain.append(poses[lowest])
            lowest = parent[lowest]
        return chain[::-1], joined

    def goal_grasp(self, kernel: ControlField, q: np.ndarray, motion_free: Callable[..., bool]):
        """The first grasp of the goal cell at ``q`` (none joined before) whose pre-grasp
        and grasp are reached by free motions (checked exactly by ``motion_free``),
        now joined; None when ``q`` is in no goal cell or none is reached.

        Parameters
        ----------
        kernel : ControlField
            The guided potential's kernel (its goal cells).
        q : (4,) array
            The configuration reached.
        motion_free : callable
            The search's motion test.

        Returns
        -------
        Candidate or None
        """
        goal = int(nav_goal_at(kernel, q))
        if goal < 0:
            return None
        nav, joined = self.nav, self.phase.joined
        for c in nav.goal_candidates[goal]:
            if c in joined:
                continue
            cand = nav.candidates[c]
            pre, grasp = np.asarray(cand.pregrasp, float), np.asarray(cand.q, float)
            if not (motion_free(q, pre) and motion_free(pre, grasp)):
                continue
            joined.add(c)
            return cand
        return None
