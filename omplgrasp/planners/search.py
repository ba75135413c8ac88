"""One run of the paper's search (:class:`_Search`, the state of a single
:meth:`PotentialBestFirst.solve <omplgrasp.planners.potential_bfs.PotentialBestFirst.solve>`
call): best-first in the compiled loop (:mod:`omplgrasp.planners.lattice`),
then, in Python, the local search around each grasp, retraction, the
refinement to fine steps, the best-grasp phase and the stop rule.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numpy as np

from .. import motion
from ..angles import wrap
from ..candidates import focus_distance
from ..grasp import GraspCheck
from . import lattice
from .base import FoundGrasp
from .best_grasp import BestGraspPhase
from .guide import NavigationGuide
from .keyset import keyset, keyset_add, keyset_clear

if TYPE_CHECKING:
    from .potential_bfs import PotentialBestFirst

#: Slack (cells) of the vectorised bound that picks the kept grasps a new one may
#: be a twin of (:meth:`_Search.record_grasp`; the exact test follows).
TWIN_SLACK = 1e-6

#: The least window (expansions and local-search closings) of ``converge``: a first grasp found at once
#: still leaves the search this much to improve on it.
CONVERGE_MIN_EXPANSIONS = 2000

#: expansions per call of the compiled loop (the termination condition is
#: checked between calls: well under a millisecond apart)
BATCH = 256


class _Tree:
    """Search tree in growable arrays: configuration, parent, ``Vg``, ``near``.

    ``counters`` is shared with the compiled loop (its first entry is the
    number of nodes).
    """

    def __init__(self):
        self.counters = np.zeros(lattice.N_COUNTERS, np.int64)
        self.q = np.empty((4096, 4))
        self.parent = np.empty(4096, np.int64)
        self.vg = np.empty(4096)
        self.near = np.empty(4096)

    @property
    def n(self) -> int:
        return int(self.counters[lattice.C_NODES])

    def reserve(self, extra: int) -> None:
        need = self.n + extra
        if need <= len(self.parent):
            return
        size = max(need, 2 * len(self.parent))
        for name in ("q", "parent", "vg", "near"):
            old = getattr(self, name)
            new = np.empty((size,) + old.shape[1:], old.dtype)
            new[: self.n] = old[: self.n]
            setattr(self, name, new)

    def add(self, q, parent: int, vg: float, near: float) -> int:
        self.reserve(1)
        i = self.n
        self.q[i] = q
        self.parent[i] = parent
        self.vg[i] = vg
        self.near[i] = near
        self.counters[lattice.C_NODES] += 1
        return i

    def path(self, node: int) -> np.ndarray:
        out = []
        while node >= 0:
            out.append(node)
            node = int(self.parent[node])
        return self.q[out[::-1]].copy()


def _rank(g: FoundGrasp) -> tuple:
    """The order of :meth:`PotentialBestFirst.grasps`: nearest the focus point first."""
    return (g.focus_distance, g.potential, g.node)


class _Search(BestGraspPhase, NavigationGuide):
    """One run of the search (the state of a single ``solve`` call)."""

    def __init__(self, planner: PotentialBestFirst, q0: np.ndarray, t0: float):
        self.p = planner
        self.par = planner._resolved
        self.pot = planner._potential
        self.checker = planner._checker
        self.tree = planner._tree
        self.stats = planner._stats
        self.t0 = t0
        self.q0 = np.asarray(q0, float)
        g = planner._gripper
        self.d_min, self.d_max = float(g.min_opening), float(g.max_opening)
        self.fine = self.par["fine_step"]
        self.n_theta = round(2 * math.pi / self.par["theta_step"])
        # epochs of best-first (restarts) are kept apart in one heap by this key offset
        self.span = 4.0 * (len(g.control_template[0]) + 1) * self.pot.penalty
        self.init_best_grasps()
        self.visited = keyset()
        self.closed = keyset()
        self.params = self.search_params()
        #: the frontier's keys and nodes (a binary heap, :meth:`reserve` grows it)
        self.hk: np.ndarray = np.empty(0)
        self.hn: np.ndarray = np.empty(0, np.int64)
        self.first_at: int | None = None
        self.best_seen: tuple | None = None
        self.improved_at: int = 0
        self.init_guide()

    def key(self, q) -> int:
        """The lattice key of ``q``, as the compiled loop makes it."""
        return int(lattice._key(np.asarray(q, float), self.q0, self.params))

    def add(self, q, parent: int, vg: float | None = None, near: float | None = None) -> int:
        if vg is None:
            vg_arr, near_arr = self.pot.values(np.asarray(q, float))
            vg, near = float(vg_arr[0]), float(near_arr[0])
        if vg < self.stats["best_cost"]:
            self.stats["best_cost"] = vg
        return self.tree.add(q, parent, vg, near)

    def steps(self, near: float) -> tuple[float, float, float, bool]:
        """Steps in (x, y), theta and d, and whether the fingers may close:
        coarse far away, fine at the contour (:func:`lattice.steps`)."""
        return lattice.steps(float(near), self.params)

    def expand(self, node: int, steps=None):
        q = self.tree.q[node]
        stp = steps or self.steps(self.tree.near[node])
        test = self.checker.kernel
        out = lattice.expand(q, stp, self.params, self.q0, test.foot, test.grid, self.pot.kernel)
        self.stats["expansions"] += 1
        self.stats["evaluations"] += 8
        self.stats["validity_checks"] += int(out[5])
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
        par = self.par
        r = par["local_search_radius"]
        # slide along the fingers up to half their length, in at most 15 steps a side
        half = 0.5 * self.p._gripper.finger_length / self.fine
        slide = max(r, min(15, int(half)))
        dv_step = max(1.0, half / slide)
        offsets = np.array(
            [
                (du, dv * dv_step, dt)
                for dv in range(-slide, slide + 1)
                for du in range(-r, r + 1)
                for dt in range(-r, r + 1)
                if (du, dv, dt) != (0, 0, 0)
            ],
            float,
        )
        current = gnode
        fargs = self.p._fargs()
        for _ in range(par["focus_descent_steps"]):
            if ptc():
                return True
            if len(self.p._grasps) >= par["max_grasps"]:
                return False
            qg = self.tree.q[current].copy()
            c, s = math.cos(qg[2]), math.sin(qg[2])
            u, v = offsets[:, 0] * self.fine, offsets[:, 1] * self.fine
            pres = np.column_stack(
                [
                    qg[0] + u * c - v * s,
                    qg[1] + u * s + v * c,
                    wrap(qg[2] + offsets[:, 2] * par["theta_step"]),
                    np.full(len(offsets), min(self.d_max, qg[3] + 2 * par["d_step"])),
                ]
            )
            free = motion.motions_free(*fargs, np.repeat(qg[None, :], len(pres), axis=0), pres)
            pres = pres[free]
            self.stats["local_closings"] += len(pres)
            codes, closed, info = self.checker.close_many(pres)
            stable = np.flatnonzero(codes == 0)
            if len(stable) == 0:
                return False
            ok = motion.motions_free(*fargs, pres[stable], closed[stable])
            stable = stable[ok]
            best_node, best_vf = None, focus_distance(self.pot.focus, qg)
            vg_pre, near_pre = self.pot.values(pres[stable])
            vg_closed, near_closed = self.pot.values(closed[stable])
            for j, i in enumerate(stable):
                vf = focus_distance(self.pot.focus, closed[i])
                pre = self.add(pres[i], current, float(vg_pre[j]), float(near_pre[j]))
                g = self.add(closed[i], pre, float(vg_closed[j]), float(near_closed[j]))
                self.record_grasp(g, info[i], vf)
                if vf < best_vf:
                    best_node, best_vf = g, vf
            self.stats["validity_checks"] += int(2 * len(offsets))
            if best_node is None:
                return False
            current = best_node
        return False

    def retract(self, gnode: int) -> int:
        """Follow the highest potential for some steps, fingers opening to the maximum."""
        self.stats["retractions"] += 1
        par = self.par
        k = par["coarse_step"] / self.fine
        big = (par["coarse_step"], k * par["theta_step"], k * par["d_step"], False)
        node = gnode
        for _ in range(par["retraction_steps"]):
            q = self.tree.q[node]
            if q[3] < self.d_max:
                opened = q.copy()
                opened[3] = min(self.d_max, q[3] + 2 * self.par["coarse_step"])
                if self.p.motion_free(q, opened):
                    node = self.add(opened, node)
            nbrs, ok, vg, near, _ = self.expand(node, big)
            ok[6:] = False  # move in x, y, theta; the opening only grows
            if not ok.any():
                break
            k = int(np.argmax(np.where(ok, vg, -np.inf)))
            node = self.add(nbrs[k], node, float(vg[k]), float(near[k]))
        return node

    # -- the frontier (a binary heap in arrays, shared with the compiled loop) -----
    def reserve(self) -> None:
        room = 9 * (BATCH + self.par["random_walk_length"]) + 16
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
        return float(
            lattice.push_restart(
                self.hk, self.hn, self.tree.counters, float(self.tree.vg[node]), node, self.span
            )
        )

    def keep_rank(self, g: FoundGrasp) -> tuple[float, float, float]:
        """The order in which grasps are kept (of twins, and of more than ``max_grasps``):
        nearer the focus point, then (with ``best_grasp``) the larger overlap, then the
        lower potential.  With the best-grasp phase off it is the paper's planner as it
        was: no overlap tie-break."""
        wide = 1.0 if self.par["best_grasp"] else 0.0
        return (g.focus_distance, -wide * g.check.overlap, g.potential)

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
        if self.stats["first_grasp_s"] is None:
            self.stats["first_grasp_s"] = elapsed
        self.stats["stable_contacts"] += 1
        # the guided key holds the navigation value: a grasp reports the paper's Vg
        potential = float(self.tree.vg[gnode]) if self.nav_best is None else self.p._potential.value(q)
        check = info if isinstance(info, GraspCheck) else None

        def checked() -> GraspCheck:
            nonlocal check
            if check is None:
                check = self.checker.result(q, 0, info)
            return check

        grasps = self.p._grasps
        sep, radius = self.par["grasp_separation"], self.p._radius
        if grasps:
            # a vectorised bound picks the kept grasps that may be twins; the exact test
            # below decides, in the order they were kept
            dq = np.array([g.q for g in grasps]) - q
            bound = np.hypot(dq[:, 0], dq[:, 1]) + radius * np.abs(wrap(dq[:, 2]))
            for i in np.flatnonzero(bound < sep + TWIN_SLACK):
                old = grasps[i]
                d = np.asarray(old.q) - q
                if not math.hypot(d[0], d[1]) + radius * abs(float(wrap(d[2]))) < sep:
                    continue
                if vf <= old.focus_distance:  # may be better: the twin's time stays that of the first
                    twin = FoundGrasp(checked(), gnode, potential, vf, old.time_s)
                    if self.keep_rank(twin) < self.keep_rank(old):
                        grasps[i] = twin
                        self.p._note_progress(elapsed)
                return
        found = FoundGrasp(checked(), gnode, potential, vf, elapsed)
        if len(grasps) >= self.par["max_grasps"]:  # full (a local search round records many):
            worst = max(range(len(grasps)), key=lambda i: self.keep_rank(grasps[i]))
            if self.keep_rank(found) < self.keep_rank(grasps[worst]):  # the new one replaces the worst
                grasps[worst] = found
                self.p._note_progress(elapsed)
            return
        grasps.append(found)
        self.stats["grasps_found"] = len(grasps)
        self.p._note_progress(elapsed)

    # -- main loop --------------------------------------------------------------
    def run(self, ptc) -> bool:
        """Search until ``ptc`` or ``max_grasps``; True if the search space was exhausted."""
        par = self.par
        counters = self.tree.counters
        lattice.seed_rng(int(par["seed"]))
        self.hk = np.empty(4096)
        self.hn = np.empty(4096, np.int64)
        counters[lattice.C_HEAP] = 0
        self.nav_pending = par["potential"] == "combined"
        if par["potential"] == "navigation":
            if not self.guide(ptc):
                return False  # told to stop while the navigation function was built
            if self.nav_best is None and par["nav_exhaust"]:
                return True  # exhausted: no goal joined to the start
        self.root = self.add(self.q0, -1)
        self.best = self.restart_from(self.root)
        self.info = np.full(5, np.nan)
        self.k0 = counters.copy()
        self.since = counters[lattice.C_EXP]  # expansions at the last grasp or joining attempt
        self.join_after = par["join_after"]
        self.start_work = self.work()
        self.first_at = self.best_seen = None
        self.improved_at = 0
        try:
            while not ptc():
                if len(self.p._grasps) >= par["max_grasps"] or self.converged() or self.nav_done():
                    return False
                event, node = self.best_first()
                if self.nav_pending and counters[lattice.C_MINIMA] > self.k0[lattice.C_MINIMA]:
                    if not self.guide_now(ptc):
                        return False
                    if self.nav_best is not None:
                        continue  # best-first again, led by the guide
                if event == lattice.EV_GOAL:
                    if self.on_goal(node, ptc):
                        return False
                    continue
                stalled = counters[lattice.C_EXP] - self.since >= self.join_after
                if stalled and not self.p._grasps and par["best_grasp"]:
                    outcome = self.rescue(ptc)
                    if outcome is not None:
                        return outcome
                    if self.p._grasps:
                        continue
                if event == lattice.EV_EMPTY and not self.refine():
                    return True  # the fine lattice is exhausted
                if event == lattice.EV_GRASP and self.on_grasp(node, ptc):
                    return False
            return False
        finally:
            d = counters - self.k0
            for name, c in (
                ("expansions", lattice.C_EXP),
                ("evaluations", lattice.C_EVAL),
                ("validity_checks", lattice.C_CHECKS),
                ("contacts", lattice.C_CONTACTS),
                ("unstable_contacts", lattice.C_UNSTABLE),
                ("local_minima", lattice.C_MINIMA),
            ):
                self.stats[name] += int(d[c])

    def done(self) -> int:
        """Expansions of this solve so far (compiled and local)."""
        c = lattice.C_EXP
        return self.stats["expansions"] + int(self.tree.counters[c] - self.k0[c])

    def work(self) -> int:
        """The clock of ``converge``: expansions and the local searches' closings."""
        return self.done() + self.stats["local_closings"]

    def converged(self) -> bool:
        """Whether the nearest grasp has not improved for ``converge`` times the work
        the first grasp took (at least :data:`CONVERGE_MIN_EXPANSIONS`)."""
        par = self.par
        if par["converge"] <= 0 or not self.p._grasps:
            return False
        nearest = min(_rank(g)[:2] for g in self.p._grasps)  # the best, as grasps() orders
        now = self.work()
        if self.first_at is None:
            self.first_at = max(1, now - self.start_work)
        if self.best_seen is None or nearest < self.best_seen:
            self.best_seen, self.improved_at = nearest, now
            return False
        if now - self.improved_at >= max(par["converge"] * self.first_at, CONVERGE_MIN_EXPANSIONS):
            self.stats["converged"] = True
            return True
        return False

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
            self.checker.kernel,
            self.pot.kernel,
            self.info,
        )
        return event, node

    def rescue(self, ptc) -> bool | None:
        """No grasp after ``join_after`` expansions: join the lattice's grasps to what
        the search has covered (again after twice as many expansions, so that the
        search keeps most of the time), and go on from the best of them as from a
        grasp of the search.  Returns the run's result when it ends, else None."""
        par = self.par
        self.since = self.tree.counters[lattice.C_EXP]
        self.join_after *= 2
        self.best_grasps(ptc, rescue=True)
        if self._enum is not None and not self._enum and self._enum_full:
            self.p._reason = (
                f"no stable grasp on a lattice over the whole target ({self._enum_text}); "
                f"the search stopped there after {self.done()} expansions without one; "
                "this does not prove that none exists"
            )
            return True
        if not self.p._grasps:
            return None
        node = self.p.grasps()[0].node
        self.local_search(node, ptc)
        first = par["first_grasp_only"]
        if (first and self.first_verified()) or ptc() or len(self.p._grasps) >= par["max_grasps"]:
            return False
        # from the best grasp; in first-grasp mode, without a verified one, from where it was
        self.best = self.restart_from(self.retract(self.p.grasps()[0].node if self.p._grasps else node))
        return None

    def first_verified(self) -> bool:
        """First-grasp mode: whether a grasp kept has a verified path from the start
        (:meth:`~omplgrasp.planners.GraspPlanner.verifies`).  The grasps without one
        are dropped (``unverified_grasps`` counts them), so that the search goes on
        and a twin of one of them found later is a new grasp."""
        for g in self.p.grasps():
            if self.p.verifies(g):
                return True
            self.p._grasps.remove(g)
            self.stats["unverified_grasps"] += 1
        self.stats["grasps_found"] = len(self.p._grasps)
        return False

    def refine(self) -> bool:
        """The coarse steps may miss narrow passages: search again from the start
        with fine steps everywhere (the paper's "higher density" remedy), fingers
        free to close anywhere.  False when the steps are fine already."""
        if self.params.fine_all:
            return False
        self.params = self.params._replace(fine_all=True)
        keyset_clear(self.visited)
        self.stats["refinements"] = 1
        self.best = self.restart_from(self.root)
        return True

    def on_grasp(self, node: int, ptc, info: GraspCheck | None = None) -> bool:
        """A stable grasp at ``node``: keep it, search around it (and, after the
        first, for the best grasp), then retract and search on.  True when the
        run ends (first grasp only, told to stop, ``max_grasps``, or the best
        grasp the navigation function reaches).  ``info``: the grasp's test, if
        not the compiled loop's contact row."""
        par = self.par
        first = not self.p._grasps
        self.record_grasp(node, self.info if info is None else info)
        if par["first_grasp_only"]:
            if self.first_verified():
                return True
            self.best = self.restart_from(self.retract(node))  # no verified path: search on
            return False
        if self.nav_pending and not self.guide_now(ptc, restart=False):
            return True  # told to stop while the guide was built
        if self.nav_done():
            return True
        if self.local_search(node, ptc):
            return True  # told to stop: not asked again
        if self.nav_done():
            return True
        if first and par["best_grasp"] and self.nav_best is None:
            # (guided, the search's own descent leads to the best reachable grasp)
            self.best_grasps(ptc)
        self.since = self.tree.counters[lattice.C_EXP]
        if ptc() or len(self.p._grasps) >= par["max_grasps"]:
            return True
        self.best = self.restart_from(self.retract(node))
        return False

    def search_params(self) -> lattice.SearchParams:
        """The settings the compiled loop reads."""
        par = self.par
        return lattice.SearchParams(
            fine=float(self.fine),
            theta_step=float(par["theta_step"]),
            d_step=float(par["d_step"]),
            coarse_step=float(par["coarse_step"]),
            coarse_theta_step=float(par["coarse_theta_step"]),
            near_distance=float(par["near_distance"]),
            far_distance=float(par["far_distance"]),
            close_distance=float(par["close_distance"]),
            d_min=self.d_min,
            d_max=self.d_max,
            stall_expansions=int(par["stall_expansions"]),
            n_theta=int(self.n_theta),
            walk_length=int(par["random_walk_length"]),
            epoch_span=float(self.span),
            fine_all=False,
        )
