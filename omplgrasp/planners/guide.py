"""The navigation guide of the paper's search (``planner.params.potential: navigation``
or ``combined``): the search builds a navigation function (:mod:`omplgrasp.navigation`)
to the pre-grasps of the whole-target enumeration, is led by it (``Vg`` breaking its
ties), joins a goal cell's grasps when it reaches one, and stops at the best grasp the
function reaches.  :class:`NavigationGuide` is mixed into the search of
:mod:`omplgrasp.planners.search`, as :class:`~omplgrasp.planners.best_grasp.BestGraspPhase` is.
"""

from __future__ import annotations

import time

import numpy as np

from ..navigation import build_navigation, free_cells, near_cells
from ..potential import nav_goal_at

__all__ = ["NavigationGuide"]


class NavigationGuide:
    """The navigation guide of a search (``self`` is the search: its tree, parameters,
    checker, potential and statistics; :meth:`init_guide` sets its state)."""

    def init_guide(self) -> None:
        #: the navigation function, once built, and the rank score of the best goal it
        #: joins to the start (None: none, or no guide)
        self.nav = None
        self.nav_best: float | None = None
        self.nav_note = ""
        area = float(self.checker.scene.target.sum())
        #: grasps this near the best reachable one (focus distance, cells) end the search
        self.nav_tol = max(3.0, 0.1 * np.sqrt(area / np.pi))
        #: ``combined``: the guide is built at the first local minimum or grasp
        self.nav_pending = self.par["potential"] == "combined"

    def guide(self, ptc) -> bool:
        """Build the navigation function to the enumeration's pre-grasps and, when
        it joins a goal to the start, lead the search by it (else the paper's
        potential leads, or with ``nav_exhaust`` the run ends ``exhausted``, with
        what it covered).  False when ``ptc`` cut the enumeration short."""
        t0 = time.perf_counter()
        scene = self.checker.scene
        par = self.par
        occupied = scene.target | scene.obstacles
        space = free_cells(
            occupied,
            self.p._gripper,
            orientations=int(par["nav_orientations"]),
            cell=int(par["nav_cell"]),
            whole_cells=bool(par["nav_whole_cells"]),
        )
        # only pre-grasps next to the start's component can be goals: the others are not tried
        near = near_cells(space.component(self.q0))

        def reachable(poses: np.ndarray) -> np.ndarray:
            k, j, i, inside = space.indices(poses)
            return inside & near[k, j, i]

        # pre-grasps at the transit opening: the bitmap's (closing recentres the grasp)
        cands = self.enumeration(ptc, keep=reachable, openings=1, refine=False) if near.any() else []
        if near.any() and self._enum is None:
            return False
        nav = build_navigation(
            occupied,
            self.p._gripper,
            cands,
            self.p._fargs(),
            orientations=space.orientations,
            cell=space.cell,
            enumeration=(self._enum_text + ", near the start's component") if near.any() else "",
            space=space,
        )
        self.nav = nav
        self.nav_best = nav.best_reachable(self.q0)
        self.stats["navigation_s"] = time.perf_counter() - t0
        self.stats["navigation"] = nav.covered
        self.stats["nav_best"] = self.nav_best
        if self.nav_best is None:
            # the bitmap has finitely many cells: no goal joined is no proof
            self.nav_note = f"the navigation function joins no goal to the start ({nav.covered})"
            self.p._nav_note = self.nav_note
            if par["nav_exhaust"]:
                self.p._nav_exhausted = True
                self.p._reason = f"{self.nav_note}; this does not prove that none is reachable"
            return True
        self.pot = self.pot.guided(nav)
        self.span = 4.0 * self.pot.key_range
        # fine steps everywhere: the guide's corridors may be narrower than a coarse step
        self.params = self.params._replace(epoch_span=float(self.span), fine_all=True)
        return True

    def guide_now(self, ptc, *, restart: bool = True) -> bool:
        """``combined``: build the guide now (the paper's search stalled, or found its
        first grasp) and, when it joins a goal to the start, go on led by it: with
        ``restart``, best-first again from the tree node of lowest guided value (the
        older frontier stays, for backtracking).  False when ``ptc`` cut it short."""
        self.nav_pending = False
        if not self.guide(ptc):
            return False
        if self.nav_best is not None:
            n = self.tree.n
            vg, _ = self.pot.values(self.tree.q[:n])
            self.tree.vg[:n] = vg  # the tree's keys, guided
            if restart:
                self.best = self.restart_from(int(np.argmin(vg)))
        return True

    def nav_done(self) -> bool:
        """Guided, and stopping by ``converge`` or at the first grasp: whether the best
        grasp is within :attr:`nav_tol` of the best one the navigation function reaches."""
        par = self.par
        if self.nav_best is None or not self.p._grasps:
            return False
        if par["converge"] <= 0 and not par["first_grasp_only"]:
            return False  # planner.stop: time_limit
        done = min(g.focus_distance for g in self.p._grasps) <= self.nav_best + self.nav_tol
        if done:
            self.stats["nav_reached"] = True
        return done

    def on_goal(self, node: int, ptc) -> bool:
        """The search reached a goal cell of the navigation function at ``node``:
        join the first of that cell's grasps whose pre-grasp and grasp are reached
        by free motions (checked exactly) and go on as from a grasp of the search.
        True when the run ends."""
        q = self.tree.q[node].copy()
        goal = int(nav_goal_at(self.pot.kernel, q))
        if goal < 0:
            return False
        nav = self.nav
        for c in nav.goal_candidates[goal]:
            if c in self._joined:
                continue
            cand = nav.candidates[c]
            pre, grasp = np.asarray(cand.pregrasp, float), np.asarray(cand.q, float)
            if not (self.p.motion_free(q, pre) and self.p.motion_free(pre, grasp)):
                continue
            self._joined.add(c)
            self.stats["nav_joined"] = self.stats.get("nav_joined", 0) + 1
            gnode = self.add(grasp, self.add(pre, node))
            return self.on_grasp(gnode, ptc, cand.grasp)
        return False
