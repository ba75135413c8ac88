"""What a grasp planner offers beyond ``ob.Planner``: the protocol that ``plan`` and the benchmark use.

A grasp planner is an ``ob.Planner`` that ends at stable grasps.  Subclass
:class:`GraspPlanner` (the ``ompl`` wheel's nanobind classes take one base
only, so it is an ``ob.Planner`` itself, not a mixin) and say what the
planner offers with its class-level capability flags; :func:`omplgrasp.plan`,
:func:`omplgrasp.plan_all` and the benchmark ask the flags, never the
planner's name or class.  A plain OMPL planner (``og.RRTstar`` and the rest)
is no grasp planner: :func:`grasp_planner` tells the two apart.

A planner of its own registers under a name with
:func:`omplgrasp.planners.register_planner`; ``planner.name`` then takes it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from ompl import base as ob

from ..errors import PlanningError
from ..grasp import GraspCheck
from ..settings.messages import shown_value

__all__ = ["FoundGrasp", "GraspPlanner", "grasp_planner"]


@dataclass(frozen=True)
class FoundGrasp:
    """A stable grasp a planner reached.

    Attributes
    ----------
    check : GraspCheck
        The stability test's result at the grasp.
    node : int
        The search tree's node that holds it (-1 when the planner keeps no
        tree, or the grasp is not in it).
    potential : float
        ``Vg`` at the grasp.
    focus_distance : float
        The focus field at the grasp (cells).
    time_s : float
        Seconds from the start of ``solve`` to the grasp.
    """

    check: GraspCheck
    node: int
    potential: float
    focus_distance: float
    time_s: float

    @property
    def q(self) -> tuple[float, float, float, float]:
        """The grasp's configuration ``(x, y, theta, d)``."""
        return self.check.q


class GraspPlanner(ob.Planner):
    """An ``ob.Planner`` that finds stable grasps: the protocol of this package's planners.

    A subclass is built as ``cls(si, params)`` (``params``: a mapping of its
    :attr:`PARAMETERS`), finds the problem through
    :func:`omplgrasp.model.model_of` and implements ``solve`` and
    :meth:`grasps`; the other methods have defaults.

    Attributes
    ----------
    PARAMETERS : dict
        Parameter name -> ``(type, help)``: what ``planner.params`` takes.
    BOUNDS, CHOICES, ZERO_MEANS : mapping
        A number's ``(lo, hi)``, a string's values, the numbers that may be 0
        (:meth:`check_param`).
    config_name : str
        The planner's ``planner.name`` in messages (default: the class name).
    needs_graspable_contour : bool
        The planner descends the border field: :func:`omplgrasp.build_problem`
        narrows it to the graspable contour of a non-convex target.
    two_phase : bool
        The planner chooses its grasps before it plans the motion, from a
        lattice of ``planner.orientations`` orientations (or samples): the
        up-front "too wide" test covers that lattice.
    has_search_tree : bool
        :meth:`search_tree` gives its tree, :meth:`path_to` the tree path to a
        node, and a :class:`FoundGrasp`'s ``node`` is in that tree.
    counts_own_checks : bool
        ``stats()["validity_checks"]`` counts tests of its own (compiled ones),
        not made through the space's validity checker.
    pick_params : dict
        Parameters :func:`omplgrasp.plan_all` gives each of its plans unless
        the config sets them (one good grasp per object is its job).
    exhausted_code : str
        The reason code (:class:`omplgrasp.plan.Reason`) of an ``INFEASIBLE``
        solve: what it searched to its end (``lattice_exhausted``, ``samples_exhausted``).
    """

    PARAMETERS: ClassVar[dict[str, tuple[type, str]]] = {}
    BOUNDS: ClassVar[Mapping[str, tuple[float, float]]] = {}
    CHOICES: ClassVar[Mapping[str, tuple[str, ...]]] = {}
    ZERO_MEANS: ClassVar[frozenset[str]] = frozenset()
    config_name: ClassVar[str] = ""
    needs_graspable_contour: ClassVar[bool] = False
    two_phase: ClassVar[bool] = False
    has_search_tree: ClassVar[bool] = False
    counts_own_checks: ClassVar[bool] = False
    pick_params: ClassVar[Mapping[str, object]] = {}
    exhausted_code: ClassVar[str] = "lattice_exhausted"

    @classmethod
    def check_param(cls, name: str, value: object) -> object:
        """``value`` of parameter ``name``, converted to its type: the one check
        of a grasp planner's parameter (``planner.params``, ``set_param``).

        A ``bool`` takes ``true``/``false`` only, an ``int`` an integer >= 0, a
        ``float`` a finite number > 0 (>= 0 for :attr:`ZERO_MEANS`), a ``str``
        one of its :attr:`CHOICES`; numbers lie within their :attr:`BOUNDS`.

        Parameters
        ----------
        name : str
            One of :attr:`PARAMETERS`.
        value : object
            The value given.

        Returns
        -------
        object
            The value as the planner takes it.

        Raises
        ------
        PlanningError
            When ``name`` is not a parameter or the value is not one of it.
        """
        if name not in cls.PARAMETERS:
            valid = ", ".join(cls.PARAMETERS) or "none"
            owner = cls.config_name or cls.__name__
            raise PlanningError(f"planner.params.{name}: unknown parameter of {owner}; valid: {valid}")
        kind = cls.PARAMETERS[name][0]
        shown = shown_value(value)
        if kind is str:
            if value not in cls.CHOICES[name]:
                raise PlanningError(
                    f"planner.params.{name}: {shown} must be one of {', '.join(cls.CHOICES[name])}"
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
                and (value > 0 or (value == 0 and name in cls.ZERO_MEANS))
            )
        if not ok:
            positive = "a number >= 0" if name in cls.ZERO_MEANS else "a number > 0"
            want = {bool: "true or false", int: "an integer >= 0", float: positive}[kind]
            raise PlanningError(f"planner.params.{name}: {shown} must be {want}")
        lo, hi = cls.BOUNDS.get(name, (-math.inf, math.inf))
        if value > hi:
            raise PlanningError(f"planner.params.{name}: {shown} must be at most {shown_value(hi)}")
        if value < lo:
            raise PlanningError(f"planner.params.{name}: {shown} must be at least {shown_value(lo)}")
        return kind(value)

    @classmethod
    def configured_params(cls, params: Mapping, *, stop: str, seed: int) -> dict:
        """The parameters :func:`omplgrasp.plan` gives the planner: ``params``
        and, by default, nothing of ``planner.stop`` or ``planner.seed``.

        Parameters
        ----------
        params : mapping
            ``planner.params``.
        stop : str
            ``planner.stop``.
        seed : int
            ``planner.seed``.

        Returns
        -------
        dict
        """
        return dict(params)

    def reseed(self, seed: int) -> None:
        """A new seed for the next solve (a benchmark's runs differ by seed); by
        default ignored, for a planner without a seed of its own.

        Parameters
        ----------
        seed : int
        """

    def set_grasp_verifier(self, verify: Callable[[FoundGrasp], bool] | None) -> None:
        """Who says whether a grasp has a verified path from the start (None: every grasp has).

        A planner that stops at its first grasp (``first_grasp_only``) asks
        :meth:`verifies` before it stops, and searches on when the answer is
        no; :func:`omplgrasp.plan` sets it for the solve (its own re-check:
        the straight approach through the pre-grasp, every motion verified).

        Parameters
        ----------
        verify : callable or None
            Called with a :class:`FoundGrasp` of this planner.
        """
        self._verify_grasp = verify

    def set_grasp_rank(self, rank: Callable[[list], np.ndarray] | None) -> None:
        """The measure of ``quality.rank`` (None: focus distance): stable grasps' tests ->
        rank keys, lower is better; :func:`omplgrasp.plan` sets it for the solve (the
        navigation guide seeds its goals by it and stops at the best it reaches).

        Parameters
        ----------
        rank : callable or None
            Called with a list of :class:`~omplgrasp.grasp.GraspCheck`.
        """
        self._rank_grasps = rank

    @property
    def grasp_rank(self) -> Callable[[list], np.ndarray] | None:
        """The measure :meth:`set_grasp_rank` set (None: focus distance)."""
        return getattr(self, "_rank_grasps", None)

    def verifies(self, found: FoundGrasp) -> bool:
        """Whether ``found`` has a verified path (:meth:`set_grasp_verifier`).

        Parameters
        ----------
        found : FoundGrasp

        Returns
        -------
        bool
            True without a verifier.
        """
        verify = getattr(self, "_verify_grasp", None)
        return verify is None or bool(verify(found))

    def grasps(self) -> list[FoundGrasp]:
        """The stable grasps of the last solve, in the planner's order (best first).

        Returns
        -------
        list of FoundGrasp
        """
        raise NotImplementedError(f"{type(self).__name__}.grasps")

    def stats(self) -> dict:
        """Counters of the last solve (``validity_checks``, ``first_grasp_s``, ...).

        Returns
        -------
        dict
        """
        return {}

    def params(self) -> dict:
        """The parameters in force.

        Returns
        -------
        dict
        """
        return {}

    def reason(self) -> str | None:
        """Why the last solve ended without a grasp, when the planner knows more than its status.

        Returns
        -------
        str or None
        """
        return None

    def failure_reason(self, exhausted: bool) -> str:
        """Why the last solve found no grasp, in words.

        Parameters
        ----------
        exhausted : bool
            The solve returned ``INFEASIBLE`` (it searched all it had).

        Returns
        -------
        str
            :meth:`reason`, else a line of its own.
        """
        return self.reason() or "no stable grasp"

    def search_tree(self) -> tuple[np.ndarray, np.ndarray]:
        """``(states (N, 4), parents (N,))`` of the search tree (:attr:`has_search_tree`).

        Returns
        -------
        tuple of ndarray
        """
        return np.zeros((0, 4)), np.zeros(0, np.int64)

    def path_to(self, node: int) -> np.ndarray:
        """The tree path from the start to ``node`` (:attr:`has_search_tree`).

        Parameters
        ----------
        node : int
            A node of :meth:`search_tree`.

        Returns
        -------
        (N, 4) ndarray
        """
        raise NotImplementedError(f"{type(self).__name__}.path_to: the planner keeps no search tree")

    def grasp_path(self, found: FoundGrasp) -> np.ndarray | None:
        """The planner's own path to a grasp it found, as it would report it.

        Parameters
        ----------
        found : FoundGrasp
            One of :meth:`grasps`.

        Returns
        -------
        (N, 4) ndarray or None
            The tree path to ``found.node``; None without a tree or a node.
        """
        if not self.has_search_tree or found.node < 0:
            return None
        return self.path_to(found.node)

    def progress(self) -> list[tuple[float, int, float, float]]:
        """``(seconds since solve began, grasps found, best focus distance, its overlap)``
        after each change of the grasps in the last solve; by default made
        from :meth:`grasps` and their times (a planner that records it as it
        searches says so).

        Returns
        -------
        list of tuple
        """
        history, best = [], None
        for i, g in enumerate(sorted(self.grasps(), key=lambda g: g.time_s), 1):
            if best is None or g.focus_distance < best.focus_distance:
                best = g
            history.append((g.time_s, i, best.focus_distance, float(best.check.overlap)))
        return history


def grasp_planner(planner: ob.Planner) -> GraspPlanner | None:
    """``planner`` if it is a :class:`GraspPlanner`, None for a plain OMPL planner.

    Parameters
    ----------
    planner : ob.Planner

    Returns
    -------
    GraspPlanner or None
    """
    return planner if isinstance(planner, GraspPlanner) else None
