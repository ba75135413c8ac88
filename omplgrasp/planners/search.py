"""The paper's search (:class:`GraspSearch`): best-first in the compiled loop
(:mod:`omplgrasp.planners.lattice`), then, in Python, the local search around
each grasp, retraction, the refinement to fine steps, the best-grasp phase
(:class:`~omplgrasp.planners.best_grasp.BestGraspPhase`), the navigation guide
(:class:`~omplgrasp.planners.guide.NavigationGuide`, its steps in
:class:`~omplgrasp.planners.guided.GuidedSteps`) and the stop rule.

The search owns its tree, grasps, counters and progress; it reads a frozen
:class:`~omplgrasp.planners.context.SearchContext` (settings, checker,
potential, collider) and :meth:`GraspSearch.run` returns a
:class:`SearchOutcome`.  :class:`~omplgrasp.planners.potential_bfs.PotentialBestFirst`
runs one per ``solve`` (the same one again until ``clear``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from ..angles import wrap
from ..candidates import focus_distance
from ..grasp import GraspCheck
from . import lattice
from .base import FoundGrasp
from .best_grasp import BestGraspPhase
from .bfs_params import CONVERGE_MIN_EXPANSIONS
from .context import (
    GraspSet,
    SearchContext,
    SearchCounters,
    SearchOutcome,
    SearchTree,
    rank,
)
from .guide import NavigationGuide
from .guided import GuidedSteps
from .keyset import keyset, keyset_add, keyset_clear

__all__ = ["GraspSearch", "SearchOutcome", "BATCH"]

#: expansions per call of the compiled loop (the termination condition is
#: checked between calls: well under a millisecond apart)
BATCH = 256


class GraspSearch(GuidedSteps):
    """The paper's search on one problem: its tree, grasps, counters and progress.

    :meth:`run` searches from a start until the termination condition or a
    stop rule; a second run goes on in the same tree with the same grasps
    (OMPL's ``solve`` without ``clear``).  :meth:`begin` prepares a run
    without searching, for the steps to be driven one by one.

    Parameters
    ----------
    context : SearchContext
        The settings and the problem's tests (:meth:`SearchContext.build
        <omplgrasp.planners.context.SearchContext.build>`).
    """

    def __init__(self, context: SearchContext):
        self.ctx = context
        self.tree = SearchTree()
        self.found = GraspSet(context.settings, context.radius)
        self.counters = SearchCounters()
        self.reason: str | None = None
        self.note = ""  # the navigation function joined no goal to the start
        self.navigation_exhausted = False  # ... and the search ended there (nav_exhaust)
        self.rank: Callable | None = None  # quality.rank's measure (GraspPlanner.grasp_rank); None: focus
        self._offsets: np.ndarray | None = None  # the local search's lattice (local_offsets)

    @property
    def kept(self) -> list[FoundGrasp]:
        """The grasps kept, in the order they were kept (:meth:`grasps` ranks them)."""
        return self.found.kept

    @property
    def progress(self) -> list[tuple[float, int, float, float]]:
        """``(seconds since the run began, grasps kept, focus distance and overlap of
        the best)`` after each change of the grasps."""
        return self.found.progress

    # -- a run -------------------------------------------------------------------
    def begin(self, q0: np.ndarray) -> None:
        """Prepare a run from ``q0``: an empty frontier, no lattice key seen, the
        lattice through ``q0``, a new best-grasp phase and navigation guide."""
        ctx = self.ctx
        self.q0 = np.asarray(q0, float)
        self.t0 = time.perf_counter()
        self.pot = ctx.potential  # the navigation guide leads by another
        self.params = ctx.lattice  # the compiled loop's settings (the guide and refine change them)
        self.phase = BestGraspPhase(ctx, self)
        self.guide = NavigationGuide(ctx, self.phase, self.q0, self.rank)
        self.visited = keyset()
        self.closed = keyset()
        #: the frontier's keys and nodes (a binary heap, :meth:`reserve` grows it)
        self.hk: np.ndarray = np.empty(0)
        self.hn: np.ndarray = np.empty(0, np.int64)
        self.first_at: int | None = None
        self.best_seen: tuple | None = None
        self.improved_at: int = 0
        self.verify: Callable[[FoundGrasp], bool] = lambda found: True
        self._folded = self.tree.counters.copy()  # the compiled counters already in self.counters
        self.descended: set[tuple[int, int, int]] = set()  # the guide's cells descents started from
        self.joined_grasp: tuple[int, object] | None = None  # a descent's grasp, for the main loop
        self.reached = False  # guided: this run ended at the best reachable grasp (nav_done)

    def run(
        self, ptc: Callable[[], bool], q0: np.ndarray, verify: Callable[[FoundGrasp], bool] | None = None
    ) -> SearchOutcome:
        """Search from ``q0`` until ``ptc`` or a stop rule.

        Parameters
        ----------
        ptc : callable
            The termination condition (an ``ob.PlannerTerminationCondition``).
        q0 : (4,) array
            The start, free.
        verify : callable, optional
            Whether a grasp has a verified path from the start (first-grasp mode
            stops only at one that has; :meth:`GraspPlanner.verifies
            <omplgrasp.planners.base.GraspPlanner.verifies>`).

        Returns
        -------
        SearchOutcome
        """
        self.begin(q0)
        if verify is not None:
            self.verify = verify
        try:
            exhausted = self._search(ptc)
            if not exhausted:
                self.gather(ptc)  # guided, at the best reachable grasp: more grasps around it
        finally:
            self._fold()
        self.counters.solve_s = time.perf_counter() - self.t0
        return SearchOutcome(
            tuple(self.grasps()),
            tuple(self.progress),
            self.reason,
            exhausted,
            self.note,
            self.navigation_exhausted,
        )

    def grasps(self) -> list[FoundGrasp]:
        """The grasps kept, best (nearest the focus point) first."""
        return self.found.ranked()

    def _search(self, ptc) -> bool:
        """The main loop; True if the search space was exhausted."""
        s = self.ctx.settings
        counters = self.tree.counters
        lattice.seed_rng(int(s.seed))
        self.hk = np.empty(4096)
        self.hn = np.empty(4096, np.int64)
        counters[lattice.C_HEAP] = 0
        if s.potential == "navigation":
            if not self.lead(ptc):
                return False  # told to stop while the navigation function was built
            if self.guide.best is None and s.nav_exhaust:
                return True  # exhausted: no goal joined to the start
        self.root = self.add(self.q0, -1)
        self.best = self.restart_from(self.root)
        self.info = np.full(5, np.nan)
        self.k0 = counters.copy()
        self.since = counters[lattice.C_EXP]  # expansions at the last grasp or joining attempt
        self.join_after = s.join_after
        self.start_work = self.work()
        while not ptc():
            if len(self.kept) >= s.max_grasps or self.converged() or self.nav_done():
                return False
            if self.joined_grasp is not None:  # a descent of the guide joined a goal cell's grasp
                (node, info), self.joined_grasp = self.joined_grasp, None
                if self.on_grasp(node, ptc, info):
                    return False
                continue
            event, node = self.best_first()
            stalled = counters[lattice.C_EXP] - self.since >= self.join_after
            # combined: the guide at the first local minimum; for the first grasp only, once
            # the paper's search stalls (the guide costs more than most first grasps)
            minimum = counters[lattice.C_MINIMA] > self.k0[lattice.C_MINIMA]
            if self.guide.pending and (stalled if s.first_grasp_only else minimum):
                if not self.guide_now(ptc):
                    return False
                if self.guide.best is not None:
                    self.descend()
                    continue  # best-first again, led by the guide
            if event == lattice.EV_MINIMUM:
                self.on_minimum(node)
                continue
            if event == lattice.EV_GOAL:
                if self.on_goal(node, ptc):
                    return False
                continue
            if stalled and not self.kept and s.best_grasp:
                outcome = self.rescue(ptc)
                if outcome is not None:
                    return outcome
                if self.kept:
                    continue
            if event == lattice.EV_EMPTY and not self.refine():
                return True  # the fine lattice is exhausted
            if event == lattice.EV_GRASP and self.on_grasp(node, ptc):
                return False
        return False

    def _fold(self) -> None:
        """Add the compiled loop's counts since the last fold to :attr:`counters`."""
        self.counters.add_compiled(self.tree.counters - self._folded)
        self._folded = self.tree.counters.copy()

    # -- steps ---------------------------------------------------------------------
    def key(self, q: np.ndarray) -> int:
        """The lattice key of ``q``, as the compiled loop makes it."""
        p = self.params
        return int(
            lattice.lattice_key(
                np.asarray(q, float), self.q0, p.fine, p.theta_step, p.n_theta, 0.5 * p.d_step
            )
        )

    def add(self, q, parent: int, vg: float | None = None, near: float | None = None) -> int:
        """A new tree node (its index); ``vg`` and ``near`` computed unless given."""
        if vg is None:
            vg_arr, near_arr = self.pot.values(np.asarray(q, float))
            vg, near = float(vg_arr[0]), float(near_arr[0])
        if vg < self.counters.best_cost:
            self.counters.best_cost = vg
        return self.tree.add(q, parent, vg, near)

    def motion_free(self, q1: np.ndarray, q2: np.ndarray) -> bool:
        """Whether the straight motion ``q1 -> q2`` is free (its tests counted)."""
        free, n = self.ctx.collider.motion_free(q1, q2)
        self.counters.validity_checks += n
        return free

    def steps(self, near: float) -> tuple[float, float, float, bool]:
        """Steps in (x, y), theta and d, and whether the fingers may close:
        coarse far away, fine at the contour (:func:`lattice.steps`)."""
        return lattice.steps(float(near), self.params)

    def expand(self, node: int, steps=None):
        """The lattice neighbours of ``node`` (:func:`lattice.expand`, counted):
        ``(nbrs, ok, vg, near, keys)``."""
        q = self.tree.q[node]
        stp = steps or self.steps(self.tree.near[node])
        test = self.ctx.checker.kernel
        out = lattice.expand(q, stp, self.params, self.q0, test.foot, test.grid, self.pot.kernel)
        self.counters.expansions += 1
        self.counters.evaluations += 8
        self.counters.validity_checks += int(out[5])
        return out[:5]

    # -- grasps ------------------------------------------------------------------
    def local_search(self, gnode: int, ptc) -> bool:
        """Local exhaustive search around a stable grasp, then down the focus field.

        From every configuration of a small lattice around the grasp (``du``
        across, ``dv`` along the fingers -- sliding up to half their length --
        and ``dt`` in orientation, fingers a little open) close the fingers and
        keep each stable grasp reached by free motions; then move to the one
        nearest the focus point and search around it again while that improves.
        True when ``ptc`` said stop (the caller then asks it no more).
        """
        s = self.ctx.settings
        current = gnode
        for _ in range(s.focus_descent_steps):
            if ptc():
                return True
            if len(self.kept) >= s.max_grasps:
                return False
            nearer = self.local_round(current)
            if nearer is None:
                return False
            current = nearer
        return False

    def local_offsets(self) -> np.ndarray:
        """The local search's lattice around a grasp, ``(du, dv, dt)`` rows in fine
        steps across and along the fingers (sliding up to half their length, in at
        most 15 steps a side) and in orientation steps; made once per search."""
        if self._offsets is None:
            s = self.ctx.settings
            r = s.local_search_radius
            half = 0.5 * self.ctx.gripper.finger_length / s.fine_step
            slide = max(r, min(15, int(half)))
            dv_step = max(1.0, half / slide)
            self._offsets = np.array(
                [
                    (du, dv * dv_step, dt)
                    for dv in range(-slide, slide + 1)
                    for du in range(-r, r + 1)
                    for dt in range(-r, r + 1)
                    if (du, dv, dt) != (0, 0, 0)
                ],
                float,
            )
        return self._offsets

    def local_round(self, current: int, fresh: bool = False) -> int | None:
        """One round of :meth:`local_search` around the grasp at tree node ``current``:
        from every configuration of :meth:`local_offsets` (fingers a little open) reached
        by a free motion close the fingers, and keep each stable grasp whose closing
        motion is free (with ``fresh``, only those that no kept twin is as near the focus
        point as: :meth:`undominated`).  Returns the node of the one nearer the focus
        point than ``current``'s and nearest, else None."""
        s, ctx = self.ctx.settings, self.ctx
        fine, focus = s.fine_step, self.pot.focus
        offsets = self.local_offsets()
        qg = self.tree.q[current].copy()
        c, sn = math.cos(qg[2]), math.sin(qg[2])
        u, v = offsets[:, 0] * fine, offsets[:, 1] * fine
        pres = np.column_stack(
            [
                qg[0] + u * c - v * sn,
                qg[1] + u * sn + v * c,
                wrap(qg[2] + offsets[:, 2] * s.theta_step),
                np.full(len(offsets), min(self.params.d_max, qg[3] + 2 * s.d_step)),
            ]
        )
        free = ctx.collider.motions_free(np.repeat(qg[None, :], len(pres), axis=0), pres)
        pres = pres[free]
        self.counters.local_closings += len(pres)
        codes, closed, info = ctx.checker.close_many(pres)
        stable = np.flatnonzero(codes == 0)
        if len(stable) == 0:
            return None
        ok = ctx.collider.motions_free(pres[stable], closed[stable])
        stable = stable[ok]
        if fresh:
            stable = stable[self.undominated(closed[stable])]
        best_node, best_vf = None, focus_distance(focus, qg)
        vg_pre, near_pre = self.pot.values(pres[stable])
        vg_closed, near_closed = self.pot.values(closed[stable])
        for j, i in enumerate(stable):
            vf = focus_distance(focus, closed[i])
            pre = self.add(pres[i], current, float(vg_pre[j]), float(near_pre[j]))
            g = self.add(closed[i], pre, float(vg_closed[j]), float(near_closed[j]))
            self.record_grasp(g, info[i], vf)
            if vf < best_vf:
                best_node, best_vf = g, vf
        self.counters.validity_checks += int(2 * len(offsets))
        return best_node

    def undominated(self, qs: np.ndarray) -> np.ndarray:
        """Which of the grasps ``qs`` have no kept twin (:meth:`GraspSet.offer
        <omplgrasp.planners.context.GraspSet.offer>`'s separation) as near the focus point
        or nearer: the others would change nothing kept (but a tie's overlap)."""
        kept, focus = self.kept, self.pot.focus
        if not kept or not len(qs):
            return np.ones(len(qs), bool)
        k = np.array([g.q for g in kept])
        dq = qs[:, None, :3] - k[None, :, :3]
        twin = np.hypot(dq[..., 0], dq[..., 1]) + self.ctx.radius * np.abs(wrap(dq[..., 2]))
        vf = np.array([focus_distance(focus, q) for q in qs])
        fd = np.array([g.focus_distance for g in kept])
        near = twin < self.ctx.settings.grasp_separation
        return ~(near & (fd[None, :] <= vf[:, None])).any(axis=1)

    def retract(self, gnode: int) -> int:
        """Follow the highest potential for some steps, fingers opening to the maximum."""
        self.counters.retractions += 1
        s = self.ctx.settings
        d_max = self.params.d_max
        k = s.coarse_step / s.fine_step
        big = (s.coarse_step, k * s.theta_step, k * s.d_step, False)
        node = gnode
        for _ in range(s.retraction_steps):
            q = self.tree.q[node]
            if q[3] < d_max:
                opened = q.copy()
                opened[3] = min(d_max, q[3] + 2 * s.coarse_step)
                if self.motion_free(q, opened):
                    node = self.add(opened, node)
            nbrs, ok, vg, near, _ = self.expand(node, big)
            ok[6:] = False  # move in x, y, theta; the opening only grows
            if not ok.any():
                break
            k = int(np.argmax(np.where(ok, vg, -np.inf)))
            node = self.add(nbrs[k], node, float(vg[k]), float(near[k]))
        return node

    def record_grasp(self, gnode: int, info: np.ndarray | GraspCheck, vf: float | None = None) -> None:
        """Keep a stable grasp: a new one, or a better twin of one already kept.

        ``info`` is the contact row of the compiled test, or the grasp's
        :class:`GraspCheck`; ``vf`` its focus distance, if known.  Grasps
        closer than ``grasp_separation`` (footprint travel, cells) are twins;
        of twins the one nearer the focus point is kept (with ``best_grasp``,
        the larger overlap when they are as near).  With ``max_grasps`` kept,
        a new grasp replaces the worst of them if it is better.  The grasp's
        :class:`GraspCheck` is made only when it is kept or its overlap decides.
        """
        q = self.tree.q[gnode]
        if vf is None:
            vf = focus_distance(self.pot.focus, q)
        elapsed = time.perf_counter() - self.t0
        counters = self.counters
        if counters.first_grasp_s is None:
            counters.first_grasp_s = elapsed
        counters.stable_contacts += 1
        # the guided key holds the navigation value: a grasp reports the paper's Vg
        potential = float(self.tree.vg[gnode]) if self.guide.best is None else self.ctx.potential.value(q)
        check = info if isinstance(info, GraspCheck) else None

        def checked() -> GraspCheck:
            nonlocal check
            if check is None:
                check = self.ctx.checker.result(q, 0, info)
            return check

        self.found.offer(q, gnode, potential, vf, elapsed, checked)
        counters.grasps_found = len(self.found.kept)

    def trim_grasps(self) -> None:
        """Keep the best ``max_grasps`` grasps (in :meth:`keep_rank` order)."""
        self.found.trim()
        self.counters.grasps_found = len(self.found.kept)

    def first_verified(self) -> bool:
        """First-grasp mode: whether a grasp kept has a verified path from the start
        (the run's ``verify``).  The grasps without one are dropped
        (``unverified_grasps`` counts them), so that the search goes on and a
        twin of one of them found later is a new grasp."""
        for g in self.grasps():
            if self.verify(g):
                return True
            self.kept.remove(g)
            self.counters.unverified_grasps += 1
        self.counters.grasps_found = len(self.kept)
        return False

    # -- the frontier (a binary heap in arrays, shared with the compiled loop) -----
    def reserve(self) -> None:
        """Room in the tree and the heap for one more call of the compiled loop."""
        room = 9 * (BATCH + self.ctx.settings.random_walk_length) + 16
        self.tree.reserve(room)
        size = int(self.tree.counters[lattice.C_HEAP])
        if size + room > len(self.hk):
            grow = max(2 * len(self.hk), size + room)
            hk, hn = np.empty(grow), np.empty(grow, np.int64)
            hk[:size], hn[:size] = self.hk[:size], self.hn[:size]
            self.hk, self.hn = hk, hn

    def restart_from(self, node: int) -> float:
        """Best-first again from ``node``, before (and then back to) the older frontier."""
        keyset_add(self.visited, self.key(self.tree.q[node]))
        self.reserve()
        t = self.tree
        return float(
            lattice.push_restart(
                self.hk, self.hn, t.counters, float(t.vg[node]), node, self.params.epoch_span
            )
        )

    def best_first(self) -> tuple[int, int]:
        """One batch of the compiled best-first loop: ``(event, node)``."""
        self.reserve()
        t = self.tree
        state = lattice.SearchState(t.q, t.parent, t.vg, t.near, self.hk, self.hn, t.counters)
        event, node, self.best = lattice.best_first(
            state,
            self.visited,
            self.closed,
            self.q0,
            self.params,
            self.best,
            BATCH,
            self.ctx.checker.kernel,
            self.pot.kernel,
            self.info,
        )
        self._fold()
        return event, node

    # -- the stop rule ---------------------------------------------------------------
    def done(self) -> int:
        """Expansions of this search so far (compiled and local)."""
        c = lattice.C_EXP
        return self.counters.expansions + int(self.tree.counters[c] - self._folded[c])

    def work(self) -> int:
        """The clock of ``converge``: expansions and the local searches' closings."""
        return self.done() + self.counters.local_closings

    def converged(self) -> bool:
        """Whether the best grasp (by ``quality.rank`` where the guide seeds by it) has not improved
        for ``converge`` times the first grasp's work (at least :data:`CONVERGE_MIN_EXPANSIONS`)."""
        converge = self.ctx.settings.converge
        if converge <= 0 or not self.kept:
            return False
        nearest = self.guide.best_kept(self.kept) or min(rank(g)[:2] for g in self.kept)  # grasps()'s best
        now = self.work()
        if self.first_at is None:
            self.first_at = max(1, now - self.start_work)
        if self.best_seen is None or nearest < self.best_seen:
            self.best_seen, self.improved_at = nearest, now
            return False
        if now - self.improved_at >= max(converge * self.first_at, CONVERGE_MIN_EXPANSIONS):
            self.counters.converged = True
            return True
        return False

    # -- what follows an event ----------------------------------------------------------
    def rescue(self, ptc) -> bool | None:
        """No grasp after ``join_after`` expansions: join the lattice's grasps to what
        the search has covered (again after twice as many expansions, so that the
        search keeps most of the time), and go on from the best of them as from a
        grasp of the search.  Returns the run's result when it ends, else None."""
        s = self.ctx.settings
        self.since = self.tree.counters[lattice.C_EXP]
        self.join_after *= 2
        if self.guide.best is None:  # the guide leads to no goal: its goals were near the start only
            self.phase.whole_target()
        self.phase.run(ptc, rescue=True)
        if self.phase.exhausted:
            self.reason = (
                f"no stable grasp on a lattice over the whole target ({self.phase.description}); "
                f"the search stopped there after {self.done()} expansions without one; "
                "this does not prove that none exists"
            )
            return True
        if not self.kept:
            return None
        node = self.grasps()[0].node
        self.local_search(node, ptc)
        if (s.first_grasp_only and self.first_verified()) or ptc() or len(self.kept) >= s.max_grasps:
            return False
        # from the best grasp; in first-grasp mode, without a verified one, from where it was
        self.best = self.restart_from(self.retract(self.grasps()[0].node if self.kept else node))
        return None

    def refine(self) -> bool:
        """The coarse steps may miss narrow passages: search again from the start
        with fine steps everywhere (the paper's "higher density" remedy), fingers
        free to close anywhere.  False when the steps are fine already."""
        if self.params.fine_all:
            return False
        self.params = self.params._replace(fine_all=True)
        keyset_clear(self.visited)
        self.counters.refinements = 1
        self.best = self.restart_from(self.root)
        return True

    def on_grasp(self, node: int, ptc, info: GraspCheck | None = None) -> bool:
        """A stable grasp at ``node``: keep it, search around it (and, after the
        first, for the best grasp), then retract and search on.  True when the
        run ends (first grasp only, told to stop, ``max_grasps``, or the best
        grasp the navigation function reaches).  ``info``: the grasp's test, if
        not the compiled loop's contact row."""
        s = self.ctx.settings
        first = not self.kept
        self.record_grasp(node, self.info if info is None else info)
        if s.first_grasp_only:
            if self.first_verified():
                return True
            self.best = self.restart_from(self.retract(node))  # no verified path: search on
            return False
        if self.guide.pending and not self.guide_now(ptc, restart=False):
            return True  # told to stop while the guide was built
        if self.nav_done():
            return True
        if self.local_search(node, ptc):
            return True  # told to stop: not asked again
        if self.nav_done():
            return True
        if first and s.best_grasp and self.guide.best is None:
            # (guided, the search's own descent leads to the best reachable grasp)
            self.phase.run(ptc)
        self.since = self.tree.counters[lattice.C_EXP]
        if ptc() or len(self.kept) >= s.max_grasps:
            return True
        # guided, the best reachable grasp not kept yet: down the guide toward it (from
        # the tree's lowest node or the grasp's approach), else the paper's retraction
        if not self.descend(int(self.tree.parent[node])):
            self.best = self.restart_from(self.retract(node))
        return False
