"""The paper's grasp planner as an OMPL planner.

Best-first search with backtracking over a lattice of gripper configurations
``q = (x, y, theta, d)``, guided by the potential ``Vg`` of control points in
two workspace fields (attraction to the target's border and to the focus
point), as Barraquand and Latombe's best-first planner with randomized escape
from local minima, specialised for grasping:

* the step shrinks as the fingers near the target (coarse far away, fine at
  the contour) and the fingers close when they reach the border;
* a configuration where both inner faces touch the target is a grasp; it is
  tested for frictionless stability and an unstable one is passed by;
* after a stable grasp, a local exhaustive search around it collects more;
* after the first one, the best-grasp phase: the stable grasps of a lattice
  over the whole target (:func:`omplgrasp.candidates.enumerate_lattice`) that
  are nearer the focus point than the best found are joined to the search
  tree by free motions, best first (``best_grasp``);
* then retraction (the fields repel: the neighbour of highest potential, for a
  number of steps, fingers opening to the maximum) and best-first again, until
  the termination condition or ``max_grasps``;
* when best-first stalls in a local minimum, a random walk escapes it.

The planner talks to the problem through OMPL only: it takes the grid, the
gripper, the stability test and the fields from the problem's model on its
space information (:func:`omplgrasp.model.model_of`) and evaluates
configurations in batches in compiled code.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from ompl import base as ob

from ..ompl.space import GraspSpace
from ..settings.limits import CONVERGE
from .base import FoundGrasp, GraspPlanner
from .bfs_params import BOUNDS, CHOICES, PARAMETERS, TABLE, ZERO_MEANS
from .context import SearchContext, SearchCounters
from .search import GraspSearch

__all__ = ["PotentialBestFirst", "FoundGrasp", "PARAMETERS", "TABLE", "navigation_of"]


def parameters_table() -> str:
    """The table of the parameters in docs/CONFIGURATION.md, made from :data:`TABLE`.

    Returns
    -------
    str
        A Markdown table: name, type, default (``derived``: at ``setup()``,
        from the gripper and the other parameters), range and meaning.
    """

    def num(v) -> str:
        return "2 pi" if isinstance(v, float) and abs(v - 2 * math.pi) < 1e-12 else f"{v:g}"

    rows = ["| parameter | type | default | range | meaning |", "|---|---|---|---|---|"]
    for name, p in TABLE.items():
        if p.default is None:
            default = "derived"
        elif p.type is bool:
            default = str(p.default).lower()
        elif p.type is str:
            default = str(p.default)
        else:
            default = f"{p.default:g}"
        open_low = p.type is float and p.low == 0 and name not in ZERO_MEANS  # 0 is refused
        span = "" if p.low is None else f"{'(' if open_low else '['}{num(p.low)}, {num(p.high)}]"
        rows.append(f"| `{name}` | {p.type.__name__} | {default} | {span} | {p.help} |")
    return "\n".join(rows) + "\n"


class PotentialBestFirst(GraspPlanner):
    """Best-first grasp planner on artificial grid fields (an ``ob.Planner``).

    Parameters
    ----------
    si : ob.SpaceInformation
        Of a problem of :func:`omplgrasp.build_problem` (its model:
        :func:`omplgrasp.model.model_of`).
    params : dict, optional
        Values for :data:`PARAMETERS`; the rest are derived in ``setup()``.
    """

    PARAMETERS = PARAMETERS
    BOUNDS, CHOICES, ZERO_MEANS = BOUNDS, CHOICES, ZERO_MEANS
    config_name = "potential_bfs"
    needs_graspable_contour = True
    has_search_tree = True
    counts_own_checks = True
    #: one good grasp per object: the lattice's grasps after 3000 expansions without one
    #: (eight frictionless coins took 16.2 s with 20000 and 6.6 s with 3000, the same 7 picked);
    #: the stop is the config's (``converged``: near the focus point, not the first rim pinch)
    pick_params = {"join_after": 3000}

    def __init__(self, si, params: dict | None = None):
        super().__init__(si, "PotentialBestFirst")
        self._si = si
        self._params: dict = {}
        for key, value in (params or {}).items():
            self.set_param(key, value)
        self._ready = False
        self._context: SearchContext | None = None  # made by setup()
        self.clear()

    # -- settings ------------------------------------------------------------
    def set_param(self, name: str, value) -> None:
        """Set a parameter by name (see :data:`PARAMETERS`)."""
        self._params[name] = self.check_param(name, value)
        self._ready = False
        self.setName(self._display_name())

    def reseed(self, seed: int) -> None:
        """A new seed for the random walks (the name stays: a benchmark's runs differ by seed)."""
        self._params["seed"] = self.check_param("seed", seed)
        self._ready = False

    def params(self) -> dict:
        """The parameters in force (after ``setup()``, derived ones included)."""
        return self._context.settings.as_dict() if self._ready else dict(self._params)

    def _display_name(self) -> str:
        # The wheel binds no ParamSet: the parameters given (but the seed) go into
        # the name, so that a benchmark log says what ran.
        shown = {k: v for k, v in self._params.items() if k != "seed"}
        if not shown:
            return "PotentialBestFirst"
        parts = [f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in sorted(shown.items())]
        return "PotentialBestFirst[" + ",".join(parts) + "]"

    def setup(self):
        super().setup()
        self._context = SearchContext.build(self._si, self._params)
        self._ready = True

    def clear(self):
        super().clear()
        self._search: GraspSearch | None = None  # the search of the solves since the last clear
        self._pis_used = False

    @property
    def context(self) -> SearchContext | None:
        """The search's context (settings, checker, potential, collider) made by the
        last ``setup()``; None before it, or after a parameter changed."""
        return self._context if self._ready else None

    # -- results -------------------------------------------------------------
    def grasps(self) -> list[FoundGrasp]:
        """Every stable grasp found, best (closest to the focus point) first."""
        return self._search.grasps() if self._search is not None else []

    def reason(self) -> str | None:
        """Why the last solve ended without a grasp, when the planner knows more than its status."""
        return self._search.reason if self._search is not None else None

    def stats(self) -> dict:
        """Counters of the solves since the last ``clear`` (up to date during a solve):
        expansions, evaluations, validity_checks, local_minima, retractions,
        grasps_found, best_cost, first_grasp_s, solve_s, ... (:class:`SearchCounters
        <omplgrasp.planners.context.SearchCounters>`)."""
        counters = self._search.counters if self._search is not None else SearchCounters()
        return counters.as_dict()

    def search_tree(self) -> tuple[np.ndarray, np.ndarray]:
        """``(states (N, 4), parents (N,))`` of the search tree; the root's parent is -1.

        (Overriding ``getPlannerData`` aborts the process in the wheel.)
        """
        if self._search is None:
            return np.empty((0, 4)), np.empty(0, np.int64)
        tree = self._search.tree
        return tree.q[: tree.n].copy(), tree.parent[: tree.n].copy()

    def progress(self) -> list[tuple[float, int, float, float]]:
        """``(seconds since solve began, grasps found, focus distance and overlap of
        the best grasp)`` after each change of the grasps in the last solve."""
        return list(self._search.progress) if self._search is not None else []

    def path_to(self, node: int) -> np.ndarray:
        """The tree path from the start to ``node`` (not shortcut)."""
        if self._search is None:
            raise IndexError(f"node {node}: the planner has no search tree (no solve since clear)")
        return self._search.tree.path(node)

    def grasp_path(self, found: FoundGrasp) -> np.ndarray | None:
        """The tree path to ``found``, shortcut as the solution is (``shortcut``)."""
        if found.node < 0:
            return None
        path = self.path_to(found.node)
        shortcut = self._context.settings.shortcut if self._ready else self._params.get("shortcut", True)
        return self.shortcut_path(path) if shortcut else path

    @classmethod
    def configured_params(cls, params: Mapping, *, stop: str, seed: int) -> dict:
        """``params`` with ``planner.seed`` and the parameters of ``planner.stop``
        (``first``: ``first_grasp_only``, ``converged``: ``converge``), unless they are set."""
        params = dict(params)
        params.setdefault("seed", seed)
        if stop == "first":
            params.setdefault("first_grasp_only", True)
        elif stop == "converged":
            params.setdefault("converge", CONVERGE)
        return params

    @property
    def exhausted_code(self) -> str:
        """``navigation_exhausted`` when the search ended because the navigation function
        joined no goal to the start (``nav_exhaust``), else ``lattice_exhausted``."""
        search = self._search
        return (
            "navigation_exhausted"
            if search is not None and search.navigation_exhausted
            else "lattice_exhausted"
        )

    def failure_reason(self, exhausted: bool) -> str:
        """Why the last solve found no grasp: the time limit, or the lattice it exhausted
        (and what the navigation function covered when it joined no goal to the start)."""
        text = self._failure_reason(exhausted)
        search = self._search
        if search is not None and search.note and not search.navigation_exhausted:
            text = f"{text}; {search.note}"
        return text

    def _failure_reason(self, exhausted: bool) -> str:
        expansions = self._search.counters.expansions if self._search is not None else 0
        if exhausted and self.reason():
            return self.reason()
        if not exhausted:
            return f"no stable grasp within the time limit ({expansions} expansions)"
        s = self._context.settings  # the settings of the last solve
        steps = (
            f"x, y steps {s.coarse_step:g} far from the target and {s.fine_step:g} near it, then "
            f"{s.fine_step:g} everywhere; rotation steps {s.coarse_theta_step:.3g} and "
            f"{s.theta_step:.3g} rad; opening step {s.d_step:g}; lengths in cells; "
            f"{expansions} expansions"
        )
        return (
            f"the search exhausted the configurations reachable on its lattice without a stable grasp "
            f"({steps}); this does not prove that none exists"
        )

    # -- the search ------------------------------------------------------------
    def solve(self, ptc):
        if not self._ready:
            self.setup()
        pis = self.getPlannerInputStates()
        if self._pis_used:
            pis.restart()
        start_state = pis.nextStart()
        self._pis_used = True
        if start_state is None:
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
        q0 = GraspSpace.get_q(start_state)
        ctx = self._context
        if not ctx.collider.is_free(q0):
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
        if self._search is None or self._search.ctx is not ctx:
            self._search = GraspSearch(ctx)
        self._search.rank = self.grasp_rank
        outcome = self._search.run(ptc, np.array(q0, float), verify=self.verifies)
        if not outcome.grasps:
            return ob.PlannerStatus(
                ob.PlannerStatus.INFEASIBLE if outcome.exhausted else ob.PlannerStatus.TIMEOUT
            )
        path = self._search.tree.path(outcome.grasps[0].node)
        if ctx.settings.shortcut:
            path = self.shortcut_path(path)
        pdef = self.getProblemDefinition()
        pdef.addSolutionPath(GraspSpace.array_to_path(self._si, path), False, 0.0, self.getName())
        return ob.PlannerStatus(ob.PlannerStatus.EXACT_SOLUTION)

    def shortcut_path(self, path: np.ndarray) -> np.ndarray:
        """The tree path shortened by greedy shortcuts, from the start and then
        from the end (deterministic; every kept motion is checked)."""
        return self._context.shortcut(path)


def navigation_of(problem, params: Mapping | None = None):
    """The navigation function ``potential: navigation`` builds on ``problem``.

    Parameters
    ----------
    problem : omplgrasp.problem.GraspProblem
        The problem (its start, model and space information).
    params : mapping, optional
        ``planner.params`` of the paper's planner (``nav_orientations``,
        ``nav_cell``, ``nav_whole_cells``).

    Returns
    -------
    omplgrasp.navigation.Navigation
        Built as the guided search builds it, from the problem's start.
    """
    planner = PotentialBestFirst(problem.si, {**dict(params or {}), "potential": "navigation"})
    planner.setup()
    search = GraspSearch(planner.context)
    search.begin(np.array(problem.start, float))
    search.guide.build(lambda: False)
    return search.guide.nav
