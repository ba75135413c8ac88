"""What the paper's search works with and in: its context (settings, the problem's
tests, the compiled loop's settings), its counters and its tree.

:class:`SearchContext` is frozen and made once per :meth:`PotentialBestFirst.setup()
<omplgrasp.planners.potential_bfs.PotentialBestFirst.setup>`;
:class:`~omplgrasp.planners.search.GraspSearch` and its collaborators
(:class:`~omplgrasp.planners.best_grasp.BestGraspPhase`,
:class:`~omplgrasp.planners.guide.NavigationGuide`) read it and never change
it.  :class:`SearchCounters`, :class:`SearchTree` and :class:`GraspSet` are the
search's own; :class:`SearchOutcome` is what a run ends with.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from ompl import base as ob

from ..angles import wrap
from ..collision import GridCollider
from ..grasp import GraspCheck, GraspChecker
from ..gripper import Gripper
from ..model import model_of
from ..potential import Potential
from . import lattice
from .base import FoundGrasp
from .bfs_params import Settings, resolve_settings

__all__ = [
    "SearchContext",
    "SearchCounters",
    "NavigationCounters",
    "SearchTree",
    "GraspSet",
    "SearchOutcome",
    "rank",
    "TWIN_SLACK",
]

#: Shortcut paths :class:`SearchContext` keeps (the oldest goes first).
SHORTCUTS_KEPT = 8

#: Slack (cells) of the vectorised bound that picks the kept grasps a new one may
#: be a twin of (:meth:`GraspSet.offer`; the exact test follows).
TWIN_SLACK = 1e-6


@dataclass(frozen=True)
class SearchContext:
    """Everything a search reads and none changes: made in the planner's ``setup()``.

    Attributes
    ----------
    settings : Settings
        The planner's parameters, resolved.
    si : ob.SpaceInformation
        The problem's space information.
    gripper : Gripper
        The gripper (cells).
    collider : GridCollider
        The footprint against the grid.
    checker : GraspChecker
        The problem's one stability test (``min_overlap``, ``friction``).
    potential : Potential
        ``Vg`` with the settings' ``alpha`` and ``beta``.
    lattice : omplgrasp.planners.lattice.SearchParams
        The compiled loop's settings at the start of a run.
    """

    settings: Settings
    si: ob.SpaceInformation
    gripper: Gripper
    collider: GridCollider
    checker: GraspChecker
    potential: Potential
    lattice: lattice.SearchParams
    #: :meth:`shortcut`'s results by path (the solution and its re-checks ask for one path
    #: more than once)
    shortcuts: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @classmethod
    def build(cls, si: ob.SpaceInformation, params: Mapping[str, object]) -> SearchContext:
        """The context of the problem on ``si`` (:func:`omplgrasp.model.model_of`).

        Parameters
        ----------
        si : ob.SpaceInformation
            Of a problem of :func:`omplgrasp.build_problem`.
        params : mapping
            The planner's checked parameters (:func:`~omplgrasp.planners.bfs_params.resolve_settings`).

        Returns
        -------
        SearchContext
        """
        model = model_of(si)
        gripper, base = model.gripper, model.potential
        s = resolve_settings(params, gripper, base, model.scene.shape)
        if s.alpha == base.alpha and s.beta == base.beta:
            potential = base
        else:
            potential = Potential(gripper, base.border, base.focus, alpha=s.alpha, beta=s.beta)
        # epochs of best-first (restarts) are kept apart in one heap by this key offset
        span = 4.0 * (len(gripper.control_template[0]) + 1) * potential.penalty
        params = lattice.SearchParams(
            fine=float(s.fine_step),
            theta_step=float(s.theta_step),
            d_step=float(s.d_step),
            coarse_step=float(s.coarse_step),
            coarse_theta_step=float(s.coarse_theta_step),
            near_distance=float(s.near_distance),
            far_distance=float(s.far_distance),
            close_distance=float(s.close_distance),
            d_min=float(gripper.min_opening),
            d_max=float(gripper.max_opening),
            stall_expansions=int(s.stall_expansions),
            n_theta=int(round(2 * math.pi / s.theta_step)),
            walk_length=int(s.random_walk_length),
            epoch_span=float(span),
            fine_all=False,
        )
        return cls(s, si, gripper, model.collider, model.checker, potential, params)

    @property
    def radius(self) -> float:
        """The gripper's radius (cells per radian of footprint travel)."""
        return self.gripper.radius

    @cached_property
    def motion_args(self) -> tuple:
        """The exact motion test's arguments: the footprint templates and the grid."""
        return self.collider.foot, self.collider.grid

    def shortcut(self, path: np.ndarray) -> np.ndarray:
        """``path`` shortened by greedy shortcuts, from the start and then from the
        end (deterministic; every kept motion is checked).

        Parameters
        ----------
        path : (N, 4) array
            A free path.

        Returns
        -------
        (M, 4) ndarray
        """
        path = np.ascontiguousarray(path, float)
        if len(path) < 3:
            return path
        key = path.tobytes()
        done = self.shortcuts.get(key)
        if done is not None:
            return done.copy()
        collider = self.collider
        short = path[collider.shortcut(path)]
        back = np.ascontiguousarray(short[::-1])
        short = np.ascontiguousarray(back[collider.shortcut(back)][::-1])
        if collider.path_free(short) >= 0:
            short = path  # cannot happen: every jump was checked
        if len(self.shortcuts) >= SHORTCUTS_KEPT:
            del self.shortcuts[next(iter(self.shortcuts))]
        self.shortcuts[key] = short.copy()
        return short


@dataclass
class NavigationCounters:
    """What the navigation guide measured (``planner.params.potential: navigation``, ``combined``).

    Attributes
    ----------
    navigation_s : float
        Seconds to build the navigation function.
    navigation : str
        What its bitmap covered.
    nav_best : float or None
        The rank score of the best goal it joins to the start (None: none).
    nav_reached : bool
        The search ended within reach of that goal.
    nav_joined : int
        Goal cells whose grasps the search joined.
    """

    navigation_s: float
    navigation: str
    nav_best: float | None
    nav_reached: bool = False
    nav_joined: int = 0


@dataclass
class SearchCounters:
    """Counters of a search (the keys of :meth:`PotentialBestFirst.stats
    <omplgrasp.planners.potential_bfs.PotentialBestFirst.stats>`; cells, seconds).

    Attributes
    ----------
    expansions, evaluations, validity_checks, local_minima, retractions, stable_contacts,
    refinements, best_candidates, best_tried, best_joined, connects, contacts,
    unstable_contacts, grasps_found, unverified_grasps, local_closings : int
        Counts of the search's steps and tests.
    converged : bool
        ``converge`` ended the search.
    best_cost : float
        The lowest ``Vg`` of a tree node.
    first_grasp_s : float or None
        Seconds to the first stable grasp.
    solve_s : float
        Seconds of the last run.
    navigation : NavigationCounters or None
        The navigation guide's, once it was built.
    """

    expansions: int = 0
    evaluations: int = 0
    validity_checks: int = 0
    local_minima: int = 0
    retractions: int = 0
    stable_contacts: int = 0
    refinements: int = 0
    best_candidates: int = 0
    best_tried: int = 0
    best_joined: int = 0
    connects: int = 0
    contacts: int = 0
    unstable_contacts: int = 0
    grasps_found: int = 0
    unverified_grasps: int = 0
    converged: bool = False
    local_closings: int = 0
    best_cost: float = math.inf
    first_grasp_s: float | None = None
    solve_s: float = 0.0
    navigation: NavigationCounters | None = field(default=None)

    def add_compiled(self, delta: np.ndarray) -> None:
        """Add the compiled loop's counts (a difference of its ``lattice.C_*`` counters)."""
        self.expansions += int(delta[lattice.C_EXP])
        self.evaluations += int(delta[lattice.C_EVAL])
        self.validity_checks += int(delta[lattice.C_CHECKS])
        self.contacts += int(delta[lattice.C_CONTACTS])
        self.unstable_contacts += int(delta[lattice.C_UNSTABLE])
        self.local_minima += int(delta[lattice.C_MINIMA])

    def as_dict(self) -> dict[str, object]:
        """The counters by name, as the result JSON and the benchmark read them: the
        guide's only once it was built, ``nav_reached`` only when true and
        ``nav_joined`` only when it joined any.

        Returns
        -------
        dict
        """
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "navigation"}
        nav = self.navigation
        if nav is not None:
            out.update(navigation_s=nav.navigation_s, navigation=nav.navigation, nav_best=nav.nav_best)
            if nav.nav_reached:
                out["nav_reached"] = True
            if nav.nav_joined:
                out["nav_joined"] = nav.nav_joined
        return out


class SearchTree:
    """The search tree in growable arrays: configuration, parent, ``Vg`` and border
    distance (``near``) of each node.

    ``counters`` is shared with the compiled loop (the ``lattice.C_*`` entries;
    the first is the number of nodes).
    """

    def __init__(self) -> None:
        self.counters = np.zeros(lattice.N_COUNTERS, np.int64)
        self.q = np.empty((4096, 4))
        self.parent = np.empty(4096, np.int64)
        self.vg = np.empty(4096)
        self.near = np.empty(4096)

    @property
    def n(self) -> int:
        """The number of nodes."""
        return int(self.counters[lattice.C_NODES])

    def reserve(self, extra: int) -> None:
        """Room for ``extra`` more nodes."""
        need = self.n + extra
        if need <= len(self.parent):
            return
        size = max(need, 2 * len(self.parent))
        for name in ("q", "parent", "vg", "near"):
            old = getattr(self, name)
            new = np.empty((size,) + old.shape[1:], old.dtype)
            new[: self.n] = old[: self.n]
            setattr(self, name, new)

    def add(self, q: np.ndarray, parent: int, vg: float, near: float) -> int:
        """A new node (its index)."""
        self.reserve(1)
        i = self.n
        self.q[i] = q
        self.parent[i] = parent
        self.vg[i] = vg
        self.near[i] = near
        self.counters[lattice.C_NODES] += 1
        return i

    def path(self, node: int) -> np.ndarray:
        """The configurations from the root to ``node`` (an (N, 4) copy)."""
        out = []
        while node >= 0:
            out.append(node)
            node = int(self.parent[node])
        return self.q[out[::-1]].copy()


def rank(g: FoundGrasp) -> tuple:
    """The order of :meth:`GraspSet.ranked`: nearest the focus point first."""
    return (g.focus_distance, g.potential, g.node)


@dataclass(frozen=True)
class SearchOutcome:
    """What a run of :class:`GraspSearch` ends with.

    Attributes
    ----------
    grasps : tuple of FoundGrasp
        The grasps kept, best (nearest the focus point) first.
    progress : tuple of tuple
        ``(seconds, grasps kept, focus distance and overlap of the best)`` after each change.
    reason : str or None
        Why the search ended without a grasp, when it knows more than ``exhausted``.
    exhausted : bool
        It searched all it had (the fine lattice, the whole-target lattice, or the
        navigation function with ``nav_exhaust``), not a proof.
    note : str
        What the navigation function covered when it joined no goal to the start.
    navigation_exhausted : bool
        The search ended there (``nav_exhaust``).
    """

    grasps: tuple[FoundGrasp, ...]
    progress: tuple[tuple[float, int, float, float], ...]
    reason: str | None
    exhausted: bool
    note: str
    navigation_exhausted: bool


class GraspSet:
    """The stable grasps a search keeps, and the progress of the best of them.

    Grasps closer than ``grasp_separation`` (footprint travel, cells) are
    twins; of twins the one nearer the focus point is kept (with
    ``best_grasp``, the larger overlap when they are as near).  With
    ``max_grasps`` kept, a new grasp replaces the worst of them if it is better.

    Parameters
    ----------
    settings : Settings
        ``grasp_separation``, ``max_grasps`` and ``best_grasp`` are read.
    radius : float
        The gripper's radius (cells per radian of footprint travel).
    """

    def __init__(self, settings: Settings, radius: float):
        self.settings = settings
        self.radius = radius
        #: the grasps kept, in the order they were kept
        self.kept: list[FoundGrasp] = []
        #: ``(seconds, grasps kept, focus distance and overlap of the best)`` after each change
        self.progress: list[tuple[float, int, float, float]] = []

    def ranked(self) -> list[FoundGrasp]:
        """The grasps kept, best (nearest the focus point) first (:func:`rank`)."""
        return sorted(self.kept, key=rank)

    def keep_rank(self, g: FoundGrasp) -> tuple[float, float, float]:
        """The order in which grasps are kept (of twins, and of more than ``max_grasps``):
        nearer the focus point, then (with ``best_grasp``) the larger overlap, then the
        lower potential.  With the best-grasp phase off it is the paper's planner as it
        was: no overlap tie-break."""
        wide = 1.0 if self.settings.best_grasp else 0.0
        return (g.focus_distance, -wide * g.check.overlap, g.potential)

    def offer(
        self,
        q: np.ndarray,
        node: int,
        potential: float,
        vf: float,
        elapsed: float,
        checked: Callable[[], GraspCheck],
    ) -> None:
        """Keep the stable grasp at ``q`` (tree node ``node``, ``Vg`` ``potential``, focus
        distance ``vf``, found ``elapsed`` seconds into the run) if it is new, or a better
        twin of one kept, or better than the worst of ``max_grasps``.  ``checked`` makes its
        :class:`GraspCheck`, asked only when it is kept or its overlap decides."""
        grasps = self.kept
        sep, radius = self.settings.grasp_separation, self.radius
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
                    twin = FoundGrasp(checked(), node, potential, vf, old.time_s)
                    if self.keep_rank(twin) < self.keep_rank(old):
                        grasps[i] = twin
                        self._note(elapsed)
                return
        found = FoundGrasp(checked(), node, potential, vf, elapsed)
        if len(grasps) >= self.settings.max_grasps:  # full (a local search round records many):
            worst = max(range(len(grasps)), key=lambda i: self.keep_rank(grasps[i]))
            if self.keep_rank(found) < self.keep_rank(grasps[worst]):  # the new one replaces the worst
                grasps[worst] = found
                self._note(elapsed)
            return
        grasps.append(found)
        self._note(elapsed)

    def trim(self) -> None:
        """Keep the best ``max_grasps`` (in :meth:`keep_rank` order)."""
        kept = sorted(self.kept, key=self.keep_rank)
        del kept[self.settings.max_grasps :]
        self.kept[:] = kept

    def _note(self, elapsed: float) -> None:
        best = min(self.kept, key=rank)
        self.progress.append((elapsed, len(self.kept), best.focus_distance, float(best.check.overlap)))
