"""The navigation guide's steps of the paper's search (:class:`GuidedSteps`, a base
class of :class:`~omplgrasp.planners.search.GraspSearch`): build the guide and be led
by it, join a goal cell's grasp, descend the navigation function where the guided
best-first search stalls or joined a grasp worse than the best reachable one,
the stop rule of the best reachable grasp, and then the gathering of more grasps
around the grasps kept (:meth:`GuidedSteps.gather`, the paper's local search).

:class:`~omplgrasp.planners.guide.NavigationGuide` says what the navigation function
means; these steps change the search's tree, frontier and counters by it.
"""

from __future__ import annotations

import time

import numpy as np

from . import lattice
from .context import NavigationCounters, rank

__all__ = ["GuidedSteps", "GATHER_ROUNDS"]

#: The best reachable grasp reached: at most this many rounds of the local search
#: around the grasps kept (:meth:`GuidedSteps.gather`), each around another one.
GATHER_ROUNDS = 8


class GuidedSteps:
    """The guide's steps of a :class:`~omplgrasp.planners.search.GraspSearch` (its base
    class: they read and change the search's tree, frontier, grasps and counters)."""

    def lead(self, ptc) -> bool:
        """Build the navigation guide and, when it joins a goal to the start, be led
        by it (else the paper's potential leads, or with ``nav_exhaust`` the run
        ends ``exhausted``, with what it covered).  False when ``ptc`` cut the
        enumeration short."""
        t0 = time.perf_counter()
        guide = self.guide
        if not guide.build(ptc):
            return False
        took, covered = time.perf_counter() - t0, guide.nav.covered
        nav = self.counters.navigation
        if nav is None:
            self.counters.navigation = NavigationCounters(took, covered, guide.best)
        else:
            nav.navigation_s, nav.navigation, nav.nav_best = took, covered, guide.best
        if guide.best is None:
            self.note = guide.note
            if self.ctx.settings.nav_exhaust:
                self.navigation_exhausted = True
                self.reason = f"{self.note}; this does not prove that none is reachable"
            return True
        self.pot = self.pot.guided(guide.nav)
        # fine steps everywhere: the guide's corridors may be narrower than a coarse step
        self.params = self.params._replace(epoch_span=float(4.0 * self.pot.key_range), fine_all=True)
        return True

    def guide_now(self, ptc, *, restart: bool = True) -> bool:
        """``combined``: build the guide now (the paper's search stalled, or found its
        first grasp) and, when it joins a goal to the start, go on led by it: with
        ``restart``, best-first again from the tree node of lowest guided value (the
        older frontier stays, for backtracking).  False when ``ptc`` cut it short."""
        self.guide.pending = False
        if not self.lead(ptc):
            return False
        if self.guide.best is not None:
            n = self.tree.n
            vg, _ = self.pot.values(self.tree.q[:n])
            self.tree.vg[:n] = vg  # the tree's keys, guided
            if restart:
                self.best = self.restart_from(int(np.argmin(vg)))
        return True

    def descend(self, *nodes: int) -> bool:
        """Guided: :meth:`NavigationGuide.descent
        <omplgrasp.planners.guide.NavigationGuide.descent>` from the tree's node of lowest
        guided value, else from the first of ``nodes`` whose cell no descent started from
        yet, its motions tested by :meth:`motion_free` (counted).  The chain joins the
        tree; at a goal cell of the best level joined, the cell's first grasp reached
        is joined (:attr:`joined_grasp`: the main loop goes on from it as from a grasp
        of the search), else best-first goes on from the chain's end.  False when no
        descent got lower than its start (nothing changed)."""
        guide = self.guide
        if guide.best is None:
            return False
        n = self.tree.n
        space = guide.nav.space
        for node in (int(np.argmin(self.tree.vg[:n])), *nodes):
            q = self.tree.q[node].copy()
            cell = space.index(q)
            if cell in self.descended:
                continue
            self.descended.add(cell)
            chain, cand = guide.descent(q, self.motion_free, self.join_at)
            if not chain:
                continue
            for p in chain:
                node = self.add(p, node)
            if cand is None:
                self.best = self.restart_from(node)
            else:
                self.joined_grasp = (self.join(node, cand), cand.grasp)
            return True
        return False

    def join_at(self, q: np.ndarray):
        """The goal cell's grasp at ``q`` a descent joins (:meth:`NavigationGuide.goal_grasp
        <omplgrasp.planners.guide.NavigationGuide.goal_grasp>`), or None."""
        return self.guide.goal_grasp(self.pot.kernel, q, self.motion_free)

    def join(self, node: int, cand) -> int:
        """The tree nodes of a goal cell's grasp ``cand`` joined at ``node``: its
        pre-grasp and grasp (counted as a goal joined); returns the grasp's node."""
        self.counters.navigation.nav_joined += 1
        pre, grasp = np.asarray(cand.pregrasp, float), np.asarray(cand.q, float)
        return self.add(grasp, self.add(pre, node))

    def on_minimum(self, node: int) -> None:
        """Guided, best-first stalled at ``node`` (``EV_MINIMUM``): descend the navigation
        function from the tree's lowest node, else from the frontier's best one or
        ``node``; where no descent gets lower, the paper's random walk from ``node``."""
        heap = int(self.tree.counters[lattice.C_HEAP])
        if self.descend(*((int(self.hn[0]),) if heap else ()), node):
            return
        self.reserve()
        t = self.tree
        state = lattice.SearchState(t.q, t.parent, t.vg, t.near, self.hk, self.hn, t.counters)
        self.best = float(
            lattice.walk_from(
                state, self.visited, node, self.q0, self.params, self.ctx.checker.kernel, self.pot.kernel
            )
        )

    def nav_done(self) -> bool:
        """Guided, and stopping by ``converge`` or at the first grasp: whether the best
        grasp is within reach of the best one the navigation function reaches, and has a
        verified path from the start (the run's ``verify``: the grasps within reach
        without one are dropped, counted in ``unverified_grasps``, and the search goes on)."""
        guide = self.guide
        if not guide.reached(self.kept):
            return False
        near = [g for g in self.grasps() if guide.reached([g])]
        if any(self.verify(g) for g in near):
            self.counters.navigation.nav_reached = True
            self.reached = True
            return True
        for g in near:
            self.kept.remove(g)
        self.counters.unverified_grasps += len(near)
        self.counters.grasps_found = len(self.kept)
        return False

    def gather(self, ptc) -> None:
        """Guided, the search ended at the best reachable grasp (:meth:`nav_done`), not at
        the first grasp: more stable grasps the paper's way, one round of its local search
        (:meth:`local_round`) around each grasp kept, the best first (the ones found too),
        at most :data:`GATHER_ROUNDS` rounds, until ``max_grasps`` or ``ptc``; of its stable
        grasps only those no kept twin is as near the focus point as are offered.

        The best grasp stays the one the search ended at: a grasp found here that would
        rank before the best ones kept (nearer the focus point, or with a ``rank``, a
        better key) is kept only where it is within reach of the best reachable one
        (:meth:`NavigationGuide.reached <omplgrasp.planners.guide.NavigationGuide.reached>`),
        else dropped (or the twin it replaced restored)."""
        s, guide = self.ctx.settings, self.guide
        if s.first_grasp_only or not self.reached or not self.kept:
            return
        before = list(self.kept)
        keyed = guide.best_key is not None
        top = min(rank(g) for g in before)
        top_key = min(guide.keys(before)) if keyed else None
        done: set[int] = set()
        for _ in range(GATHER_ROUNDS):
            if len(self.kept) >= s.max_grasps or ptc():
                break
            around = next((g for g in self.grasps() if g.node not in done), None)
            if around is None:
                break
            done.add(around.node)
            self.local_round(around.node, fresh=True)

        def first(g) -> bool:  # it would rank before the best ones kept
            return rank(g) < top or (keyed and guide.keys([g])[0] < top_key)

        kept = []
        for i, g in enumerate(self.kept):
            old = before[i] if i < len(before) else None
            if g is old or not first(g) or guide.reached([g]):
                kept.append(g)
            elif old is not None:
                kept.append(old)
        self.kept[:] = kept
        self.counters.grasps_found = len(kept)

    def on_goal(self, node: int, ptc) -> bool:
        """The search reached a goal cell of the navigation function at ``node``:
        join the first of that cell's grasps whose pre-grasp and grasp are reached
        by free motions (checked exactly) and go on as from a grasp of the search.
        True when the run ends."""
        cand = self.join_at(self.tree.q[node].copy())
        if cand is None:
            return False
        return self.on_grasp(self.join(node, cand), ptc, cand.grasp)
