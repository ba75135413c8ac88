"""The parameters of the paper's planner (:class:`~omplgrasp.planners.potential_bfs.PotentialBestFirst`):
their types, defaults, bounds and help, in the order docs/CONFIGURATION.md lists them, and
:class:`Settings`, all of them resolved (:func:`resolve_settings`: the derived
ones from the gripper and the other parameters), as the search reads them."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import NamedTuple

from ..gripper import Gripper
from ..potential import Potential

__all__ = [
    "Param",
    "TABLE",
    "PARAMETERS",
    "BOUNDS",
    "ZERO_MEANS",
    "CHOICES",
    "NAV_CELLS",
    "CONVERGE_MIN_EXPANSIONS",
    "Settings",
    "resolve_settings",
]

#: The least window (expansions and local-search closings) of ``converge``: a first grasp found at once
#: still leaves the search this much to improve on it.
CONVERGE_MIN_EXPANSIONS = 2000


class Param(NamedTuple):
    """One parameter of the paper's planner: its type, default, bounds and help."""

    type: type
    #: None: derived from the gripper and the other parameters in ``setup()``
    default: object
    #: the lowest and highest value (None: unbounded, as for a flag); bounds keep a
    #: count from running without end or overflowing, a step from making no progress
    low: float | None
    high: float | None
    help: str


#: The parameters, in the order docs/CONFIGURATION.md lists them.
TABLE: dict[str, Param] = {
    "coarse_step": Param(
        float,
        None,
        0.1,
        1000000.0,
        "step in x and y far from the target (cells); default: a sixth of the finger length",
    ),
    "fine_step": Param(
        float,
        1.0,
        0.1,
        1000000.0,
        "step in x and y at the contour (cells); default 1",
    ),
    "theta_step": Param(
        float,
        None,
        0.001,
        2 * math.pi,
        "fine rotation step (radians); default: a fingertip moves one fine step",
    ),
    "d_step": Param(
        float,
        None,
        0.01,
        1000000.0,
        "fine opening step (cells); default: each finger moves one fine step",
    ),
    "near_distance": Param(
        float,
        None,
        0,
        1000000.0,
        "border distance (cells) below which steps are fine and the fingers may close; "
        "default: 2 coarse steps",
    ),
    "far_distance": Param(
        float,
        None,
        0,
        1000000.0,
        "border distance (cells) beyond which steps are coarse; default: the finger length",
    ),
    "coarse_theta_step": Param(
        float,
        None,
        0.001,
        2 * math.pi,
        "rotation step far from the target (radians); default pi/8",
    ),
    "close_distance": Param(
        float,
        None,
        0,
        1000000.0,
        "border distance (cells) of an inner face at which the fingers close",
    ),
    "alpha": Param(
        float,
        None,
        0,
        1000000.0,
        "weight of the border field (default: the objective's)",
    ),
    "beta": Param(
        float,
        None,
        0,
        1000000.0,
        "weight of the focus field (default: the objective's)",
    ),
    "max_grasps": Param(
        int,
        16,
        1,
        10_000,
        "stop after this many stable grasps; default 16",
    ),
    "retraction_steps": Param(
        int,
        12,
        0,
        1000,
        "steps of retraction after a grasp; default 12",
    ),
    "random_walk_length": Param(
        int,
        30,
        0,
        10_000,
        "steps of a random walk out of a local minimum; default 30",
    ),
    "stall_expansions": Param(
        int,
        60,
        1,
        1_000_000,
        "expansions without a new best potential that make a local minimum; default 60",
    ),
    "local_search_radius": Param(
        int,
        2,
        0,
        10,
        "half-width (lattice steps) of the local search around a grasp; default 2",
    ),
    "focus_descent_steps": Param(
        int,
        6,
        0,
        1000,
        "moves of the local search towards the focus point; default 6",
    ),
    "shortcut": Param(
        bool,
        True,
        None,
        None,
        "shortcut the returned path (every shortcut is checked); default true",
    ),
    "grasp_separation": Param(
        float,
        None,
        0,
        1000000.0,
        "grasps closer than this (cells of footprint travel) count as one; default: the finger thickness",
    ),
    "seed": Param(
        int,
        1,
        0,
        2**31 - 1,
        "seed of the random walks; default 1",
    ),
    "converge": Param(
        float,
        0.0,
        0,
        1000000.0,
        "stop once the best grasp (nearest the focus point, then the lowest potential) has not "
        "improved for this many times the "
        "work (expansions, and closings of the local searches) the first grasp took (at least "
        f"{CONVERGE_MIN_EXPANSIONS}); 0: search until "
        "max_grasps or the termination condition; default 0 (planner.stop: converged sets 4)",
    ),
    "first_grasp_only": Param(
        bool,
        False,
        None,
        None,
        "stop at the first stable grasp that has a verified path from the start (no local search "
        "or best-grasp phase; one without is set aside, and the search goes on); default false",
    ),
    "best_grasp": Param(
        bool,
        True,
        None,
        None,
        "after the first grasp, join the better grasps of a lattice over the whole target "
        "to the search tree; default true",
    ),
    "best_tries": Param(
        int,
        64,
        0,
        100_000,
        "grasps of the best-grasp phase tried for a connection per attempt; default 64",
    ),
    "connect_samples": Param(
        int,
        2000,
        0,
        1_000_000,
        "random samples of RRT-Connect (seeded by seed) from the start to the lattice's pre-grasps "
        "per round of a search that has found no grasp (0: never); default 2000",
    ),
    "join_after": Param(
        int,
        20_000,
        1,
        10**9,
        "expansions without a grasp after which the best-grasp phase joins the lattice's grasps "
        "to the tree (and again after twice as many more, and so on); default 20000",
    ),
    "potential": Param(
        str,
        "combined",
        None,
        None,
        "what orders the search: `paper` (the control points' `Vg`), `navigation` (a "
        "configuration-space navigation function to the pre-grasps of the whole-target "
        "enumeration, `Vg` breaking its ties; it ends the search at the best grasp it reaches) "
        "or `combined` (`paper` until the first local minimum or grasp, then `navigation`; with "
        "`first_grasp_only` until `join_after` expansions without a grasp); default combined",
    ),
    "nav_orientations": Param(
        int,
        72,
        4,
        1440,
        "orientations of the navigation function's bitmap; default 72",
    ),
    "nav_goal_orientations": Param(
        int,
        72,
        36,
        1440,
        "the most regular orientations of the whole-target enumeration that gives the "
        "navigation function its goals (a step that turns a finger by at most a cell over "
        "the target, at least 36; the target's face-aligned orientations and tight fits besides; "
        "more cost the guide's first grasp in proportion); default 72",
    ),
    "nav_cell": Param(
        int,
        None,
        1,
        64,
        "cell width (cells) of the navigation function's bitmap; default: the least with at "
        "most 9 million bitmap cells",
    ),
    "nav_exhaust": Param(
        bool,
        False,
        None,
        None,
        "when the navigation function joins no goal to the start, end at once `exhausted` "
        "(reason `navigation_exhausted`: what its bitmap covered); false: the paper's potential "
        "leads the search instead (the bitmap's orientations may miss a narrow passage); default false",
    ),
    "nav_whole_cells": Param(
        bool,
        False,
        None,
        None,
        "a bitmap cell is free only when every pose in it is (the footprint grown by the "
        "cell's half-diagonal and angular sweep; narrow passages close); false: when its "
        "centre pose is; default false",
    ),
}

#: The navigation function's bitmap has at most this many cells by default (``nav_cell``).
NAV_CELLS = 9_000_000

#: The values of each string parameter.
CHOICES: dict[str, tuple[str, ...]] = {"potential": ("paper", "navigation", "combined")}

#: Parameter name -> (type, help).
PARAMETERS: dict[str, tuple[type, str]] = {k: (p.type, p.help) for k, p in TABLE.items()}
#: (lowest, highest) value of each bounded parameter.
BOUNDS: dict[str, tuple[float, float]] = {k: (p.low, p.high) for k, p in TABLE.items() if p.low is not None}

#: Float parameters for which 0 means something (never, or: no such stop); the
#: others must be > 0.
ZERO_MEANS = frozenset({"converge"})

DEFAULTS: dict[str, object] = {k: p.default for k, p in TABLE.items() if p.default is not None}


@dataclass(frozen=True, slots=True)
class Settings:
    """Every parameter of :data:`TABLE`, resolved (cells, radians): what the search reads.

    Attributes
    ----------
    coarse_step, fine_step, theta_step, d_step, near_distance, far_distance, coarse_theta_step,
    close_distance, alpha, beta, max_grasps, retraction_steps, random_walk_length, stall_expansions,
    local_search_radius, focus_descent_steps, shortcut, grasp_separation, seed, converge,
    first_grasp_only, best_grasp, best_tries, connect_samples, join_after, potential,
    nav_orientations, nav_goal_orientations, nav_cell, nav_exhaust, nav_whole_cells
        As :data:`TABLE` describes them.
    """

    coarse_step: float
    fine_step: float
    theta_step: float
    d_step: float
    near_distance: float
    far_distance: float
    coarse_theta_step: float
    close_distance: float
    alpha: float
    beta: float
    max_grasps: int
    retraction_steps: int
    random_walk_length: int
    stall_expansions: int
    local_search_radius: int
    focus_descent_steps: int
    shortcut: bool
    grasp_separation: float
    seed: int
    converge: float
    first_grasp_only: bool
    best_grasp: bool
    best_tries: int
    connect_samples: int
    join_after: int
    potential: str
    nav_orientations: int
    nav_goal_orientations: int
    nav_cell: int
    nav_exhaust: bool
    nav_whole_cells: bool

    def as_dict(self) -> dict[str, object]:
        """The settings by name (:meth:`PotentialBestFirst.params
        <omplgrasp.planners.potential_bfs.PotentialBestFirst.params>`).

        Returns
        -------
        dict
        """
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def resolve_settings(
    given: Mapping[str, object], gripper: Gripper, potential: Potential, shape: tuple[int, int]
) -> Settings:
    """The settings of a search: ``given`` (checked values of :data:`TABLE`), the
    defaults, and the derived parameters (``default: None``) from the gripper.

    The coarse step is a whole multiple of the fine one (one lattice); the
    rotation step divides the turn into at most 4096 steps and the opening
    step leaves at most 511 half steps over the opening range (the bits of the
    lattice key, :mod:`omplgrasp.planners.lattice`); the coarse rotation step
    is a whole multiple of the fine one.

    Parameters
    ----------
    given : mapping
        Parameter name -> value, as :meth:`PotentialBestFirst.check_param
        <omplgrasp.planners.potential_bfs.PotentialBestFirst.check_param>` returns it.
    gripper : Gripper
        The gripper (cells).
    potential : Potential
        The problem's potential (the default ``alpha`` and ``beta``).
    shape : (int, int)
        The grid's ``(H, W)`` (the default ``nav_cell``).

    Returns
    -------
    Settings
    """
    p = {**DEFAULTS, **given}
    fine = p["fine_step"]
    coarse = p.get("coarse_step", float(max(fine, round(gripper.finger_length / 6 / fine) * fine)))
    coarse = max(fine, round(coarse / fine) * fine)  # whole multiples of the fine step: one lattice
    # the lattice key holds 12 bits of orientation ...
    n_theta = min(4096, max(8, int(math.ceil(2 * math.pi * gripper.radius / fine))))
    theta = p.get("theta_step", 2 * math.pi / n_theta)
    theta = 2 * math.pi / min(4096, max(1, round(2 * math.pi / theta)))
    # ... and 10 bits of opening: at most 511 half d-steps
    d_step = max(p.get("d_step", 2 * fine), 2 * (gripper.max_opening - gripper.min_opening) / 511)
    near = p.get("near_distance", 2 * coarse)
    h, w = shape
    cell = 1
    while p["nav_orientations"] * (-(-h // cell)) * (-(-w // cell)) > NAV_CELLS:
        cell += 1
    p.update(
        coarse_step=coarse,
        theta_step=theta,
        d_step=d_step,
        near_distance=near,
        far_distance=p.get("far_distance", max(near, gripper.finger_length)),
        coarse_theta_step=max(1, round(p.get("coarse_theta_step", math.pi / 8) / theta)) * theta,
        close_distance=p.get("close_distance", coarse),
        grasp_separation=p.get("grasp_separation", float(gripper.finger_thickness)),
        nav_cell=p.get("nav_cell", cell),
        alpha=p.get("alpha", potential.alpha),
        beta=p.get("beta", potential.beta),
    )
    return Settings(**{name: TABLE[name].type(value) for name, value in p.items()})
