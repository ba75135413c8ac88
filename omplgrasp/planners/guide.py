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

import math
from collections.abc import Callable, Iterable

import numpy as np

from ..navcells import near_any
from ..navigation import Navigation, build_navigation, free_cells, layer_openings, layered_cells
from ..potential import ControlField, nav_goal_at
from .base import FoundGrasp
from .best_grasp import BestGraspPhase
from .context import SearchContext

__all__ = ["NavigationGuide", "NAV_SLACK", "RANK_TOL"]

#: The guide's wave ends this many cells beyond the start (the cells farther from every
#: goal than the start by more stay unreached: the descent never climbs that far).
NAV_SLACK = 16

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

    def descent(self, q: np.ndarray, motion_free: Callable[..., bool]) -> tuple[list[np.ndarray], bool]:
        """``combined``: poses down the navigation function from ``q`` toward a goal cell
        of the best level joined to ``q`` -- the centres of a chain of cells, each a
        neighbour of the last one ``dist`` lower, every motion checked exactly by
        ``motion_free`` -- and whether the chain ends in a goal cell (it ends where no
        lower neighbour's centre is reached by a free motion: the bitmap tests the
        cells' centres only).

        The paper's search stood where it stalled or grasped: from there this leads
        straight toward the best reachable goal (the guided best-first search may stall
        among the goal cells of worse grasps on the way).
        """
        nav = self.nav
        space, dist, level = nav.space, nav.wave.dist1, nav.wave.level1  # each + 1 (0: none)
        _, hh, ww = dist.shape
        k, j, i = space.index(q)
        out: list[np.ndarray] = []
        if not (0 <= j < hh and 0 <= i < ww) or dist[k, j, i] == 0:
            return out, False
        lv, d = int(level[k, j, i]), int(dist[k, j, i])
        # the first lower neighbour each time, its motions tested at once: the poses
        # up to the first blocked one are kept (the loop below goes round it)
        cells, (k1, j1, i1, d1) = [(k, j, i)], (k, j, i, d)
        while d1 > 1:
            for k2, j2, i2 in space.neighbours(k1, j1, i1):  # (layered: and the next layers')
                if level[k2, j2, i2] == lv and dist[k2, j2, i2] == d1 - 1:
                    k1, j1, i1, d1 = k2, j2, i2, d1 - 1
                    cells.append((k1, j1, i1))
                    break
            else:
                break  # (a wave's cell always has one)
        poses = np.array([space.centre(*c) for c in cells])
        ends = np.vstack([np.asarray(q, float)[None, :4], poses[:-1]])
        free = self.ctx.collider.motions_free(ends, poses)
        n = len(poses) if free.all() else int(np.argmin(free))
        out.extend(poses[:n])
        if n == 0:
            return out, False
        k, j, i = cells[n - 1]
        d -= n - 1
        while d > 1:
            for k2, j2, i2 in space.neighbours(k, j, i):
                if level[k2, j2, i2] != lv:
                    continue
                nxt = space.centre(k2, j2, i2)
                if dist[k2, j2, i2] == d - 1 and motion_free(out[-1], nxt):
                    k, j, i, d = k2, j2, i2, d - 1
                    out.append(nxt)
                    break
            else:
                return out, False
        return out, True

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
