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
import time
from collections.abc import Mapping

import numpy as np
from ompl import base as ob

from .. import motion
from ..errors import PlanningError
from ..model import model_of
from ..ompl.space import GraspSpace
from ..potential import Potential
from .base import FoundGrasp, GraspPlanner
from .bfs_params import _DEFAULTS, BOUNDS, CHOICES, NAV_CELLS, PARAMETERS, TABLE, ZERO_MEANS
from .search import _rank, _Search, _Tree

__all__ = ["PotentialBestFirst", "FoundGrasp", "PARAMETERS", "TABLE", "navigation_of"]


def parameters_table() -> str:
    """The README's table of the parameters, made from :data:`TABLE`.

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
        self.clear()

    # -- settings ------------------------------------------------------------
    @staticmethod
    def check_param(name: str, value):
        """The value converted to the parameter's type, or a :class:`PlanningError`.

        Parameters
        ----------
        name : str
            One of :data:`PARAMETERS`.
        value : object
            The value given.

        Returns
        -------
        object
            The value as the planner takes it.
        """
        if name not in PARAMETERS:
            raise PlanningError(
                f"planner.params.{name}: unknown parameter of potential_bfs; valid: {', '.join(PARAMETERS)}"
            )
        from ..config import _fmt

        kind = PARAMETERS[name][0]
        shown = _fmt(value)
        if kind is str:
            if value not in CHOICES[name]:
                raise PlanningError(
                    f"planner.params.{name}: {shown} must be one of {', '.join(CHOICES[name])}"
                )
            return value
        if kind is bool:
            ok = isinstance(value, bool)
        elif kind is int:
            ok = isinstance(value, int) and not isinstance(value, bool) and value >= 0
        else:
            ok = (
                isinstance(value, (int, float))
                and not isinstance(value, bool)
                and (isinstance(value, int) or math.isfinite(value))
                and (value > 0 or (value == 0 and name in ZERO_MEANS))
            )
        if not ok:
            positive = "a number >= 0" if name in ZERO_MEANS else "a number > 0"
            want = {bool: "true or false", int: "an integer >= 0", float: positive}[kind]
            raise PlanningError(f"planner.params.{name}: {shown} must be {want}")
        lo, hi = BOUNDS.get(name, (-math.inf, math.inf))
        if value > hi:
            raise PlanningError(f"planner.params.{name}: {shown} must be at most {_fmt(hi)}")
        if value < lo:
            raise PlanningError(f"planner.params.{name}: {shown} must be at least {_fmt(lo)}")
        return kind(value)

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
        return dict(self._resolved) if self._ready else dict(self._params)

    def _display_name(self) -> str:
        # The wheel binds no ParamSet: non-default values go into the name, so
        # that a benchmark log says what ran.
        shown = {k: v for k, v in self._params.items() if k != "seed"}
        if not shown:
            return "PotentialBestFirst"
        parts = [f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in sorted(shown.items())]
        return "PotentialBestFirst[" + ",".join(parts) + "]"

    def setup(self):
        super().setup()
        model = model_of(self._si)
        collider = model.collider
        self._collider = collider
        gripper = model.gripper
        base = model.potential
        p = dict(_DEFAULTS)
        p.update(self._params)
        radius = gripper.radius
        fine = p["fine_step"]
        p.setdefault("coarse_step", float(max(fine, round(gripper.finger_length / 6 / fine) * fine)))
        # coarse steps are whole multiples of the fine step (one lattice)
        p["coarse_step"] = max(fine, round(p["coarse_step"] / fine) * fine)
        # the lattice key holds 12 bits of orientation
        n_theta = min(4096, max(8, int(math.ceil(2 * math.pi * radius / fine))))
        p.setdefault("theta_step", 2 * math.pi / n_theta)
        p["theta_step"] = 2 * math.pi / min(4096, max(1, round(2 * math.pi / p["theta_step"])))
        p.setdefault("d_step", 2 * fine)
        # the lattice key holds 10 bits of opening: at most 511 half d-steps
        p["d_step"] = max(p["d_step"], 2 * (gripper.max_opening - gripper.min_opening) / 511)
        p.setdefault("near_distance", 2 * p["coarse_step"])
        p.setdefault("far_distance", max(p["near_distance"], gripper.finger_length))
        m = max(1, round(p.setdefault("coarse_theta_step", math.pi / 8) / p["theta_step"]))
        p["coarse_theta_step"] = m * p["theta_step"]
        p.setdefault("close_distance", p["coarse_step"])
        p.setdefault("grasp_separation", float(gripper.finger_thickness))
        h, w = model.scene.shape
        cell = 1
        while p["nav_orientations"] * (-(-h // cell)) * (-(-w // cell)) > NAV_CELLS:
            cell += 1
        p.setdefault("nav_cell", cell)
        p.setdefault("alpha", base.alpha)
        p.setdefault("beta", base.beta)
        self._resolved = p
        if p["alpha"] == base.alpha and p["beta"] == base.beta:
            self._potential = base
        else:
            self._potential = Potential(gripper, base.border, base.focus, alpha=p["alpha"], beta=p["beta"])
        self._checker = model.checker  # the problem's one stability test (min_overlap, friction)
        self._gripper = gripper
        self._radius = radius
        self._ready = True

    def clear(self):
        super().clear()
        self._tree = _Tree()
        self._grasps: list[FoundGrasp] = []
        self._reason: str | None = None
        self._nav_note = ""  # the navigation function joined no goal to the start
        self._nav_exhausted = False  # ... and the search ended there (nav_exhaust)
        self._stats = {
            "expansions": 0,
            "evaluations": 0,
            "validity_checks": 0,
            "local_minima": 0,
            "retractions": 0,
            "stable_contacts": 0,
            "refinements": 0,
            "best_candidates": 0,
            "best_tried": 0,
            "best_joined": 0,
            "connects": 0,
            "contacts": 0,
            "unstable_contacts": 0,
            "grasps_found": 0,
            "unverified_grasps": 0,
            "converged": False,
            "local_closings": 0,
            "best_cost": math.inf,
            "first_grasp_s": None,
            "solve_s": 0.0,
        }
        self._pis_used = False
        self._progress: list[tuple[float, int, float, float]] = []

    # -- results -------------------------------------------------------------
    def grasps(self) -> list[FoundGrasp]:
        """Every stable grasp found, best (closest to the focus point) first."""
        return sorted(self._grasps, key=_rank)

    def reason(self) -> str | None:
        """Why the last solve ended without a grasp, when the planner knows more than its status."""
        return self._reason

    def stats(self) -> dict:
        """Counters of the last solve: expansions, evaluations, validity_checks,
        local_minima, retractions, grasps_found, best_cost, first_grasp_s, solve_s."""
        return dict(self._stats)

    def search_tree(self) -> tuple[np.ndarray, np.ndarray]:
        """``(states (N, 4), parents (N,))`` of the search tree; the root's parent is -1.

        (Overriding ``getPlannerData`` aborts the process in the wheel.)
        """
        n = self._tree.n
        return self._tree.q[:n].copy(), self._tree.parent[:n].copy()

    def progress(self) -> list[tuple[float, int, float, float]]:
        """``(seconds since solve began, grasps found, focus distance and overlap of
        the best grasp)`` after each change of the grasps in the last solve."""
        return list(self._progress)

    def _note_progress(self, elapsed: float) -> None:
        best = min(self._grasps, key=_rank)
        self._progress.append((elapsed, len(self._grasps), best.focus_distance, float(best.check.overlap)))

    def path_to(self, node: int) -> np.ndarray:
        """The tree path from the start to ``node`` (not shortcut)."""
        return self._tree.path(node)

    def grasp_path(self, found: FoundGrasp) -> np.ndarray | None:
        """The tree path to ``found``, shortcut as the solution is (``shortcut``)."""
        if found.node < 0:
            return None
        path = self.path_to(found.node)
        return self.shortcut_path(path) if self.params().get("shortcut", True) else path

    @classmethod
    def configured_params(cls, params: Mapping, *, stop: str, seed: int) -> dict:
        """``params`` with ``planner.seed`` and the parameters of ``planner.stop``
        (``first``: ``first_grasp_only``, ``converged``: ``converge``), unless they are set."""
        from ..config import CONVERGE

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
        return "navigation_exhausted" if self._nav_exhausted else "lattice_exhausted"

    def failure_reason(self, exhausted: bool) -> str:
        """Why the last solve found no grasp: the time limit, or the lattice it exhausted
        (and what the navigation function covered when it joined no goal to the start)."""
        text = self._failure_reason(exhausted)
        if self._nav_note and not self._nav_exhausted:
            text = f"{text}; {self._nav_note}"
        return text

    def _failure_reason(self, exhausted: bool) -> str:
        st, par = self.stats(), self.params()
        if exhausted and self.reason():
            return self.reason()
        if not exhausted:
            return f"no stable grasp within the time limit ({st.get('expansions', 0)} expansions)"
        steps = (
            f"x, y steps {par['coarse_step']:g} far from the target and {par['fine_step']:g} near it, then "
            f"{par['fine_step']:g} everywhere; rotation steps {par['coarse_theta_step']:.3g} and "
            f"{par['theta_step']:.3g} rad; opening step {par['d_step']:g}; lengths in cells; "
            f"{st.get('expansions', 0)} expansions"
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
        if not self._collider.is_free(q0):
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
        t0 = time.perf_counter()
        search = _Search(self, np.array(q0, float), t0)
        exhausted = search.run(ptc)
        self._stats["solve_s"] = time.perf_counter() - t0
        if not self._grasps:
            return ob.PlannerStatus(ob.PlannerStatus.INFEASIBLE if exhausted else ob.PlannerStatus.TIMEOUT)
        best = self.grasps()[0]
        path = self._tree.path(best.node)
        gs = GraspSpace
        if self._resolved["shortcut"]:
            path = self.shortcut_path(path)
        pdef = self.getProblemDefinition()
        pdef.addSolutionPath(gs.array_to_path(self._si, path), False, 0.0, self.getName())
        return ob.PlannerStatus(ob.PlannerStatus.EXACT_SOLUTION)

    # -- compiled helpers ---------------------------------------------------------
    def _fargs(self):
        return self._collider.foot, self._collider.grid

    def motion_free(self, q1, q2) -> bool:
        free, n = self._collider.motion_free(q1, q2)
        self._stats["validity_checks"] += n
        return bool(free)

    def shortcut_path(self, path: np.ndarray) -> np.ndarray:
        """The tree path shortened by greedy shortcuts, from the start and then
        from the end (deterministic; every kept motion is checked)."""
        path = np.ascontiguousarray(path, float)
        if len(path) < 3:
            return path
        short = path[motion.shortcut(*self._fargs(), path)]
        back = np.ascontiguousarray(short[::-1])
        short = back[motion.shortcut(*self._fargs(), back)][::-1]
        short = np.ascontiguousarray(short)
        if motion.path_free(*self._fargs(), short) >= 0:
            return path  # cannot happen: every jump was checked
        return short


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
    search = _Search(planner, np.array(problem.start, float), time.perf_counter())
    search.guide(lambda: False)
    return search.nav
