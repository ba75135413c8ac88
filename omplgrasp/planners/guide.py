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
import math
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from ..navcells import near_any
from ..navigation import Navigation, build_navigation, free_cells, layer_openings, layered_cells
from ..potential import ControlField, nav_goal_at
from .base import FoundGrasp
from .best_grasp import BestGraspPhase
from .context import SearchContext

__all__ = ["NavigationGuide", "NAV_SLACK", "RANK_TOL", "DESCENT_TESTS", "DESCENT_TESTS_MIN"]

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
        ``ptc`` cut the enumeration short.

        First at the transit opening (``max_opening``) alone.  When that joins no goal
        to the start, or its best reachable goal is worse (by more than :attr:`tol`) than
        the best grasp of the enumeration near the start's component, the passages and
        pre-grasp poses may need narrower openings: the function again on a layered
        bitmap (:func:`~omplgrasp.navigation.layered_cells`, the openings of
        :func:`~omplgrasp.navigation.layer_openings`; the layers joined at each pose)
        to the pre-grasps of the enumeration at each of those openings, kept when its
        best reachable goal is better."""
        scene, s, phase, gripper = self.ctx.checker.scene, self.ctx.settings, self.phase, self.ctx.gripper
        occupied = scene.target | scene.obstacles
        grid = dict(
            orientations=int(s.nav_orientations), cell=int(s.nav_cell), whole_cells=bool(s.nav_whole_cells)
        )

        # the start's component on the last bitmap: when it holds no cell of its narrowest
        # layer, no narrower layer joins it more (a layer joins the next ones only)
        component = np.zeros(0, bool)

        def navigation(space, openings: int) -> tuple[Navigation, list] | None:
            nonlocal component
            # only pre-grasps next to the start's component can be goals: the others are not tried
            component = space.component(self.q0)
            seeded = bool(component.any())

            ops = np.asarray(space.openings or (space.opening,), float)

            def keep(poses: np.ndarray) -> np.ndarray:  # (and at the openings of the layers)
                k, j, i, inside = space.indices(poses)
                inside &= np.abs(poses[:, 3] - ops[k // space.orientations]) <= 1e-6 * ops[0]
                inside[inside] = near_any(component, k[inside], j[inside], i[inside], space.orientations)
                return inside

            # pre-grasps at the bitmap's openings (closing recentres the grasp)
            cands = phase.enumeration(ptc, keep=keep, openings=openings, refine=False) if seeded else []
            if seeded and phase.candidates is None:
                return None
            nav = build_navigation(
                occupied,
                gripper,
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
            return nav, cands

        def score(nav: Navigation) -> tuple[float, float]:  # the best reachable goal's, lower is better
            best, key = nav.best_reachable(self.q0), nav.best_key(self.q0)
            return (math.inf, math.inf) if best is None else (0.0 if key is None else key, best)

        space = free_cells(occupied, gripper, **grid)
        built = navigation(space, 1)
        if built is None:
            return False
        self.nav, cands = built
        openings = layer_openings(gripper)
        while space.layers < len(openings) and component[-space.orientations :].any():
            reach = score(self.nav)[1]
            if cands and reach <= cands[0].focus_distance + self.tol:
                break  # its best reachable goal is (nearly) the best one near the start
            # two layers (the transit opening and the next), then all
            before = (phase.candidates, phase.description, set(phase.joined))
            phase.candidates = None  # the enumeration again, at the layers' openings
            space = layered_cells(
                occupied, gripper, openings=openings[: 2 if space.layers == 1 else None], first=space, **grid
            )
            built = navigation(space, len(openings))
            if built is not None and score(built[0]) < score(self.nav):
                self.nav, cands = built
                index = {c.q: n for n, c in enumerate(cands)}  # the joined ones' new indices
                phase.joined = {index[q] for q in (before[0][c].q for c in before[2]) if q in index}
                continue
            phase.candidates, phase.description = before[0], before[1]
            if built is None:
                return False
        if space.layers > self.nav.space.layers:  # layers tried, and no better goal joined
            tried = ", ".join(f"{d:.3g}" for d in space.openings)
            self.nav.covered += f"; layered at openings {tried} too: no better goal joined"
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
        _, hh, ww = dist.shape
        k0, j0, i0 = space.index(q)
        nk = space.orientations  # (a layer's: theta wraps within the layer)
        block = [
            (k0 - k0 % nk + (k0 + dk) % nk, j, i)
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
            for c2 in space.neighbours(*c):  # (layered: and the next layers')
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
